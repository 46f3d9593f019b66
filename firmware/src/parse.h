// parse.h - one line of text to one checked command, or the one reply that says why not.
//
// The checks run in a fixed order so that each bad line has exactly one answer, and so that a
// corrupted line is called corrupted (C) before anything else is concluded from its contents:
//   1. blank line                       -> PARSE_EMPTY (no reply at all)
//   2. '*HH' CRC token malformed        -> B;  CRC mismatch -> C
//      CRC mode on and no CRC token     -> C  (every line, H included: a gateway handshakes
//                                              with `H 1 *HH`, valid in either mode)
//   3. first token not a command letter -> U
//   4. a parameter is not an integer    -> B;  more than PROTO_DIGITS_MAX digits -> O
//   5. wrong number of parameters       -> K
//   6. legacy checksum mismatch         -> C  (checked before ranges: a corrupted value is a
//                                              corruption, not a request to refuse)
//   7. any value out of its range       -> O
// Duplicate seq, buffer full and bus errors are decided later, by the executor.
#ifndef PARSE_H
#define PARSE_H

#include <stdint.h>
#include "proto_codes.h"

#define PARSE_OK 0
#define PARSE_EMPTY 1

// The command letters, as indexes into the command table (same order as protocol.json).
#define PARSE_ENUM_CMD(letter, name, seq, nfixed, p0, p1, lastopt, pairs) PARSE_CMD_##name,
enum parse_cmd_t { PROTO_COMMANDS(PARSE_ENUM_CMD) PARSE_CMD_COUNT };
#undef PARSE_ENUM_CMD

struct parse_msg_t {
  char letter;
  uint8_t cmd;                          // parse_cmd_t
  int8_t seq;                           // -1 when the line carries none
  bool has_crc;                         // a valid '*HH' token was present
  uint8_t nfixed;                       // fixed parameters given (H may omit its flag)
  int32_t fixed[2];                     // the command's own parameters, after seq and checksum
  uint8_t npairs;                       // (motor power) pairs
  uint8_t motor[PROTO_PAIRS_MAX];
  int8_t power[PROTO_PAIRS_MAX];
};

// crc_required: the executor's CRC mode. Returns PARSE_OK, PARSE_EMPTY or a PROTO_REPLY_* code.
char parse_line(const char *buf, uint8_t len, bool crc_required, parse_msg_t *msg);

// The command table entry's letter for a parse_cmd_t (for tests and diagnostics).
char parse_letter(uint8_t cmd);

#endif
