// encoder.cpp - see encoder.h.
#include "encoder.h"
#include "bus.h"

static int32_t enc_totals[ENC_CHANNELS];
static uint32_t enc_next;      // board time of the next poll
static uint16_t enc_bad;
static uint16_t enc_trips;

void enc_init(uint32_t now)
{
  for (uint8_t i = 0; i < ENC_CHANNELS; i++) { enc_totals[i] = 0; }
  enc_next = now;
  enc_bad = 0;
  enc_trips = 0;
}

void enc_poll(uint32_t now)
{
  if ((int32_t)(now - enc_next) < 0) { return; }
  // Schedule from the deadline, not from now, so the rate holds on average; but after a long
  // stall (a blocked I2C bus) do not fire a burst of catch-up reads.
  enc_next += PROTO_ENC_POLL_MS;
  if ((int32_t)(now - enc_next) >= 0) { enc_next = now + PROTO_ENC_POLL_MS; }
  uint8_t b[ENC_CHANNELS];
  if (bus_read(PROTO_I2C_ENCODER_BOARD, b, ENC_CHANNELS) != ENC_CHANNELS) {
    enc_bad++;
    return;
  }
  for (uint8_t i = 0; i < ENC_CHANNELS; i++) { enc_totals[i] += (int8_t)b[i]; }
}

void enc_mark(enc_mark_t *m)
{
  for (uint8_t i = 0; i < PROTO_DRIVE_MOTORS; i++) { m->at[i] = enc_totals[i]; }
}

uint32_t enc_progress(const enc_mark_t *m)
{
  uint32_t sum = 0;
  for (uint8_t i = 0; i < PROTO_DRIVE_MOTORS; i++) {
    int32_t d = enc_totals[i] - m->at[i];
    sum += (uint32_t)(d < 0 ? -d : d);
  }
  return sum;
}

int32_t enc_total(uint8_t motor) { return motor < ENC_CHANNELS ? enc_totals[motor] : 0; }

void enc_guard_start(enc_guard_t *g, uint32_t units, uint32_t now)
{
  enc_mark(&g->from);
  g->goal = units * PROTO_DRIVE_MOTORS;
  g->best = 0;
  g->moved_at = now;
  g->deadline = now + PROTO_ROTARY_BOUND_BASE_MS + units * PROTO_ROTARY_BOUND_MS_PER_UNIT;
}

uint8_t enc_guard_check(enc_guard_t *g, uint32_t now)
{
  uint32_t p = enc_progress(&g->from);
  if (p >= g->goal) { return ENC_GUARD_REACHED; }
  if (p > g->best) {
    g->best = p;
    g->moved_at = now;
  }
  uint8_t st = ENC_GUARD_RUNNING;
  if (now - g->moved_at >= PROTO_ROTARY_STALL_MS) { st = ENC_GUARD_STALLED; }
  if ((int32_t)(now - g->deadline) >= 0) { st = ENC_GUARD_TIMEOUT; }
  if (st != ENC_GUARD_RUNNING) { enc_trips++; }
  return st;
}

uint16_t enc_guard_trips(void) { return enc_trips; }
uint16_t enc_errors(void) { return enc_bad; }
