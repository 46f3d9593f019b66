// mboard.cpp - see mboard.h.
#include "mboard.h"
#include "hal.h"
#include "proto_codes.h"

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
