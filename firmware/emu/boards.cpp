// boards.cpp - see boards.h.
#include "boards.h"
#include "../src/proto_codes.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void emu_init(emu_boards_t *b)
{
  memset(b, 0, sizeof *b);
}

void emu_power_cycle(emu_boards_t *b)
{
  for (int i = 0; i < EMU_ENC_CHANNELS; i++) { b->enc_pending[i] = 0; }
}

static void emu_hex_event(char *ev, size_t evsz, uint8_t addr, const uint8_t *buf, uint8_t len)
{
  size_t n = (size_t)snprintf(ev, evsz, "i2c %u", addr);
  for (uint8_t i = 0; i < len && n + 4 < evsz; i++) {
    n += (size_t)snprintf(ev + n, evsz - n, " %02x", buf[i]);
  }
}

bool emu_i2c_write(emu_boards_t *b, uint8_t addr, const uint8_t *buf, uint8_t len,
                   char *ev, size_t evsz)
{
  (void)b;
  if (addr == PROTO_I2C_MOTOR_BOARD) {
    uint8_t low = len > 0 ? (uint8_t)(buf[0] & 0x1F) : 0;
    uint8_t motor = len > 0 ? (uint8_t)(buf[0] >> 5) : 0;
    if (len == 1 && buf[0] == 1) {
      snprintf(ev, evsz, "stopall");
      return true;
    }
    if (len == 1 && low == 16 && motor < PROTO_MOTOR_COUNT) {
      snprintf(ev, evsz, "float %u", motor);
      return true;
    }
    if (len == 2 && (low == (24 | 2 << 1) || low == (24 | 3 << 1)) && motor < PROTO_MOTOR_COUNT) {
      int p = (buf[1] * 100 + 127) / 255;            // back to whole percent
      if (low == (24 | 3 << 1)) { p = -p; }
      snprintf(ev, evsz, "motor %u %d", motor, p);
      return true;
    }
  }
  emu_hex_event(ev, evsz, addr, buf, len);
  return true;
}

uint8_t emu_i2c_read(emu_boards_t *b, uint8_t addr, uint8_t *buf, uint8_t len)
{
  if (addr == PROTO_I2C_ENCODER_BOARD) {
    for (uint8_t i = 0; i < len; i++) {
      int32_t v = 0;
      if (i < EMU_ENC_CHANNELS) {
        v = b->enc_pending[i];
        if (v > 127) { v = 127; }
        if (v < -128) { v = -128; }
        b->enc_pending[i] -= v;                        // the rest stays pending
      }
      buf[i] = (uint8_t)(int8_t)v;
    }
    b->enc_reads++;
    return len;
  }
  if (addr == PROTO_I2C_LIGHT_SENSOR) {
    for (uint8_t i = 0; i < len; i++) { buf[i] = b->light; }
    return len;
  }
  return 0;
}

// Strict integer: optional '-', digits, nothing else.
static bool emu_int(const char *s, long *out)
{
  if (*s == '\0') { return false; }
  char *end = 0;
  long v = strtol(s, &end, 10);
  if (*end != '\0' || (*s != '-' && (*s < '0' || *s > '9'))) { return false; }
  *out = v;
  return true;
}

uint8_t emu_side_line(emu_boards_t *b, const char *line)
{
  char tmp[160];
  size_t n = strlen(line);
  if (n >= sizeof tmp) { return EMU_SIDE_BAD; }
  memcpy(tmp, line, n + 1);
  while (n > 0 && (tmp[n - 1] == '\r' || tmp[n - 1] == ' ')) { tmp[--n] = '\0'; }
  char *tok[8];
  int nt = 0;
  for (char *p = strtok(tmp, " \t"); p && nt < 8; p = strtok(0, " \t")) { tok[nt++] = p; }
  if (nt == 0) { return EMU_SIDE_EMPTY; }
  if (strcmp(tok[0], "enc") == 0 && nt == 1 + EMU_ENC_CHANNELS) {
    long d[EMU_ENC_CHANNELS];
    for (int i = 0; i < EMU_ENC_CHANNELS; i++) {
      if (!emu_int(tok[1 + i], &d[i]) || d[i] < -1000000 || d[i] > 1000000) { return EMU_SIDE_BAD; }
    }
    for (int i = 0; i < EMU_ENC_CHANNELS; i++) { b->enc_pending[i] += (int32_t)d[i]; }
    return EMU_SIDE_ENC;
  }
  if (strcmp(tok[0], "light") == 0 && nt == 2) {
    long v;
    if (!emu_int(tok[1], &v) || v < 0 || v > 255) { return EMU_SIDE_BAD; }
    b->light = (uint8_t)v;
    return EMU_SIDE_LIGHT;
  }
  if (strcmp(tok[0], "reset") == 0 && nt == 1) { return EMU_SIDE_RESET; }
  if (strcmp(tok[0], "quit") == 0 && nt == 1) { return EMU_SIDE_QUIT; }
  return EMU_SIDE_BAD;
}
