// exec.h - executor: a parsed line becomes motor orders and exactly one reply byte.
//
// The motor orders are only queued (motor.h): the caller sends the reply, then motor_flush()
// writes them. A and T do their own I2C here, since their reply depends on it.
//
// Owns the protocol state a line can change: the last accepted seq (for duplicates) and the
// CRC mode. A seq command whose seq equals the last accepted one is a resend of a line whose
// reply was lost: it is answered D and not executed again. Only a command that was executed
// (answered D) takes its seq; one refused with X or E can be resent with the same seq.
#ifndef EXEC_H
#define EXEC_H

#include <stdint.h>
#include "parse.h"

void exec_init(void);
// Returns the reply byte, or 0 for a blank line (no reply).
char exec_line(const char *buf, uint8_t len, uint32_t now);
// The same for a line the line reader has tokenised as it arrived (line_t's buf and tok).
char exec_tokens(const char *buf, parse_tok_t *tok, uint32_t now);
bool exec_crc_mode(void);
int8_t exec_last_seq(void);          // -1 after reset or H

#endif
