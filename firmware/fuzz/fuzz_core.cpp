// fuzz_core.cpp - libFuzzer target: line reader + parser + executor + schedulers, on the fake HAL.
//
// The input is a script of chunks. Each chunk starts with a control byte c:
//   c & 3 == 0   the next (c >> 2) bytes arrive on the serial line
//   c & 3 == 1   (c >> 2) * 7 ms of board time pass, polled every millisecond
//   c & 3 == 2   the next 5 bytes are signed encoder counts (an `enc` side-channel line)
//   c & 3 == 3   the next byte is the light sensor's value
// tools/fuzz_seeds.py writes every line of the shared vectors in this form as seeds.
// Besides, the whole input (its first 255 bytes) is parsed as one buffer by parse_line and by the
// previous parser (test/parse_ref.cpp) in both CRC modes: same reply, same message if accepted.
// Besides the sanitizers, three invariants are checked and trap when broken:
//   - every reply byte is one of protocol.json's reply codes;
//   - one reply per line: a terminated non-blank line (or an overflowing one) gets one, a blank
//     one none; except an I or Y query, which may get none (the original format's silence about
//     a running motor);
//   - every I2C write is a well-formed motor-board order, the light setup or a T byte.
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <string>

#include "../src/parse.h"
#include "../src/proto_codes.h"
#include "../test/parse_ref.h"
#include "../src/venus.h"
#include "../test/fake_hal.h"

namespace {

const char REPLIES[] = {PROTO_REPLY_DONE, PROTO_REPLY_NO, PROTO_REPLY_UNKNOWN, PROTO_REPLY_CHECKSUM,
                        PROTO_REPLY_FULL, PROTO_REPLY_TOO_LONG, PROTO_REPLY_BAD_TOKEN,
                        PROTO_REPLY_COUNT, PROTO_REPLY_RANGE, PROTO_REPLY_BUS, 0};

// Counts the replies the bytes so far must have produced.
struct line_model {
  size_t len = 0;
  bool blank = true;
  size_t expected = 0;        // at most this many replies
  size_t silent_ok = 0;       // of which this many may be missing (I/Y queries)
  char first = 0;             // the line's first token's first byte
  uint8_t first_len = 0;      // and its length so far (2 means "longer than one byte")
  bool in_first = false;
  void feed(uint8_t c)
  {
    if (c == '\r' || c == '\n') {
      if (len > PROTO_LINE_MAX || (len > 0 && !blank)) {
        expected++;
        if (len <= PROTO_LINE_MAX && first_len == 1 && (first == 'I' || first == 'Y')) { silent_ok++; }
      }
      len = 0;
      blank = true;
      first = 0;
      first_len = 0;
      in_first = false;
      return;
    }
    len++;
    bool sep = c == ' ' || c == '\t';
    if (!sep && blank) {
      first = (char)c;
      in_first = true;
    } else if (!sep && in_first && first_len < 2) {
      first_len++;
    }
    if (sep) { in_first = false; }
    if (!sep && in_first && first_len == 0) { first_len = 1; }
    if (!sep) { blank = false; }
  }
};

void check_parse_diff(const uint8_t *data, size_t size)
{
  uint8_t len = (uint8_t)(size > 255 ? 255 : size);
  const char *buf = (const char *)data;
  for (int crc = 0; crc < 2; crc++) {
    parse_msg_t a, b;
    char ra = parse_line(buf, len, crc != 0, &a);
    char rb = parse_ref::parse_line(buf, len, crc != 0, &b);
    bool eq = ra == rb;
    if (eq && ra == PARSE_OK) {
      eq = a.letter == b.letter && a.cmd == b.cmd && a.seq == b.seq && a.has_crc == b.has_crc &&
           a.nfixed == b.nfixed && a.npairs == b.npairs;
      for (uint8_t i = 0; eq && i < a.nfixed; i++) { eq = a.fixed[i] == b.fixed[i]; }
      for (uint8_t i = 0; eq && i < a.npairs; i++) { eq = a.motor[i] == b.motor[i] && a.power[i] == b.power[i]; }
    }
    if (!eq) {
      fprintf(stderr, "parse_line differs from the reference: %d vs %d\n", ra, rb);
      __builtin_trap();
    }
  }
}

void check_events()
{
  for (const std::string &e : fake::take_events()) {
    int m = -1, p = 0;
    char tail[8];
    if (e == "stopall") { continue; }
    if (sscanf(e.c_str(), "float %d%1s", &m, tail) == 1 && m >= 0 && m < PROTO_MOTOR_COUNT) { continue; }
    if (sscanf(e.c_str(), "motor %d %d%1s", &m, &p, tail) == 2 && m >= 0 && m < PROTO_MOTOR_COUNT &&
        p >= -100 && p <= 100) { continue; }   // 0: the original format's run at 0
    if (e == "i2c 57 43 18 03") { continue; }
    if (strncmp(e.c_str(), "i2c 69 ", 7) == 0 && e.size() == 9) { continue; }
    fprintf(stderr, "unexpected I2C write: %s\n", e.c_str());
    __builtin_trap();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  check_parse_diff(data, size);
  fake::Board board;
  line_model model;
  size_t replies = 0;
  size_t i = 0;
  while (i < size) {
    uint8_t c = data[i++];
    uint8_t n = (uint8_t)(c >> 2);
    switch (c & 3) {
      case 0: {
        if (n > size - i) { n = (uint8_t)(size - i); }
        std::string bytes((const char *)data + i, n);
        i += n;
        for (uint8_t b : bytes) { model.feed(b); }
        std::string out = board.send(bytes);
        for (char r : out) {
          if (!strchr(REPLIES, r) || r == 0) {
            fprintf(stderr, "unknown reply byte 0x%02x\n", (uint8_t)r);
            __builtin_trap();
          }
        }
        replies += out.size();
        break;
      }
      case 1: board.run_ms((uint32_t)n * 7u); break;
      case 2:
        for (int k = 0; k < 5 && i < size; k++) { fake::boards().enc_pending[k] += (int8_t)data[i++]; }
        board.run_ms(1);
        break;
      default:
        if (i < size) { fake::boards().light = data[i++]; }
        break;
    }
    check_events();
    if (replies > model.expected || replies + model.silent_ok < model.expected) {
      fprintf(stderr, "%zu replies for %zu lines (%zu queries)\n", replies, model.expected, model.silent_ok);
      __builtin_trap();
    }
  }
  return 0;
}
