// parse_ref.h - the previous parser, kept as the reference for differential tests (see parse_ref.cpp).
#ifndef PARSE_REF_H
#define PARSE_REF_H

#include "../src/parse.h"

namespace parse_ref {
char parse_line(const char *buf, uint8_t len, bool crc_required, parse_msg_t *msg);
}

#endif
