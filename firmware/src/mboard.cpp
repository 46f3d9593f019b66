// mboard.cpp - see mboard.h.
#include "mboard.h"
#include "bus.h"
#include "proto_codes.h"

// Kept as given and encoded at flush time: the encoding's division then runs after the reply.
enum { MBOARD_OP_RUN, MBOARD_OP_FLOAT, MBOARD_OP_STOP_ALL };
struct mboard_order_t {
  uint8_t op;
  uint8_t motor;
  int8_t power;
};

static mboard_order_t mboard_q[MBOARD_QUEUE_LEN];
static uint8_t mboard_n;
static bool mboard_original;   // the original format's bytes (see mboard.h)
static bool mboard_lost;       // an order did not reach the board since the last mboard_sent()

void mboard_set_original(bool original) { mboard_original = original; }

uint8_t mboard_encode_run(uint8_t motor, int8_t power, uint8_t out[2])
{
  if (power == 0 && !mboard_original) {
    out[0] = (uint8_t)(motor << 5 | 16);
    return 1;
  }
  uint8_t mode = power >= 0 ? MBOARD_MODE_FORWARD : MBOARD_MODE_BACKWARD;
  uint16_t mag = (uint16_t)(power > 0 ? power : -power);
  out[0] = (uint8_t)(motor << 5 | 24 | mode << 1);
  // the original's int(power * 2.55) in the Uno's float is floor(power * 255 / 100) for every
  // power 0..100 (test_units checks all of them); CRC mode rounds to the nearest byte
  out[1] = (uint8_t)(mboard_original ? (mag * 255u) / 100u : (mag * 255u + 50u) / 100u);
  return 2;
}

static bool mboard_write(const uint8_t *b, uint8_t n)
{
  bool ok = bus_write(PROTO_I2C_MOTOR_BOARD, b, n);
  if (!ok) { mboard_lost = true; }
  return ok;
}

bool mboard_run(uint8_t motor, int8_t power)
{
  uint8_t b[2];
  uint8_t n = mboard_encode_run(motor, power, b);
  return mboard_write(b, n);
}

bool mboard_float(uint8_t motor)
{
  uint8_t b = (uint8_t)(motor << 5 | 16);
  return mboard_write(&b, 1);
}

bool mboard_stop_all(void)
{
  uint8_t b = 1;
  return mboard_write(&b, 1);
}

bool mboard_out_of_sync(void) { return mboard_lost; }
void mboard_sent(void) { mboard_lost = false; }

void mboard_queue_init(void)
{
  mboard_n = 0;
  mboard_lost = false;
}
uint8_t mboard_pending(void) { return mboard_n; }

bool mboard_flush(void)
{
  bool ok = true;
  for (uint8_t i = 0; i < mboard_n; i++) {
    const mboard_order_t *o = &mboard_q[i];
    bool sent = o->op == MBOARD_OP_RUN ? mboard_run(o->motor, o->power)
              : o->op == MBOARD_OP_FLOAT ? mboard_float(o->motor)
              : mboard_stop_all();
    if (!sent) { ok = false; }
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

static void mboard_queue(uint8_t op, uint8_t motor, int8_t power)
{
  mboard_order_t *o = mboard_slot();
  o->op = op;
  o->motor = motor;
  o->power = power;
}

void mboard_queue_run(uint8_t motor, int8_t power) { mboard_queue(MBOARD_OP_RUN, motor, power); }
void mboard_queue_float(uint8_t motor) { mboard_queue(MBOARD_OP_FLOAT, motor, 0); }
void mboard_queue_stop_all(void) { mboard_queue(MBOARD_OP_STOP_ALL, 0, 0); }
