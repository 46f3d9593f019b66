// crc8.cpp - see crc8.h.
#include "crc8.h"
#include "proto_codes.h"

uint8_t crc8_update(uint8_t crc, uint8_t byte)
{
  crc ^= byte;
  for (uint8_t i = 0; i < 8; i++) {
    // MSB first: shift out the top bit, fold the polynomial in when it was set.
    crc = (crc & 0x80) ? (uint8_t)((crc << 1) ^ PROTO_CRC8_POLY) : (uint8_t)(crc << 1);
  }
  return crc;
}

uint8_t crc8_buf(const char *buf, uint8_t len)
{
  uint8_t crc = PROTO_CRC8_INIT;
  for (uint8_t i = 0; i < len; i++) { crc = crc8_update(crc, (uint8_t)buf[i]); }
  return crc;
}
