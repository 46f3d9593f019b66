// mboard.cpp - see mboard.h.
#include "mboard.h"
#include "hal.h"
#include "proto_codes.h"

struct mboard_order_t {
  uint8_t len;          // 1 or 2
  uint8_t b[2];
};

static mboard_order_t mboard_q[MBOARD_QUEUE_LEN];
static uint8_t mboard_n;

uint8_t mboard_encode_run(uint8_t motor, int8_t power, uint8_t out[2])
{
  if (power == 0) {
    out[0] = (uint8_t)(motor << 5 | 16);
    return 1;
  }
  uint8_t mode = power > 0 ? MBOARD_MODE_FORWARD : MBOARD_MODE_BACKWARD;
  uint16_t mag = (uint16_t)(power > 0 ? power : -power);
  out[0] = (uint8_t)(motor << 5 | 24 | mode << 1);
  out[1] = (uint8_t)((mag * 255u + 50u) / 100u);   // round(|power| * 2.55), integer only
  return 2;
}

bool mboard_run(uint8_t motor, int8_t power)
{
  uint8_t b[2];
  uint8_t n = mboard_encode_run(motor, power, b);
  return hal_i2c_write(PROTO_I2C_MOTOR_BOARD, b, n);
}

bool mboard_float(uint8_t motor)
{
  uint8_t b = (uint8_t)(motor << 5 | 16);
  return hal_i2c_write(PROTO_I2C_MOTOR_BOARD, &b, 1);
}

bool mboard_stop_all(void)
{
  uint8_t b = 1;
  return hal_i2c_write(PROTO_I2C_MOTOR_BOARD, &b, 1);
}

void mboard_queue_init(void) { mboard_n = 0; }
uint8_t mboard_pending(void) { return mboard_n; }

bool mboard_flush(void)
{
  bool ok = true;
  for (uint8_t i = 0; i < mboard_n; i++) {
    if (!hal_i2c_write(PROTO_I2C_MOTOR_BOARD, mboard_q[i].b, mboard_q[i].len)) { ok = false; }
  }
  mboard_n = 0;
  return ok;
}

// The next free slot; a full queue is written out first, so the order of orders holds.
static mboard_order_t *mboard_slot(void)
{
  if (mboard_n >= MBOARD_QUEUE_LEN) { mboard_flush(); }
  return &mboard_q[mboard_n++];
}

void mboard_queue_run(uint8_t motor, int8_t power)
{
  mboard_order_t *o = mboard_slot();
  o->len = mboard_encode_run(motor, power, o->b);
}

void mboard_queue_float(uint8_t motor)
{
  mboard_order_t *o = mboard_slot();
  o->len = 1;
  o->b[0] = (uint8_t)(motor << 5 | 16);
}

void mboard_queue_stop_all(void)
{
  mboard_order_t *o = mboard_slot();
  o->len = 1;
  o->b[0] = 1;
}
