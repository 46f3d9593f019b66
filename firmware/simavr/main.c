/*
 * venus_simavr - the robot's Arduino Uno in simavr, behind a pseudo-terminal.
 *
 *   venus_simavr [--link PATH] [--no-hold] [--freerun] FIRMWARE.elf
 *
 * Loads an ATmega328P image at 16 MHz and runs it paced at real time. The UART is a pty
 * (uart_bridge.c, pty_link.c), the three I2C boards are emulated on the TWI (i2c_bus.c), and
 * stdin/stdout carry the side channel of firmware/SIDE_CHANNEL.md (side_channel.c).
 *
 * The main loop runs the AVR a slice at a time, then waits in ppoll() on stdin and the pty
 * until wall time has caught up with the AVR's clock. A byte from the client therefore wakes
 * us at once, and the AVR is never more than a slice ahead of the wall clock.
 *
 * When the firmware sleeps (SLEEP, idle mode) simavr skips the sleeping cycles in one jump to
 * the next event it has scheduled (a timer, a UART or TWI event). Paced, that jump goes no
 * further than the wall clock: the harness then waits in ppoll() until the event falls due,
 * or until a byte or an order comes, which then enters at the cycle of its arrival. So a
 * sleeping board costs a wake-up per event (the millis() tick, 1 kHz) instead of the
 * simulation of every cycle, and its timing is what it was.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <poll.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"

#include "board.h"
#include "i2c_bus.h"
#include "pty_link.h"
#include "side_channel.h"
#include "uart_bridge.h"

/* AVR time run between two looks at the pty and stdin: 0.25 ms, under three byte times */
#define SLICE_CYCLES (BOARD_HZ / 4000)
/* (Sleeping only once the AVR is further ahead saves wakeups, a quarter of the CPU time, but
 * in a stop-and-wait exchange the AVR is then ahead when the next line comes and behind when
 * its reply leaves: the round trip grew by 0.25 ms with a 0.5 ms threshold. So after every
 * slice we wait for the wall clock, and a byte from the client wakes the wait at once.) */
/* When the host falls behind (a late wakeup on a loaded machine), the AVR runs unpaced until
 * it has caught up, so that its clock keeps tracking the wall clock; the firmware still sees
 * its bytes a byte time apart in its own time. Beyond this lag (the process was stopped, the
 * host is overloaded) it gives up the lost time and carries on from now. */
#define MAX_LAG_NS   (20 * 1000 * 1000LL)
/* how often a closed port is checked for a new client, and the longest idle wait */
#define OPEN_CHECK_NS (5 * 1000 * 1000LL)

static avr_t *avr;
static avr_cycle_count_t reset_cycle;
static int paced = 1;

static int held;        /* held in reset until the first client opens the port */
static int running;     /* the CPU runs (not held, not crashed) */
static int client_open; /* some client has the pty open */
static int had_client;  /* a client has opened the port before: a new open resets */
static int master = -1;
static int stdin_open = 1;
static volatile sig_atomic_t quit_signal;
static int quit_order;

/* wall time that corresponds to pace_cycle0 */
static int64_t pace_wall0;
static avr_cycle_count_t pace_cycle0;

uint64_t board_clock_us(void)
{
	return avr ? (avr->cycle - reset_cycle) / (BOARD_HZ / 1000000u) : 0;
}

