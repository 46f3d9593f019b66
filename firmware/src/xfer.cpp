// xfer.cpp - see xfer.h.
#include "xfer.h"
#include "bus.h"
#include "proto_codes.h"

bool xfer_byte(uint8_t value) { return bus_write(PROTO_I2C_RECEIVER_BOARD, &value, 1); }
