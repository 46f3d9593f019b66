/* uart_bridge.c - pty <-> USART0 at wire pace (see uart_bridge.h) */
#include "uart_bridge.h"
#include "side_channel.h"
#include "board.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "avr_uart.h"
#include "sim_cycle_timers.h"
#include "sim_irq.h"

/* ATmega328P USART0 registers in data space */
#define REG_UCSR0A 0xc0 /* U2X0: bit 1 */
#define REG_UCSR0B 0xc1 /* RXEN0: bit 4, UCSZ02: bit 2 */
#define REG_UCSR0C 0xc2 /* UPM01: bit 5, USBS0: bit 3, UCSZ01..0: bits 2..1 */
#define REG_UBRR0L 0xc4
#define REG_UBRR0H 0xc5
#define BIT_RXEN0  4

enum { PORT_FROM_AVR = 0, PORT_XON, PORT_XOFF, PORT_IRQS };
static const char *port_irq_names[PORT_IRQS] = { "8<uart.out", "8<uart.xon", "8<uart.xoff" };

static avr_t *avr;
static avr_irq_t *port_irq;   /* our inputs: bytes out of the AVR, XON, XOFF */
static avr_irq_t *uart_input; /* simavr's UART_IRQ_INPUT */
static avr_uart_t *uart;       /* simavr's USART0, to correct its byte time */
static int sink_fd = -1;
static unsigned long dropped_out;

/* PC -> board queue: a ring; 16 KB is far more than any client writes ahead of the wire */
#define QUEUE_SIZE 16384
static uint8_t queue[QUEUE_SIZE];
static size_t q_head, q_len;

static int xoff;    /* simavr's FIFO is full: hold the queue */
static int feeding; /* the feed timer is registered */
/* the cycle the last byte entered the AVR: the next one may come a byte time later */
static avr_cycle_count_t last_feed;
static int fed_since_reset;
/* the AVR's cycle at the wall time the queued bytes arrived: none enters before it */
static avr_cycle_count_t arrived;

static int trace_rx;

void uart_bridge_trace_rx(int on) { trace_rx = on; }
size_t uart_bridge_room(void) { return QUEUE_SIZE - q_len; }
size_t uart_bridge_pending(void) { return q_len; }
void uart_bridge_set_sink(int fd) { sink_fd = fd; }

static int receiver_enabled(void) { return (avr->data[REG_UCSR0B] >> BIT_RXEN0) & 1; }

static avr_cycle_count_t feed(struct avr_t *a, avr_cycle_count_t when, void *param)
{
	(void)a; (void)param;
	if (!q_len || xoff) {
		feeding = 0; /* XON (or a push) starts us again */
		return 0;
	}
	if (!receiver_enabled())
		return when + BOARD_CYCLES_PER_BYTE; /* Serial.begin() has not run yet: wait */
	uint8_t b = queue[q_head];
	q_head = (q_head + 1) % QUEUE_SIZE;
	q_len--;
	last_feed = when;
	fed_since_reset = 1;
	avr_raise_irq(uart_input, b); /* may call xoff_in() before returning */
	if (trace_rx && (b == '\r' || b == '\n'))
		side_event("rx"); /* a line's end reached the board: its clock now */
	if (!q_len) {
		feeding = 0;
		return 0;
	}
	return when + BOARD_CYCLES_PER_BYTE;
}

/* Bytes enter simavr's UART at least a byte time apart, as they leave the PC on the wire.
 * simavr itself raises RXC a byte time (at the board's baud rate) after a byte enters an
 * empty receiver, which stands for that byte's own time on the wire; so a byte the PC has
 * just handed over goes in at once, not a byte time later. */
static void start_feeding(void)
{
	if (feeding || xoff || !q_len)
		return;
	avr_cycle_count_t now = avr->cycle;
	avr_cycle_count_t due = now + 1;
	if (fed_since_reset && last_feed + BOARD_CYCLES_PER_BYTE > due)
		due = last_feed + BOARD_CYCLES_PER_BYTE;
	if (arrived > due)
		due = arrived; /* the AVR is behind the wall clock, or asleep: not before they came */
	feeding = 1;
	avr_cycle_timer_register(avr, due - now, feed, NULL);
}

void uart_bridge_push(const uint8_t *bytes, size_t n, avr_cycle_count_t arrival)
{
	if (!q_len)
		arrived = arrival;
	for (size_t i = 0; i < n && q_len < QUEUE_SIZE; i++, q_len++)
		queue[(q_head + q_len) % QUEUE_SIZE] = bytes[i];
	start_feeding();
}

