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

// An encoder-bounded move's end (R, a rotary job): the encoder mean reaching its units, or a
// sign that it never will. A dead encoder board or wheels that cannot turn leave the counts
// where they are; so the move also ends when the counts have not moved for
// PROTO_ROTARY_STALL_MS, and in any case after PROTO_ROTARY_BOUND_BASE_MS +
// units * PROTO_ROTARY_BOUND_MS_PER_UNIT (a mean of at least 100 units/s with the defaults).
enum enc_guard_state_t { ENC_GUARD_RUNNING = 0, ENC_GUARD_REACHED, ENC_GUARD_STALLED, ENC_GUARD_TIMEOUT };
struct enc_guard_t {
  enc_mark_t from;
  uint32_t goal;        // 4 * units, against enc_progress
  uint32_t best;        // the most progress seen
  uint32_t moved_at;    // board ms it last grew
  uint32_t deadline;    // board ms of the time bound
};
void enc_guard_start(enc_guard_t *g, uint32_t units, uint32_t now);
uint8_t enc_guard_check(enc_guard_t *g, uint32_t now);   // enc_guard_state_t
uint16_t enc_guard_trips(void);              // moves ended by a stall or the time bound

#endif
