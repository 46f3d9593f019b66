// bus.cpp - see bus.h.
#include "bus.h"
#include "hal.h"
#include "proto_codes.h"

static bool bus_down;
static uint32_t bus_retry_at;
static uint16_t bus_n_timeouts;
static uint16_t bus_n_skipped;

void bus_init(void)
{
  bus_down = false;
  bus_retry_at = 0;
  bus_n_timeouts = 0;
  bus_n_skipped = 0;
}

// May a transfer be tried now? Counts the refused ones.
static bool bus_may_try(void)
{
  if (bus_down && (int32_t)(hal_millis() - bus_retry_at) < 0) {
    bus_n_skipped++;
    return false;
  }
  return true;
}

static void bus_after(void)
{
  if (hal_i2c_stuck()) {
    bus_down = true;
    bus_retry_at = hal_millis() + PROTO_BUS_RETRY_MS;
    bus_n_timeouts++;
  } else {
    bus_down = false;
  }
}

bool bus_write(uint8_t addr, const uint8_t *buf, uint8_t len)
{
  if (!bus_may_try()) { return false; }
  bool ok = hal_i2c_write(addr, buf, len);
  bus_after();
  return ok;
}

uint8_t bus_read(uint8_t addr, uint8_t *buf, uint8_t len)
{
  if (!bus_may_try()) { return 0; }
  uint8_t n = hal_i2c_read(addr, buf, len);
  bus_after();
  return n;
}

bool bus_stuck(void) { return bus_down && (int32_t)(hal_millis() - bus_retry_at) < 0; }
uint16_t bus_timeouts(void) { return bus_n_timeouts; }
uint16_t bus_skipped(void) { return bus_n_skipped; }
