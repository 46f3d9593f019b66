/* i2c_bus.c - motor board, encoder board and light sensor on the TWI (see i2c_bus.h) */
#include "i2c_bus.h"
#include "side_channel.h"

#include <stdio.h>
#include <string.h>

#include "avr_twi.h"
#include "sim_irq.h"

/* our end of the bus: [0] carries simavr's messages to us, [1] our answers to simavr */
enum { BUS_FROM_AVR = 0, BUS_TO_AVR, BUS_IRQS };
static const char *bus_irq_names[BUS_IRQS] = { "32<i2c.in", "32>i2c.out" };
static avr_irq_t *bus_irq;

/* the transaction in flight */
static struct {
	int active;        /* a START with an address we answer has been seen */
	uint8_t addr;      /* 7-bit address */
	int reading;
	uint8_t data[32];  /* bytes written (Wire's buffer is 32 bytes) */
	unsigned len;
	unsigned overflow; /* bytes beyond data[] */
	uint8_t snapshot[I2C_ENCODERS]; /* what this read of the encoder board returns */
	unsigned read_index;
} xfer;

static long enc_pending[I2C_ENCODERS];
static uint8_t light_value;
static int faults;           /* I2C_FAULT_* bits */
static avr_twi_t *twi;       /* simavr's TWI, to keep it from completing while the bus is held */

void i2c_bus_add_counts(const long delta[I2C_ENCODERS])
{
	for (int i = 0; i < I2C_ENCODERS; i++)
		enc_pending[i] += delta[i];
}

void i2c_bus_set_light(uint8_t value) { light_value = value; }

void i2c_bus_on_reset(void) { memset(&xfer, 0, sizeof xfer); }

void i2c_bus_set_fault(int fault, int on)
{
	faults = on ? (faults | fault) : (faults & ~fault);
}

/* A held bus: whatever the firmware asks of the TWI (a START, a byte), simavr's TWI would
 * complete it a few bus clocks later by a cycle timer; drop those timers, so TWINT never comes.
 * Run after simavr's own TWCR handler (avr_register_io_write chains). */
static void hold_twi(struct avr_t *a, avr_io_addr_t addr, uint8_t v, void *param)
{
	(void)addr; (void)v; (void)param;
	if (!(faults & I2C_FAULT_BUS_HELD) || !twi)
		return;
	for (int pass = 0; pass < MAX_CYCLE_TIMERS; pass++) {
		avr_cycle_timer_slot_p s = a->cycle_timers.timer;
		while (s && s->param != twi)
			s = s->next;
		if (!s)
			break;
		avr_cycle_timer_cancel(a, s->timer, s->param);
	}
}

static void answer(uint8_t msg, uint8_t addr_byte, uint8_t data)
{
	avr_raise_irq(bus_irq + BUS_TO_AVR, avr_twi_irq_msg(msg, addr_byte, data));
}

/* A read of the encoder board takes each count, clamped to a signed byte, and leaves the rest
 * pending: a motor that moved 300 units reads 127 now and 127, then 46, on the next polls. */
static void encoder_snapshot(void)
{
	for (int i = 0; i < I2C_ENCODERS; i++) {
		long v = enc_pending[i];
		if (v > 127) v = 127;
		if (v < -128) v = -128;
		enc_pending[i] -= v;
		xfer.snapshot[i] = (uint8_t)(int8_t)v;
	}
}

static void report_raw(const uint8_t *b, unsigned n)
{
	char hex[3 * 40 + 1] = "";
	unsigned shown = n < 40 ? n : 40;
	for (unsigned i = 0; i < shown; i++)
		snprintf(hex + 3 * i, 4, " %02x", b[i]);
	side_event("i2c %u%s", xfer.addr, hex);
}

/* The motor board's commands, one after another in the bytes of a write:
 *   1                                 stop all
 *   M<<5 | 16                         float motor M
 *   M<<5 | 24 | mode<<1, round(P*2.55)  run motor M, mode 2 forward, 3 backward
 * Bytes that fit none of them are reported raw, so a firmware bug shows up as `i2c 4 ..`. */
