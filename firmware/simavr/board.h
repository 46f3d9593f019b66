/*
 * board.h - what the harness's units share about the simulated Uno.
 *
 * The board clock is the AVR's own: cycles since its last reset, in microseconds. Every side
 * channel line starts with it (SIDE_CHANNEL.md), so events line up with the firmware's micros().
 */
#ifndef VENUS_SIMAVR_BOARD_H
#define VENUS_SIMAVR_BOARD_H

#include <stdint.h>

#define BOARD_MCU        "atmega328p"
#define BOARD_HZ         16000000u
#define BOARD_BAUD       115200u
/* 8N1: a start bit, eight data bits and a stop bit on the wire for every byte */
#define BOARD_BITS_PER_BYTE 10u
#define BOARD_CYCLES_PER_BYTE ((BOARD_HZ * BOARD_BITS_PER_BYTE + BOARD_BAUD - 1) / BOARD_BAUD)

/* microseconds since the AVR last left reset */
uint64_t board_clock_us(void);

#endif
