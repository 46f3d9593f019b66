// light.cpp - see light.h.
#include "light.h"
#include "bus.h"
#include "proto_codes.h"

bool light_setup(void)
{
  static const uint8_t setup[3] = {0x43, 0x18, 0x03};
  return bus_write(PROTO_I2C_LIGHT_SENSOR, setup, sizeof setup);
}

bool light_read(uint8_t *value)
{
  return bus_read(PROTO_I2C_LIGHT_SENSOR, value, 1) == 1;
}
