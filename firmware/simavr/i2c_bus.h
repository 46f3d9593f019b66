/*
 * i2c_bus.h - the robot's three I2C boards, as slaves on simavr's TWI.
 *
 * The AVR is the bus master. simavr tells us each START (with the address byte), data byte
 * and STOP through TWI_IRQ_OUTPUT and expects the slave to answer at once through
 * TWI_IRQ_INPUT: an ACK bit, or a data byte for a read. The boards:
 *   4   motor board: writes are decoded into `motor`, `float`, `stopall` events;
 *   5   rotary encoder board: a read returns the pending count of each of 5 motors;
 *   57  light sensor: writes reported as `i2c 57 ..`, a read returns the value set by `light`;
 *   any other address acks writes, reported as `i2c ADDR ..`, and nacks reads.
 */
#ifndef VENUS_SIMAVR_I2C_BUS_H
#define VENUS_SIMAVR_I2C_BUS_H

#include <stdint.h>
#include "sim_avr.h"

#define I2C_MOTOR_BOARD   4
#define I2C_ENCODER_BOARD 5
#define I2C_LIGHT_SENSOR  57
#define I2C_ENCODERS      5

void i2c_bus_attach(avr_t *avr);

/* the AVR was reset: forget any transaction in flight (the boards themselves keep running) */
void i2c_bus_on_reset(void);

/* `enc D0..D4`: add to the encoder board's pending counts */
void i2c_bus_add_counts(const long delta[I2C_ENCODERS]);

/* `light V` */
void i2c_bus_set_light(uint8_t value);

/* Faults, for the firmware's fail-safe tests (`fault enc dead|ok`, `fault bus hold|release`):
 *   ENC_DEAD  the encoder board is gone: its address is not acked (the master sees a NACK);
 *   BUS_HELD  the bus is held low: nothing on it answers and the TWI never completes a START
 *             or a byte (TWINT never comes), so the firmware's transfers run into Wire's
 *             timeout, as with a crushed wire or a board holding SDA. Released, the TWI is free. */
enum { I2C_FAULT_ENC_DEAD = 1, I2C_FAULT_BUS_HELD = 2 };
void i2c_bus_set_fault(int fault, int on);

#endif
