/*
 * side_channel.h - the text lines on stdin/stdout described in firmware/SIDE_CHANNEL.md.
 *
 * Events go out as "<board clock us> <word> ..." with one write(2) a line, so a line is never
 * split or left in a buffer. Orders come in on stdin and are cut into lines here; main.c acts
 * on them.
 */
#ifndef VENUS_SIMAVR_SIDE_CHANNEL_H
#define VENUS_SIMAVR_SIDE_CHANNEL_H

#include <stddef.h>

/* fd: where events go (a private dup of the original stdout) */
void side_init(int fd);

/* print one event line; fmt is the text after the clock, without '\n'. Returns -1 once the
 * reader has gone away (EPIPE), so the caller can end. */
int side_event(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* the reader is gone: stop */
int side_broken(void);

/* read what stdin has and call on_line for every complete line (without '\n' or '\r').
 * Returns 0 on end of file, -1 on error, else the bytes read. */
typedef void (*side_line_fn)(char *line);
long side_read_orders(int fd, side_line_fn on_line);

#endif
