// parse.h - one line of text to one checked command, or the one reply that says why not.
//
// The checks run in a fixed order so that each bad line has exactly one answer, and so that a
// corrupted line is called corrupted (C) before anything else is concluded from its contents:
//   1. blank line                       -> PARSE_EMPTY (no reply at all)
//   2. '*HH' CRC token malformed        -> B;  CRC mismatch -> C
//      CRC mode on and no CRC token     -> C  (every line, H included: a gateway handshakes
//                                              with `H 1 *HH`, valid in either mode)
//      CRC mode on, spelling not canonical -> C (see parse_tokens: the damage a CRC-8 alone
//                                              lets through one time in 256 is refused outright)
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

// Raw numbers kept for a line: the parameters after the letter (a line with more is a K anyway).
#define PARSE_RAW_MAX (PROTO_PARAMS_MAX + 1)

// What parse_tok_put has learnt of a line so far, one byte at a time: the line reader runs it on
// each byte as it arrives, so that after the terminator only the checks above remain. Tokens are
// runs of bytes other than ' ' and '\t' (a '\r' inside a buffer is a token byte, as before).
struct parse_tok_t {
  uint8_t pos;            // bytes put
  uint8_t ntok;           // tokens started
  bool in_tok;            // the last byte put was a token byte
  uint8_t crc;            // CRC-8 of bytes [0, pos)
  uint8_t crc_sp;         // CRC-8 of the bytes before the last separator put
  uint8_t crc_last;       // CRC-8 of the bytes before the separator in front of the last token
  uint8_t cmd;            // token 0 as a parse_cmd_t, PARSE_CMD_COUNT if it is none
  uint8_t last_start;     // start and length of the last token
  uint8_t last_len;
  uint8_t ndig;           // current token: digits (saturating at PROTO_DIGITS_MAX + 1)
  bool neg;               //   a leading '-'
  bool bad;               //   a byte that is no digit (or a '-' not in front)
  int32_t v;              //   the value of its first PROTO_DIGITS_MAX digits
  uint8_t worst;          // worst number status of the parameters closed so far (PARSE_TOK_*)
  uint8_t worst_prev;     // the same before the last token closed (it may be the '*HH' token)
  uint8_t lead;           // separators before the first token (saturating)
  uint8_t first_c;        // the current token's first byte
  bool canon;             // so far the canonical spelling (parse_tokens: CRC mode requires it)
  int32_t raw[PARSE_RAW_MAX];   // tokens 1.. as numbers (0 where not a number)
};

void parse_tok_init(parse_tok_t *t);
void parse_tok_put(parse_tok_t *t, uint8_t c);

// buf[0..t->pos) are the bytes t was fed. crc_required: the executor's CRC mode. Returns
// PARSE_OK, PARSE_EMPTY or a PROTO_REPLY_* code. Closes t's last token (t is used up).
char parse_tokens(const char *buf, parse_tok_t *t, bool crc_required, parse_msg_t *msg);

// The same for a whole buffer at once (tokenised here): len may be up to 255.
char parse_line(const char *buf, uint8_t len, bool crc_required, parse_msg_t *msg);

// The command table entry's letter for a parse_cmd_t (for tests and diagnostics).
char parse_letter(uint8_t cmd);

#endif
