// wdog.cpp - see wdog.h.
#include "wdog.h"
#include "jobs.h"
#include "motor.h"
#include "proto_codes.h"

static uint32_t wdog_ms;
static uint32_t wdog_last;
static uint16_t wdog_count;

void wdog_init(uint32_t now)
{
  wdog_ms = PROTO_WDOG_DEFAULT_MS;
  wdog_last = now;
  wdog_count = 0;
}

void wdog_set(uint32_t ms) { wdog_ms = ms; }
void wdog_set_default(bool crc_mode) { wdog_ms = crc_mode ? PROTO_WDOG_CRC_DEFAULT_MS : PROTO_WDOG_DEFAULT_MS; }
uint32_t wdog_timeout(void) { return wdog_ms; }
void wdog_feed(uint32_t now) { wdog_last = now; }
uint16_t wdog_trips(void) { return wdog_count; }

bool wdog_tick(uint32_t now)
{
  if (now - wdog_last < wdog_ms || (motor_all_idle() && !jobs_busy())) { return false; }
  motor_stop_all();
  jobs_clear();
  motor_flush();        // the stop-all goes out now, not after some later reply
  wdog_count++;
  return true;
}
