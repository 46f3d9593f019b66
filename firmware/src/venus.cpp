// venus.cpp - see venus.h.
#include "venus.h"
#include "bus.h"
#include "encoder.h"
#include "exec.h"
#include "hal.h"
#include "jobs.h"
#include "light.h"
#include "line.h"
#include "mboard.h"
#include "motor.h"
#include "proto_codes.h"
#include "wdog.h"

static line_t venus_line;

void venus_boot(void)
{
  uint32_t now = hal_millis();
  line_init(&venus_line);
  bus_init();
  exec_init();
  motor_init();
  jobs_init();
  enc_init(now);
  wdog_init(now);
  mboard_stop_all();     // written at once, the first I2C write after a reset (not queued)
  light_setup();
}

void venus_poll(void)
{
  for (uint8_t n = 0; n < VENUS_RX_BURST; n++) {
    int16_t c = hal_serial_read();
    if (c < 0) { break; }
    uint8_t st = line_feed(&venus_line, (uint8_t)c);
    char reply = 0;
    if (st == LINE_READY) { reply = exec_tokens(venus_line.buf, &venus_line.tok, hal_millis()); }
    else if (st == LINE_TOO_LONG) { reply = PROTO_REPLY_TOO_LONG; }
    if (reply) { hal_serial_write((uint8_t)reply); }
    // The line's motor-board orders were queued by exec_tokens: written now, after the reply byte
    // is with the UART, so the host's next line is already on its way during the transfers.
    mboard_flush();
  }
  uint32_t now = hal_millis();
  enc_poll(now);
  motor_tick(now);
  jobs_tick(now);
  wdog_tick(now);
}
