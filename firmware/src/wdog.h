// wdog.h - the V watchdog: fail silent when the host goes quiet (comma.ai panda's heartbeat).
//
// V runs motors "forever", which over a radio link means until the link drops and the robot
// leaves the pitch. Every executed state-changing command (any command with a seq, and T) feeds
// the watchdog; queries and duplicates do not, since a host stuck resending one line is not a
// host that is driving. When a motor runs under V and nothing fed the watchdog for its time
// (PROTO_WDOG_DEFAULT_MS, or what W set), every motor is stopped and the job buffer dropped.
// M, R and jobs end on their own and are not watched while no V motor runs.
#ifndef WDOG_H
#define WDOG_H

#include <stdint.h>

void wdog_init(uint32_t now);
void wdog_set(uint32_t ms);
uint32_t wdog_timeout(void);
void wdog_feed(uint32_t now);
bool wdog_tick(uint32_t now);          // true when it has just stopped the motors (flushed)
uint16_t wdog_trips(void);

#endif
