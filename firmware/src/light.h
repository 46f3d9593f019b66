// light.h - the light sensor at I2C address 57 (the ball sensor in the grabber).
//
// Set up once at boot by writing 0x43 0x18 0x03 in one transfer; then a 1-byte read gives the
// reflected light. The red ball reads high; so, sometimes, does a white pitch line.
#ifndef LIGHT_H
#define LIGHT_H

#include <stdint.h>

bool light_setup(void);
bool light_read(uint8_t *value);      // false when the sensor did not answer

#endif