static int64_t now_ns(void)
{
	struct timespec t;
	clock_gettime(CLOCK_MONOTONIC, &t);
	return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

static void pace_rebase(void)
{
	pace_wall0 = now_ns();
	pace_cycle0 = avr ? avr->cycle : 0;
}

/* how far the AVR's clock is ahead of the wall clock, in ns (negative: behind) */
static int64_t pace_ahead_ns(void)
{
	int64_t avr_ns = (int64_t)((avr->cycle - pace_cycle0) * 1000000000ULL / BOARD_HZ);
	return pace_wall0 + avr_ns - now_ns();
}

/* every avr_reset(), ours or the firmware's watchdog, comes through here */
static void on_avr_reset(avr_io_t *io)
{
	reset_cycle = io->avr->cycle;
	pace_rebase();
	i2c_bus_on_reset();
	uart_bridge_on_reset();
	side_event("reset");
}

static avr_io_t reset_watch = { .kind = "venus.reset", .reset = on_avr_reset };

static void board_reset(void)
{
	held = 0;
	running = 1;
	avr_reset(avr);
}

/* the AVR's clock at wall time t_ns (the inverse of pacing) */
static avr_cycle_count_t pace_cycle_at(int64_t t_ns)
{
	int64_t dt = t_ns - pace_wall0;
	if (dt <= 0)
		return pace_cycle0;
	return pace_cycle0 + (avr_cycle_count_t)((uint64_t)dt * BOARD_HZ / 1000000000ULL);
}

/* the cycle a sleep ends at, when the sleep had to stop at the wall clock (0: none) */
static avr_cycle_count_t sleep_until;
/* what the `stats` order reports: AVR cycles asleep (skipped, not simulated) and the host's
 * waits (each a wake-up of this process) since the process started */
static unsigned long long slept_cycles, host_waits;

/* The CPU sleeps (SLEEP instruction) for `how_long` cycles, until the next scheduled event;
 * simavr adds 1 + how_long to the cycle count when we return. simavr's own callback would
 * usleep() here; we pace the AVR ourselves. Freerun: the whole jump at once. Paced: no
 * further than the wall clock, and run_slice() hands the rest of the wait to ppoll() (a byte
 * may come meanwhile: the bridge puts it in at the cycle of its arrival, which ends the
 * sleep there, not after the jump). */
static void sleep_paced(avr_t *a, avr_cycle_count_t how_long)
{
	avr_cycle_count_t target = a->cycle + 1 + how_long;
	avr_cycle_count_t now = paced ? pace_cycle_at(now_ns()) : target;
	if (target <= now) {
		slept_cycles += 1 + how_long; /* (freerun, or behind the wall clock: the jump catches up) */
		return;
	}
	avr_cycle_count_t stop = now > a->cycle + 1 ? now : a->cycle + 1;
	slept_cycles += stop - a->cycle;
	sleep_until = target;
	a->cycle = stop - 1 - how_long; /* (unsigned: simavr's addition brings it back to `stop`) */
}

static void log_to_stderr(avr_t *a, const int level, const char *fmt, va_list ap)
{
	if (!a || level <= a->log)
		vfprintf(stderr, fmt, ap);
}

static void on_signal(int sig) { (void)sig; quit_signal = 1; }

static void on_client_open(void)
{
	client_open = 1;
	side_event("open");
	uart_bridge_set_sink(master);
	if (held || had_client)
		board_reset(); /* out of the power-up hold, or DTR pulsed by the new open */
	had_client = 1;
}

static void on_client_close(void)
{
	client_open = 0;
	uart_bridge_set_sink(-1);
	side_event("close");
}

static int parse_longs(char *s, long *out, int n)
{
	for (int i = 0; i < n; i++) {
		char *end;
		errno = 0;
		out[i] = strtol(s, &end, 10);
		if (end == s || errno)
			return -1;
		s = end;
	}
	while (*s == ' ' || *s == '\t')
		s++;
	return *s ? -1 : 0;
}

static void on_order(char *line)
{
	long v[I2C_ENCODERS];
	if (!strncmp(line, "enc ", 4) && parse_longs(line + 4, v, I2C_ENCODERS) == 0) {
		i2c_bus_add_counts(v);
	} else if (!strncmp(line, "light ", 6) && parse_longs(line + 6, v, 1) == 0 &&
			v[0] >= 0 && v[0] <= 255) {
		i2c_bus_set_light((uint8_t)v[0]);
	} else if (!strcmp(line, "fault enc dead") || !strcmp(line, "fault enc ok")) {
		i2c_bus_set_fault(I2C_FAULT_ENC_DEAD, line[10] == 'd');
	} else if (!strcmp(line, "fault bus hold") || !strcmp(line, "fault bus release")) {
		i2c_bus_set_fault(I2C_FAULT_BUS_HELD, line[10] == 'h');
	} else if (!strcmp(line, "trace rx on") || !strcmp(line, "trace rx off")) {
		uart_bridge_trace_rx(line[10] == 'n');
	} else if (!strcmp(line, "reset")) {
		board_reset(); /* a power cycle: the board runs from now on, held or not (as venus_host) */
	} else if (!strcmp(line, "stats")) {
		side_event("stats cycles=%llu asleep=%llu waits=%llu", (unsigned long long)avr->cycle, slept_cycles,
			   host_waits);
	} else if (!strcmp(line, "quit")) {
		quit_order = 1;
	} else {
		fprintf(stderr, "venus_simavr: ignored malformed line: %s\n", line);
	}
}

static void read_pty(void)
{
	uint8_t buf[4096];
	size_t room = uart_bridge_room();
	if (!room)
		return;
	ssize_t n = read(master, buf, room < sizeof buf ? room : sizeof buf);
	if (n > 0)
		uart_bridge_push(buf, (size_t)n, paced ? pace_cycle_at(now_ns()) : 0);
	else if (n < 0 && errno == EIO)
		on_client_close();
}

/* wait up to timeout_ns for the client or stdin, and serve what came */
static void serve_io(int64_t timeout_ns)
{
	static int64_t last_open_check;
	struct pollfd fds[2];
	int nfds = 0, pty_slot = -1, stdin_slot = -1;

	if (!client_open) {
		/* a closed pty reports POLLHUP all the time: look at it now and then only */
		int64_t t = now_ns();
		if (t - last_open_check >= OPEN_CHECK_NS) {
			last_open_check = t;
			if (pty_link_client_present(master))
				on_client_open();
		}
		if (!client_open && timeout_ns > OPEN_CHECK_NS)
			timeout_ns = OPEN_CHECK_NS;
	}
	if (stdin_open) {
		stdin_slot = nfds;
		fds[nfds++] = (struct pollfd){ .fd = 0, .events = POLLIN };
	}
	if (client_open) {
		pty_slot = nfds;
		/* a full queue leaves the bytes in the pty: the client's writes block, as on a wire */
		fds[nfds++] = (struct pollfd){ .fd = master, .events = uart_bridge_room() ? POLLIN : 0 };
	}

	struct timespec ts = { .tv_sec = timeout_ns / 1000000000LL, .tv_nsec = timeout_ns % 1000000000LL };
	if (timeout_ns > 0)
		host_waits++;
	int r = ppoll(fds, (nfds_t)nfds, &ts, NULL);
	if (r <= 0)
		return;
	if (stdin_slot >= 0 && fds[stdin_slot].revents) {
		if (side_read_orders(0, on_order) <= 0)
			stdin_open = 0; /* end of file (or a broken stdin): time to go */
	}
	if (pty_slot >= 0 && client_open) {
		short ev = fds[pty_slot].revents;
		if (ev & POLLIN)
			read_pty(); /* unread bytes first, then the hang-up next time round */
		else if (ev & (POLLHUP | POLLERR))
			on_client_close();
	}
}

/* run one slice of AVR time, or until the CPU sleeps up to the wall clock (sleep_until set);
 * returns the CPU state */
static int run_slice(void)
{
	avr_cycle_count_t end = avr->cycle + SLICE_CYCLES;
	int state = cpu_Running;
	sleep_until = 0;
	while (avr->cycle < end) {
		state = avr_run(avr);
		if (state == cpu_Done || state == cpu_Crashed || sleep_until)
			break;
	}
	return state;
}

static void usage(void)
{
	fprintf(stderr, "usage: venus_simavr [--link PATH] [--no-hold] [--freerun] FIRMWARE.elf\n");
}

int main(int argc, char **argv)
{
	const char *link = NULL, *elf = NULL;
	int hold = 1;
	for (int i = 1; i < argc; i++) {
		if (!strcmp(argv[i], "--link") && i + 1 < argc)
			link = argv[++i];
		else if (!strcmp(argv[i], "--no-hold"))
			hold = 0;
		else if (!strcmp(argv[i], "--freerun"))
			paced = 0;
		else if (!strcmp(argv[i], "-h") || !strcmp(argv[i], "--help")) {
			usage();
			return 0;
		} else if (argv[i][0] != '-' && !elf)
			elf = argv[i];
		else {
			usage();
			return 2;
		}
	}
	if (!elf) {
		usage();
		return 2;
	}

	/* stdout is the side channel: keep it to ourselves, and send anything libsimavr prints
	 * there to stderr instead */
	int side_fd = dup(1);
	dup2(2, 1);
	fcntl(side_fd, F_SETFD, FD_CLOEXEC);
	side_init(side_fd);

	struct sigaction sa = { .sa_handler = on_signal };
	sigemptyset(&sa.sa_mask);
	sigaction(SIGTERM, &sa, NULL);
	sigaction(SIGINT, &sa, NULL);
	signal(SIGPIPE, SIG_IGN);
	avr_global_logger_set(log_to_stderr);

	elf_firmware_t fw;
	memset(&fw, 0, sizeof fw);
	if (elf_read_firmware(elf, &fw) != 0) {
		fprintf(stderr, "venus_simavr: cannot read %s\n", elf);
		return 2;
	}
	if (fw.mmcu[0] && strcmp(fw.mmcu, BOARD_MCU))
		fprintf(stderr, "venus_simavr: %s says %s; running it as an %s\n", elf, fw.mmcu, BOARD_MCU);
	snprintf(fw.mmcu, sizeof fw.mmcu, "%s", BOARD_MCU);
	fw.frequency = BOARD_HZ;
	avr = avr_make_mcu_by_name(fw.mmcu);
	if (!avr) {
		fprintf(stderr, "venus_simavr: simavr has no %s\n", BOARD_MCU);
		return 2;
	}
	avr_init(avr);
	avr->log = LOG_WARNING;
	avr_load_firmware(avr, &fw);
	avr->frequency = BOARD_HZ;
	avr->sleep = sleep_paced;
	uart_bridge_attach(avr);
	i2c_bus_attach(avr);
	avr_register_io(avr, &reset_watch);
	reset_cycle = avr->cycle;

	char slave[256];
	master = pty_link_open(link, slave, sizeof slave);
	if (master < 0) {
		pty_link_remove();
		return 2;
	}
	side_event("ready pty=%s", slave);
	held = hold;
	if (!hold)
		board_reset();
	pace_rebase();

	int rc = 0;
	while (!quit_signal && !quit_order && stdin_open && !side_broken()) {
		int64_t timeout = OPEN_CHECK_NS;
		if (running) {
			int state = run_slice();
			if (state == cpu_Done) {
				/* simavr has already freed the core: nothing to resume */
				fprintf(stderr, "venus_simavr: the firmware stopped (sleep with interrupts off)\n");
				rc = 3;
				break;
			}
			if (state == cpu_Crashed) {
				fprintf(stderr, "venus_simavr: the firmware crashed; waiting for a reset\n");
				running = 0;
			}
			timeout = 0;
			if (paced && running && sleep_until) {
				/* asleep until its next event: wait for it (or for a byte, an order) */
				int64_t rest = (int64_t)((sleep_until - avr->cycle) * 1000000000ULL / BOARD_HZ);
				int64_t ahead = pace_ahead_ns(); /* <= 0: the jump stopped at the wall clock */
				timeout = rest + ahead > 0 ? rest + ahead : 0;
			} else if (paced && running) {
				int64_t ahead = pace_ahead_ns();
				if (ahead < -MAX_LAG_NS) {
					pace_rebase();
					uart_bridge_rebase();
				}
				timeout = ahead > 0 ? ahead : 0;
			}
		}
		serve_io(timeout);
	}
	pty_link_remove();
	return rc;
}
