// line.h - non-blocking line reader: bytes in, whole lines out.
//
// The caller feeds every byte it has (line_feed never waits); a line ends at '\r' or '\n'.
// "\r\n" is a line and an empty line, and empty lines are dropped here, so all three endings of
// the facts file work with no lookahead. A line longer than PROTO_LINE_MAX is not cut into pieces
// that could each look like a command: the reader swallows the rest up to the terminator and
// reports LINE_TOO_LONG once, so that line too gets exactly one reply.
// Each byte kept is also handed to the parser's tokeniser as it arrives (running CRC-8, token
// boundaries, numbers, the letter): the AVR has ~86 us between two bytes at 115200, and the
// line's terminator then leaves only the final checks and the reply (parse_tokens).
#ifndef LINE_H
#define LINE_H

#include <stdint.h>
#include "parse.h"
#include "proto_codes.h"

enum line_status_t {
  LINE_PENDING = 0,   // nothing complete yet
  LINE_READY,         // line.buf[0..len) holds a line (no terminator, not NUL-terminated)
  LINE_TOO_LONG       // a line overflowed the buffer and has now ended; reply PROTO_REPLY_TOO_LONG
};

struct line_t {
  char buf[PROTO_LINE_MAX];
  uint8_t len;
  bool overflow;      // set when a byte did not fit: discard until the terminator
  bool done;          // the previous call returned a line: start afresh on the next byte
  parse_tok_t tok;    // buf[0..len) tokenised so far (for parse_tokens / exec_tokens)
};

void line_init(line_t *line);
uint8_t line_feed(line_t *line, uint8_t c);   // returns a line_status_t

#endif
