// line.cpp - see line.h.
#include "line.h"

void line_init(line_t *line)
{
  line->len = 0;
  line->overflow = false;
  line->done = false;
  parse_tok_init(&line->tok);
}

uint8_t line_feed(line_t *line, uint8_t c)
{
  if (line->done) { line_init(line); }   // the caller has consumed the last line by now
  if (c == '\r' || c == '\n') {
    if (line->overflow) {
      line->done = true;
      return LINE_TOO_LONG;
    }
    if (line->len == 0) { return LINE_PENDING; }   // empty line (or the '\n' of "\r\n")
    line->done = true;
    return LINE_READY;
  }
  if (line->overflow) { return LINE_PENDING; }
  if (line->len >= PROTO_LINE_MAX) {
    line->overflow = true;
    return LINE_PENDING;
  }
  line->buf[line->len++] = (char)c;
  parse_tok_put(&line->tok, c);
  return LINE_PENDING;
}