static void motor_board_decode(const uint8_t *b, unsigned n)
{
	unsigned i = 0;
	while (i < n) {
		uint8_t c = b[i];
		unsigned motor = c >> 5;
		unsigned low = c & 0x1f;
		if (c == 1) {
			side_event("stopall");
			i += 1;
		} else if (low == 16) {
			side_event("float %u", motor);
			i += 1;
		} else if ((low == (24 | 2 << 1) || low == (24 | 3 << 1)) && i + 1 < n) {
			/* back to whole percent: round(byte / 2.55), sign from the mode */
			int power = (b[i + 1] * 100 + 127) / 255;
			if (low == (24 | 3 << 1))
				power = -power;
			side_event("motor %u %d", motor, power);
			i += 2;
		} else {
			report_raw(b + i, n - i);
			return;
		}
	}
}

static void finish(void)
{
	if (xfer.active && !xfer.reading) {
		if (xfer.overflow)
			fprintf(stderr, "venus_simavr: i2c write to %u: %u bytes beyond %zu not shown\n",
					xfer.addr, xfer.overflow, sizeof xfer.data);
		if (xfer.addr == I2C_MOTOR_BOARD && xfer.len)
			motor_board_decode(xfer.data, xfer.len);
		else
			report_raw(xfer.data, xfer.len);
	}
	memset(&xfer, 0, sizeof xfer);
}

static void on_bus(struct avr_irq_t *irq, uint32_t value, void *param)
{
	(void)irq; (void)param;
	avr_twi_msg_irq_t v;
	v.u.v = value;
	uint8_t msg = v.u.twi.msg, addr_byte = v.u.twi.addr;

	if (msg & TWI_COND_STOP) {
		finish();
		return;
	}
	if (faults & I2C_FAULT_BUS_HELD) {
		memset(&xfer, 0, sizeof xfer); /* nothing gets through a held bus */
		return;
	}
	if (msg & TWI_COND_START) {
		finish(); /* a repeated START ends the previous transfer too */
		uint8_t addr = addr_byte >> 1;
		int reading = addr_byte & 1;
		/* writes go to every address (they are all reported); only 5 and 57 can be read */
		if (reading && addr != I2C_ENCODER_BOARD && addr != I2C_LIGHT_SENSOR)
			return; /* no ACK: the master sees a NACK */
		if (addr == I2C_ENCODER_BOARD && (faults & I2C_FAULT_ENC_DEAD))
			return; /* a dead encoder board acks nothing */
		xfer.active = 1;
		xfer.addr = addr;
		xfer.reading = reading;
		if (reading && addr == I2C_ENCODER_BOARD)
			encoder_snapshot();
		answer(TWI_COND_ACK, addr_byte, 1);
		return;
	}
	if (!xfer.active)
		return;
	if (msg & TWI_COND_WRITE) {
		if (xfer.len < sizeof xfer.data)
			xfer.data[xfer.len++] = v.u.twi.data;
		else
			xfer.overflow++;
		answer(TWI_COND_ACK, addr_byte, 1);
	} else if (msg & TWI_COND_READ) {
		uint8_t out = 0xff;
		if (xfer.addr == I2C_ENCODER_BOARD)
			out = xfer.read_index < I2C_ENCODERS ? xfer.snapshot[xfer.read_index] : 0;
		else if (xfer.addr == I2C_LIGHT_SENSOR)
			out = light_value;
		xfer.read_index++;
		answer(TWI_COND_READ, addr_byte, out);
	}
}

void i2c_bus_attach(avr_t *avr)
{
	for (avr_io_t *io = avr->io_port; io; io = io->next)
		if (io->kind && !strcmp(io->kind, "twi"))
			twi = (avr_twi_t *)io;
	if (twi)
		avr_register_io_write(avr, twi->r_twcr, hold_twi, NULL);
	else
		fprintf(stderr, "venus_simavr: no TWI found; `fault bus hold` will not hold it\n");
	bus_irq = avr_alloc_irq(&avr->irq_pool, 0, BUS_IRQS, bus_irq_names);
	avr_irq_register_notify(bus_irq + BUS_FROM_AVR, on_bus, NULL);
	avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT),
			bus_irq + BUS_FROM_AVR);
	avr_connect_irq(bus_irq + BUS_TO_AVR,
			avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT));
}
