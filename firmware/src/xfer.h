// xfer.h - I2C byte transfer: T writes one byte to the receiver board at address 69.
#ifndef XFER_H
#define XFER_H

#include <stdint.h>

bool xfer_byte(uint8_t value);        // false when the receiver did not acknowledge

#endif
