/* side_channel.c - event lines out, order lines in (see side_channel.h) */
#include "side_channel.h"
#include "board.h"

#include <errno.h>
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

static int out_fd = -1;
static int out_broken;

/* an order line is a few dozen bytes; anything longer is garbage and is dropped whole */
#define ORDER_MAX 256
static char order[ORDER_MAX];
static size_t order_len;
static int order_overflow;

void side_init(int fd) { out_fd = fd; }

int side_broken(void) { return out_broken; }

int side_event(const char *fmt, ...)
{
	char line[512];
	int n = snprintf(line, sizeof line, "%" PRIu64 " ", board_clock_us());
	va_list ap;
	va_start(ap, fmt);
	n += vsnprintf(line + n, sizeof line - (size_t)n - 1, fmt, ap);
	va_end(ap);
	if (n > (int)sizeof line - 2)
		n = (int)sizeof line - 2;
	line[n++] = '\n';

	for (int off = 0; off < n && !out_broken;) {
		ssize_t w = write(out_fd, line + off, (size_t)(n - off));
		if (w > 0)
			off += (int)w;
		else if (w < 0 && errno != EINTR)
			out_broken = 1;
	}
	return out_broken ? -1 : 0;
}

long side_read_orders(int fd, side_line_fn on_line)
{
	char buf[1024];
	ssize_t n = read(fd, buf, sizeof buf);
	if (n < 0)
		return (errno == EINTR || errno == EAGAIN) ? 1 : -1;
	for (ssize_t i = 0; i < n; i++) {
		char c = buf[i];
		if (c == '\n' || c == '\r') {
			if (order_overflow) {
				fprintf(stderr, "venus_simavr: ignored an order line longer than %d bytes\n", ORDER_MAX);
			} else if (order_len) {
				order[order_len] = 0;
				on_line(order);
			}
			order_len = 0;
			order_overflow = 0;
		} else if (order_len < ORDER_MAX - 1) {
			order[order_len++] = c;
		} else {
			order_overflow = 1;
		}
	}
	return n;
}
