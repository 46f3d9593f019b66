// rom.h - constant tables that stay in flash on the AVR.
//
// avr-gcc copies every `const` array into the 2 KB of RAM at boot unless it is PROGMEM, and a
// PROGMEM array must then be read with pgm_read_*. On the host both are plain memory.
#ifndef ROM_H
#define ROM_H

#include <stdint.h>
#include <string.h>

#ifdef __AVR__
#include <avr/pgmspace.h>
#define VENUS_ROM PROGMEM
#define rom_copy(dst, src, n) memcpy_P((dst), (src), (n))
#define rom_i32(p) ((int32_t)pgm_read_dword(p))
#define rom_u8(p) ((uint8_t)pgm_read_byte(p))
#else
#define VENUS_ROM
#define rom_copy(dst, src, n) memcpy((dst), (src), (n))
#define rom_i32(p) (*(const int32_t *)(p))
#define rom_u8(p) (*(const uint8_t *)(p))
#endif

#endif
