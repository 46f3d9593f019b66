// boards.h - the three I2C boards, emulated, for the host build and the tests.
//
// Portable C++ (no OS calls). The motor board decodes each write into one side-channel event
// exactly as firmware/SIDE_CHANNEL.md words it (`motor M P`, `float M`, `stopall`, else
// `i2c ADDR HH..`); the encoder board keeps pending counts fed by `enc` lines and hands them out
// clamped to -128..127 per 5-byte read; the light sensor answers a 1-byte read with its value.
#ifndef EMU_BOARDS_H
#define EMU_BOARDS_H

#include <stddef.h>
#include <stdint.h>

#define EMU_ENC_CHANNELS 5
#define EMU_EVENT_MAX 160

struct emu_boards_t {
  int32_t enc_pending[EMU_ENC_CHANNELS];
  uint8_t light;
  uint32_t enc_reads;        // 5-byte reads served (tests check the poll rate)
};

enum emu_side_t { EMU_SIDE_BAD = 0, EMU_SIDE_ENC, EMU_SIDE_LIGHT, EMU_SIDE_RESET, EMU_SIDE_QUIT,
                  EMU_SIDE_EMPTY };

void emu_init(emu_boards_t *b);
// A power cycle of the robot: the encoder board forgets its pending counts.
void emu_power_cycle(emu_boards_t *b);
// Decode a write; ev receives the event text without the timestamp. Every write is acked.
bool emu_i2c_write(emu_boards_t *b, uint8_t addr, const uint8_t *buf, uint8_t len,
                   char *ev, size_t evsz);
uint8_t emu_i2c_read(emu_boards_t *b, uint8_t addr, uint8_t *buf, uint8_t len);
// Apply one side-channel line (no '\n'). enc and light act on b; reset/quit are for the caller.
uint8_t emu_side_line(emu_boards_t *b, const char *line);

#endif
