// main_host.cpp - venus_host: the portable core on the PC, behind a pty, per SIDE_CHANNEL.md.
//
//   venus_host [--link PATH] [--no-hold] [--speed N]
//
// The robot's serial port is a pseudo-terminal (posix_openpt); the side channel is stdin/stdout.
// The pty master shows POLLHUP while no client holds the slave open, which is how this program
// sees a client come and go without owning the slave itself. By default the board is held in
// reset until the first client opens the port. With --no-hold it runs from the start, and that
// first open does not reset it. Every later open resets it (the Uno's DTR auto-reset), in both
// modes, exactly as venus_simavr does.
//
// Serial output is not paced to 115200 baud: replies are single bytes, so pacing would only add
// ~87 us per reply and the gateway's timing tests run against the simavr build, which is paced.
// The receive side has no 64-byte limit either; the simavr build is the one that shows overflow.
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <deque>
#include <string>

#include "../emu/boards.h"
#include "../src/hal.h"
#include "../src/venus.h"

namespace {

int master_fd = -1;
const char *link_path = 0;
double speed = 1.0;
bool client_open = false;
bool had_client = false;
bool board_running = false;
struct timespec reset_at;
std::deque<uint8_t> rx;
emu_boards_t boards;
volatile sig_atomic_t stop_flag = 0;

double real_s()
{
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

// Board time in microseconds since the last reset (0 while held in reset).
unsigned long long board_us()
{
  if (!board_running) { return 0; }
  double r = (double)reset_at.tv_sec + (double)reset_at.tv_nsec * 1e-9;
  double us = (real_s() - r) * 1e6 * speed;
  return us < 0 ? 0ULL : (unsigned long long)us;
}

void event(const char *text)
{
  printf("%llu %s\n", board_us(), text);
  fflush(stdout);
}

void board_reset()
{
  clock_gettime(CLOCK_MONOTONIC, &reset_at);
  board_running = true;
  rx.clear();
  emu_power_cycle(&boards);
  event("reset");
  venus_boot();
}

// Is a client holding the slave open? POLLHUP on the master says no.
bool peek_client()
{
  struct pollfd p = {master_fd, POLLIN, 0};
  if (poll(&p, 1, 0) < 0) { return client_open; }
  return !(p.revents & POLLHUP);
}

void drain_master()
{
  uint8_t buf[256];
  for (;;) {
    ssize_t n = read(master_fd, buf, sizeof buf);
    if (n <= 0) { break; }                       // EAGAIN, or EIO once the client has gone
    rx.insert(rx.end(), buf, buf + n);
  }
}

void on_signal(int) { stop_flag = 1; }

void cleanup()
{
  if (link_path) { unlink(link_path); }
}

int usage()
{
  fprintf(stderr, "usage: venus_host [--link PATH] [--no-hold] [--speed N]\n");
  return 2;
}

// stdin: one order per line. Returns false when the process should end.
bool side_line(const std::string &line)
{
  switch (emu_side_line(&boards, line.c_str())) {
    case EMU_SIDE_QUIT: return false;
    case EMU_SIDE_RESET: board_reset(); break;
    case EMU_SIDE_BAD: fprintf(stderr, "venus_host: bad side-channel line: %s\n", line.c_str()); break;
    default: break;
  }
  return true;
}

}  // namespace

uint32_t hal_millis(void) { return (uint32_t)(board_us() / 1000ULL); }

int16_t hal_serial_read(void)
{
  if (rx.empty()) { return -1; }
  uint8_t c = rx.front();
  rx.pop_front();
  return c;
}

void hal_serial_write(uint8_t c)
{
  if (!client_open) { return; }                  // nobody listening: the byte is lost, as on a wire
  if (write(master_fd, &c, 1) != 1) { fprintf(stderr, "venus_host: serial byte dropped\n"); }
}

bool hal_i2c_write(uint8_t addr, const uint8_t *buf, uint8_t len)
{
  char ev[EMU_EVENT_MAX];
  bool ok = emu_i2c_write(&boards, addr, buf, len, ev, sizeof ev);
  event(ev);
  return ok;
}

uint8_t hal_i2c_read(uint8_t addr, uint8_t *buf, uint8_t len)
{
  return emu_i2c_read(&boards, addr, buf, len);
}

bool hal_i2c_stuck(void) { return false; }   // the emulated bus never hangs (simavr's can: `bus hold`)

int main(int argc, char **argv)
{
  bool hold = true;
  for (int i = 1; i < argc; i++) {
    if (strcmp(argv[i], "--link") == 0 && i + 1 < argc) { link_path = argv[++i]; }
    else if (strcmp(argv[i], "--no-hold") == 0) { hold = false; }
    else if (strcmp(argv[i], "--speed") == 0 && i + 1 < argc) {
      char *end = 0;
      speed = strtod(argv[++i], &end);
      if (*end != '\0' || !(speed > 0.0) || speed > 1000.0) { return usage(); }
    } else { return usage(); }
  }

  master_fd = posix_openpt(O_RDWR | O_NOCTTY);
  if (master_fd < 0 || grantpt(master_fd) != 0 || unlockpt(master_fd) != 0) {
    perror("venus_host: posix_openpt");
    return 1;
  }
  const char *slave = ptsname(master_fd);
  // Raw mode on the slave before any client: no echo, no CR/LF translation, whatever the
  // client forgets to set. The settings live with the pty, not with this short-lived open.
  int s = open(slave, O_RDWR | O_NOCTTY);
  if (s >= 0) {
    struct termios t;
    if (tcgetattr(s, &t) == 0) {
      cfmakeraw(&t);
      cfsetispeed(&t, B115200);
      cfsetospeed(&t, B115200);
      tcsetattr(s, TCSANOW, &t);
    }
    close(s);
  }
  fcntl(master_fd, F_SETFL, fcntl(master_fd, F_GETFL) | O_NONBLOCK);
  if (link_path) {
    unlink(link_path);
    if (symlink(slave, link_path) != 0) { perror("venus_host: symlink"); link_path = 0; }
  }
  atexit(cleanup);
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, 0);
  sigaction(SIGTERM, &sa, 0);
  signal(SIGPIPE, SIG_IGN);

