// motor.h - motor scheduler: who runs, at what power, and what stops it.
//
// Each of the six motors is in one mode. The mode says which unit stops it:
//   IDLE     stopped (floated, or stopped by stop-all)
//   TIMED    M: motor_tick floats it at its deadline
//   ROTARY   R: motor_tick stops all motors when the drive motors' encoder mean reaches the
//            target (one stop-all byte, so the four wheels stop in the same I2C transfer)
//   FOREVER  V: nothing here stops it; the watchdog (wdog.h) does when the host goes quiet
//   JOB      a queued job runs it; the job runner (jobs.h) stops or hands it on
// Setting a running motor only changes its power and mode: it is never stopped in between.
//
// motor_set, motor_float and motor_stop_all change the state here at once but only queue their
// motor-board order (mboard.h); motor_flush() writes the queued orders, in order. The main loop
// flushes right after a line's reply byte, so the reply does not wait for the I2C transfers;
// motor_tick (and jobs_tick, wdog_tick) flush before returning, so what they stop is stopped in
// the same pass. When a motor-board write failed (mboard.h), motor_tick sends the whole state
// again until it goes through: a stop that met a stuck bus is delivered when the bus is back.
#ifndef MOTOR_H
#define MOTOR_H

#include <stdint.h>
#include "proto_codes.h"

enum motor_mode_t { MOTOR_IDLE = 0, MOTOR_TIMED, MOTOR_ROTARY, MOTOR_FOREVER, MOTOR_JOB };

void motor_init(void);                       // also drops any queued motor-board order
// Run motor at power in mode; power 0 floats it and leaves it IDLE. deadline only for TIMED.
void motor_set(uint8_t motor, int8_t power, uint8_t mode, uint32_t deadline);
void motor_float(uint8_t motor);
void motor_stop_all(void);                   // stop-all byte, every motor IDLE, R cancelled
void motor_flush(void);                      // write the queued motor-board orders now
// Start R's stop condition for the motors just set ROTARY: stop when the mean of
// |counts since now| over motors 0..3 reaches units, or when the counts stall or the move
// outlasts its time bound (encoder.h: enc_guard_t).
void motor_rotary_start(uint32_t units, uint32_t now);
void motor_tick(uint32_t now);               // flushes before it returns

uint8_t motor_mode(uint8_t motor);
int8_t motor_power(uint8_t motor);
bool motor_any(uint8_t mode);                // is any motor in this mode
bool motor_all_idle(void);

#endif