void uart_bridge_on_reset(void)
{
	feeding = 0; /* avr_reset() cleared every cycle timer, ours too */
	arrived = 0;
	xoff = 0;
	fed_since_reset = 0;
	start_feeding();
}

void uart_bridge_rebase(void)
{
	arrived = 0;
	if (feeding) {
		avr_cycle_timer_cancel(avr, feed, NULL);
		feeding = 0;
		start_feeding();
	}
}

static void out_byte(struct avr_irq_t *irq, uint32_t value, void *param)
{
	(void)irq; (void)param;
	if (sink_fd < 0)
		return;
	uint8_t b = (uint8_t)value;
	for (;;) {
		ssize_t w = write(sink_fd, &b, 1);
		if (w == 1)
			return;
		if (w < 0 && errno == EINTR)
			continue;
		/* the client does not read and the pty is full (or it just went away): the byte
		 * is lost, as it would be on a wire nobody listens to */
		if (dropped_out++ == 0)
			fprintf(stderr, "venus_simavr: pty full or closed, dropping board output\n");
		return;
	}
}

static void xon_in(struct avr_irq_t *irq, uint32_t value, void *param)
{
	(void)irq; (void)value; (void)param;
	xoff = 0;
	start_feeding();
}

static void xoff_in(struct avr_irq_t *irq, uint32_t value, void *param)
{
	(void)irq; (void)value; (void)param;
	xoff = 1;
}

/* simavr 1.6 counts a parity bit in every frame, parity or not (11 bits for 8N1): its UART
 * would run 10% slower than the board's, at 93.5 us a byte instead of 85 us at 117647 baud
 * (what Serial.begin(115200) gets on a 16 MHz Uno with U2X). After each write to the baud
 * and frame registers, set its byte time from the frame the firmware actually configured. */
static void correct_byte_time(struct avr_t *a, avr_io_addr_t addr, uint8_t v, void *param)
{
	/* where simavr has its own handler it ran first and stored what it should (it keeps the
	 * flag bits of UCSR0A, say); elsewhere the value is ours to store */
	if (param)
		avr_core_watch_write(a, addr, v);
	if (!uart)
		return;
	static const uint8_t data_bits[8] = { 5, 6, 7, 8, 8, 8, 8, 9 };
	uint8_t c = a->data[REG_UCSR0C];
	unsigned ubrr = a->data[REG_UBRR0L] | (a->data[REG_UBRR0H] & 0x0f) << 8;
	unsigned cycles_per_bit = (ubrr + 1) * ((a->data[REG_UCSR0A] & 0x02) ? 8 : 16);
	unsigned size = ((c >> 1) & 3) | (a->data[REG_UCSR0B] & 0x04);
	unsigned bits = 1 + data_bits[size] + ((c >> 5) & 1) + 1 + ((c >> 3) & 1);
	uart->cycles_per_byte = cycles_per_bit * bits;
}

static avr_uart_t *find_uart0(avr_t *a)
{
	for (avr_io_t *io = a->io_port; io; io = io->next)
		if (io->kind && !strcmp(io->kind, "uart") && ((avr_uart_t *)io)->name == '0')
			return (avr_uart_t *)io;
	return NULL;
}

void uart_bridge_attach(avr_t *a)
{
	avr = a;
	/* simavr's UART would print lines on its own stdout and nap when the firmware polls the
	 * receiver; we pace the whole AVR ourselves and stdout is the side channel */
	uint32_t flags = 0;
	avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
	flags &= ~(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
	avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);

	port_irq = avr_alloc_irq(&avr->irq_pool, 0, PORT_IRQS, port_irq_names);
	avr_irq_register_notify(port_irq + PORT_FROM_AVR, out_byte, NULL);
	avr_irq_register_notify(port_irq + PORT_XON, xon_in, NULL);
	avr_irq_register_notify(port_irq + PORT_XOFF, xoff_in, NULL);
	avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
			port_irq + PORT_FROM_AVR);
	avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
			port_irq + PORT_XON);
	avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
			port_irq + PORT_XOFF);
	uart_input = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);

	uart = find_uart0(avr);
	if (!uart)
		fprintf(stderr, "venus_simavr: no USART0 found; byte times left to simavr\n");
	static const avr_io_addr_t frame_regs[] = { REG_UCSR0A, REG_UCSR0B, REG_UCSR0C, REG_UBRR0L, REG_UBRR0H };
	for (unsigned i = 0; i < sizeof frame_regs / sizeof frame_regs[0]; i++) {
		avr_io_addr_t r = frame_regs[i];
		int store = avr->io[AVR_DATA_TO_IO(r)].w.c == NULL;
		avr_register_io_write(avr, r, correct_byte_time, store ? (void *)1 : NULL);
	}
}
