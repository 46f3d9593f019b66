// encoder.h - the rotary encoder board at I2C address 5, polled every PROTO_ENC_POLL_MS.
//
// Each 5-byte read returns, per motor, the signed 8-bit count moved since the previous read.
// An NXT motor at full power moves well under 127 units in 5 ms, so polling at that rate never
// loses counts to the 8-bit clamp. The poller runs all the time, idle or not, so that a command
// starting now does not inherit counts that piled up on the board while nothing was moving.
// Totals are kept per motor since boot; a consumer (R, a rotary job) takes a mark when it starts
// and measures its own progress from that mark, so two consumers never reset each other.
#ifndef ENCODER_H
#define ENCODER_H

#include <stdint.h>
#include "proto_codes.h"

#define ENC_CHANNELS 5

struct enc_mark_t { int32_t at[PROTO_DRIVE_MOTORS]; };

void enc_init(uint32_t now);
void enc_poll(uint32_t now);                 // reads the board when the poll period is up
void enc_mark(enc_mark_t *m);                // remember the drive motors' totals now
// Sum over drive motors 0..3 of |total - mark|. The mean reaches `units` when this reaches
// 4 * units: no division, and no rounding of the mean.
uint32_t enc_progress(const enc_mark_t *m);
int32_t enc_total(uint8_t motor);
uint16_t enc_errors(void);                   // reads that came back short (diagnostics)

#endif
