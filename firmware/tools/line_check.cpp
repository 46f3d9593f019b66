// line_check.cpp - the board's own line check as a filter, for statistics over damaged lines.
//
//   build/venus_linecheck [crc|plain] < bytes
//
// Every byte of stdin goes through the firmware's line reader and parser (src/line.cpp,
// src/parse.cpp: exactly what the board runs), in CRC mode unless "plain" is given. Each line
// the board would accept is printed as "OFFSET LETTER SEQ M P M P ...", OFFSET being the index
// of its terminator in the input; refused and empty lines print nothing. tests/gateway feeds it
// millions of copies damaged by the fault relay's model to count the wrong commands that pass.
#include <stdio.h>
#include <string.h>

#include "line.h"
#include "parse.h"

int main(int argc, char **argv)
{
  bool crc = !(argc > 1 && strcmp(argv[1], "plain") == 0);
  static line_t line;
  static unsigned char buf[1 << 16];
  line_init(&line);
  long off = 0;
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, stdin)) > 0) {
    for (size_t i = 0; i < n; i++, off++) {
      if (line_feed(&line, buf[i]) != LINE_READY) { continue; }
      parse_msg_t m;
      if (parse_tokens(line.buf, &line.tok, crc, &m) != PARSE_OK) { continue; }
      printf("%ld %c %d", off, m.letter, (int)m.seq);
      for (uint8_t j = 0; j < m.nfixed; j++) { printf(" %ld", (long)m.fixed[j]); }
      for (uint8_t j = 0; j < m.npairs; j++) { printf(" %d %d", (int)m.motor[j], (int)m.power[j]); }
      printf("\n");
    }
  }
  return 0;
}
