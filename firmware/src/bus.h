// bus.h - the I2C bus as the core uses it: every transfer goes through here.
//
// A transfer to a device that is gone ends at once with a NACK. A bus held low (a crushed wire,
// a board holding SDA) does not answer at all: the HAL's transfer runs into its timeout (3 ms on
// the Uno, Wire's own) and says so (hal_i2c_stuck). After such a timeout no transfer is tried
// for PROTO_BUS_RETRY_MS: they fail at once instead, so one pass of loop() is never held longer
// than one timeout, and the 128-byte serial receive buffer (11 ms of bytes at 115200) never
// overflows while the bus is stuck. The first transfer after the retry time tries the bus again.
// Whoever sends must therefore expect refusals: the motor board's orders are sent again (mboard.h).
#ifndef BUS_H
#define BUS_H

#include <stdint.h>

void bus_init(void);
bool bus_write(uint8_t addr, const uint8_t *buf, uint8_t len);
uint8_t bus_read(uint8_t addr, uint8_t *buf, uint8_t len);   // bytes read, 0 when none
bool bus_stuck(void);              // the last transfer tried timed out and the retry time runs
uint16_t bus_timeouts(void);       // transfers that timed out since boot (diagnostics)
uint16_t bus_skipped(void);        // transfers refused while the bus was stuck

#endif
