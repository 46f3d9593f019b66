// crc8.h - CRC-8/SMBUS (poly 0x07, init 0, not reflected, no final xor) over a line's body.
//
// Why CRC-8 and not the original sum of |params|: the sum cannot see a changed command letter,
// a changed seq (seq is not summed), a sign flip (|-50| = |50|) or two swapped parameters. A
// CRC-8 detects every error burst of up to 8 bits, so any one changed character, and all but 1
// in 256 of the rest. A 256-byte table in flash: the line reader runs it on each byte as it
// arrives (line.h), so the CRC of a line is known when its terminator comes.
#ifndef CRC8_H
#define CRC8_H

#include <stdint.h>

uint8_t crc8_update(uint8_t crc, uint8_t byte);
uint8_t crc8_buf(const char *buf, uint8_t len);

#endif
