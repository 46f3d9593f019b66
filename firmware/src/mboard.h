// mboard.h - the motor board at I2C address 4, byte for byte.
//
//   run    two bytes  motor<<5 | 24 | mode<<1, round(|power| * 2.55)   mode 2 forward, 3 backward
//   float  one byte   motor<<5 | 16
//   stop   one byte   1 (every motor at once)
// Power 0 is sent as a float: a motor at 0 is a stopped motor, and the board is told so.
// In the original format (no CRC mode: what the original PC software speaks) the bytes are the
// original firmware's, so that its calibrated moves come out as they did: power 0 is a run at 0
// (`motor<<5 | 24 | 2<<1, 0`) and the power byte is int(power * 2.55), truncated, one lower
// than the rounded byte for half the powers.
//
// A write that fails (the board NACKs, or the bus is stuck: bus.h) leaves the board out of step
// with what the scheduler believes; mboard_out_of_sync() says so until the scheduler has sent
// the whole state again (motor.h does, as soon as the bus takes writes) and calls mboard_sent().
//
// Two ways to send. mboard_run/float/stop_all write at once (venus_boot's stop-all, the tests).
// The mboard_queue_* calls (what the motor scheduler uses) only append the order to a short
// queue, and mboard_flush() writes the queued orders, oldest first, each its own transfer. The
// queue is what lets the main loop answer a line before the ~0.2-0.3 ms I2C transfer of each of
// its motor orders: venus_poll hands the reply byte to the UART, then flushes; the schedulers
// (motor_tick, jobs_tick, wdog_tick) flush before they return, so timed stops, R stops, job
// hand-overs and the watchdog still write in the pass that decided them. Nothing is coalesced
// or dropped: the board gets exactly the orders, in exactly the order, it got when each call
// wrote at once. A full queue is flushed before the next order is appended, so order holds
// even past MBOARD_QUEUE_LEN (one line makes at most PROTO_PAIRS_MAX orders).
#ifndef MBOARD_H
#define MBOARD_H

#include <stdint.h>

#define MBOARD_MODE_FORWARD 2
#define MBOARD_MODE_BACKWARD 3
#define MBOARD_QUEUE_LEN 8   // >= one line's orders (6), one motor_tick's (6 floats + stop-all)

// Encode without sending (tests check the bytes). Returns the byte count (1 or 2).
uint8_t mboard_encode_run(uint8_t motor, int8_t power, uint8_t out[2]);

void mboard_set_original(bool original);      // the original format's bytes (exec.h sets it)
bool mboard_run(uint8_t motor, int8_t power);   // power -100..100
bool mboard_float(uint8_t motor);
bool mboard_stop_all(void);

void mboard_queue_init(void);                  // drop whatever is queued (boot)
void mboard_queue_run(uint8_t motor, int8_t power);
void mboard_queue_float(uint8_t motor);
void mboard_queue_stop_all(void);
// Write every queued order, oldest first. Returns false if any was not acknowledged (the
// orders after it are still sent: a dead motor board is reported per order, as before).
bool mboard_flush(void);
uint8_t mboard_pending(void);                  // orders queued, not yet written
bool mboard_out_of_sync(void);                 // a write failed since the last mboard_sent()
void mboard_sent(void);                        // the whole state went out again

#endif
