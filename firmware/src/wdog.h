// wdog.h - the watchdog: fail silent when the host goes quiet (comma.ai panda's heartbeat).
//
// Whatever dies (the gateway, the PC, the radio), the motors stop: while any motor runs, under
// V, M, R or a job, and no line has been accepted for the watchdog time, every motor is stopped
// (one stop-all byte) and the job buffer dropped. M, R and jobs end by themselves when all goes
// well; the watchdog is what ends them when it does not (an R whose encoder board died, say,
// with the PC gone too). An accepted line is one that passed its checks, whatever it asks:
// commands, queries (the original PC waits for a move to end by resending I every 0.3 s) and
// handshakes feed it. Refused lines (a corrupted line, the gateway's CRC-less probe in CRC mode)
// and duplicates do not: a host stuck resending one line is not a host that is driving.
//
// The time: PROTO_WDOG_DEFAULT_MS (1.5 s) after a reset and in the original format, long enough
// for the original PC software's timed sequences as it wrote them; PROTO_WDOG_CRC_DEFAULT_MS
// (250 ms) after `H 1`; W sets it until the next H or reset. The Venus gateway sets it at each
// handshake (robots/default.yaml's watchdog_ms) and refreshes well within it.
#ifndef WDOG_H
#define WDOG_H

#include <stdint.h>

void wdog_init(uint32_t now);
void wdog_set(uint32_t ms);
void wdog_set_default(bool crc_mode);  // the default of a format (at H)
uint32_t wdog_timeout(void);
void wdog_feed(uint32_t now);
bool wdog_tick(uint32_t now);          // true when it has just stopped the motors (flushed)
uint16_t wdog_trips(void);

#endif