  emu_init(&boards);
  printf("0 ready pty=%s\n", slave);
  fflush(stdout);
  if (!hold) { board_reset(); }

  std::string side;
  bool stdin_open = true;
  int tick_us = (int)(1000.0 / speed);
  if (tick_us < 100) { tick_us = 100; }
  while (!stop_flag && stdin_open) {
    bool now_open = peek_client();
    if (now_open != client_open) {
      client_open = now_open;
      event(now_open ? "open" : "close");
      if (now_open) {
        tcflush(master_fd, TCOFLUSH);            // nothing the board said to nobody survives
        if (!board_running || had_client) { board_reset(); }
        had_client = true;
      }
    }
    struct pollfd p[2] = {{0, POLLIN, 0}, {client_open ? master_fd : -1, POLLIN, 0}};
    struct timespec to = {0, (board_running ? tick_us : 5000) * 1000L};
    if (ppoll(p, 2, &to, 0) < 0 && errno != EINTR) { perror("venus_host: ppoll"); break; }
    if (p[0].revents & (POLLIN | POLLHUP)) {
      char buf[512];
      ssize_t n = read(0, buf, sizeof buf);
      if (n <= 0) { stdin_open = false; }
      for (ssize_t i = 0; i < n; i++) {
        if (buf[i] == '\n') {
          if (!side_line(side)) { stdin_open = false; break; }
          side.clear();
        } else if (side.size() < 4096) { side.push_back(buf[i]); }
      }
    }
    if (client_open) { drain_master(); }
    if (board_running) { venus_poll(); }
  }
  close(master_fd);
  return 0;
}
