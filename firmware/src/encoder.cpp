// encoder.cpp - see encoder.h.
#include "encoder.h"
#include "hal.h"

static int32_t enc_totals[ENC_CHANNELS];
static uint32_t enc_next;      // board time of the next poll
static uint16_t enc_bad;

void enc_init(uint32_t now)
{
  for (uint8_t i = 0; i < ENC_CHANNELS; i++) { enc_totals[i] = 0; }
  enc_next = now;
  enc_bad = 0;
}

void enc_poll(uint32_t now)
{
  if ((int32_t)(now - enc_next) < 0) { return; }
  // Schedule from the deadline, not from now, so the rate holds on average; but after a long
  // stall (a blocked I2C bus) do not fire a burst of catch-up reads.
  enc_next += PROTO_ENC_POLL_MS;
  if ((int32_t)(now - enc_next) >= 0) { enc_next = now + PROTO_ENC_POLL_MS; }
  uint8_t b[ENC_CHANNELS];
  if (hal_i2c_read(PROTO_I2C_ENCODER_BOARD, b, ENC_CHANNELS) != ENC_CHANNELS) {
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
uint16_t enc_errors(void) { return enc_bad; }
