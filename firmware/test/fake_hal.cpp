// fake_hal.cpp - see fake_hal.h.
#include "fake_hal.h"

#include "../src/hal.h"
#include "../src/venus.h"

namespace fake {

static uint32_t now_ms;
static std::deque<uint8_t> rx;
static std::string tx;
static std::vector<std::string> events;
static std::vector<std::string> trace;
static emu_boards_t emu;
static bool nack[128];
static uint32_t writes;
static bool bus_held;
static bool stuck_last;
static uint32_t bus_timeout_ms = 3;

void reset()
{
  now_ms = 0;
  rx.clear();
  tx.clear();
  events.clear();
  trace.clear();
  emu_init(&emu);
  for (bool &n : nack) { n = false; }
  writes = 0;
  bus_held = false;
  stuck_last = false;
  bus_timeout_ms = 3;
}

void set_ms(uint32_t ms) { now_ms = ms; }
uint32_t ms() { return now_ms; }
void feed(const std::string &bytes) { rx.insert(rx.end(), bytes.begin(), bytes.end()); }
size_t rx_pending() { return rx.size(); }
std::string take_tx() { std::string t; t.swap(tx); return t; }
std::vector<std::string> take_events() { std::vector<std::string> e; e.swap(events); return e; }
std::vector<std::string> take_trace() { std::vector<std::string> t; t.swap(trace); return t; }
emu_boards_t &boards() { return emu; }
void set_nack(uint8_t addr, bool n) { nack[addr & 127] = n; }
void hold_bus(bool held, uint32_t timeout_ms)
{
  bus_held = held;
  bus_timeout_ms = timeout_ms;
}
uint32_t i2c_writes() { return writes; }

Board::Board()
{
  reset();
  venus_boot();
  take_events();
  take_trace();
}

std::string Board::send(const std::string &bytes)
{
  feed(bytes);
  for (int guard = 0; rx_pending() > 0 && guard < 10000; guard++) { venus_poll(); }
  venus_poll();
  return take_tx();
}

void Board::run_ms(uint32_t ms)
{
  for (uint32_t i = 0; i < ms; i++) {
    now_ms++;
    venus_poll();
  }
}

}  // namespace fake

uint32_t hal_millis(void) { return fake::now_ms; }

int16_t hal_serial_read(void)
{
  if (fake::rx.empty()) { return -1; }
  uint8_t c = fake::rx.front();
  fake::rx.pop_front();
  return c;
}

void hal_serial_write(uint8_t c)
{
  fake::tx.push_back((char)c);
  fake::trace.push_back(std::string("tx ") + (char)c);
}

bool hal_i2c_stuck(void) { return fake::stuck_last; }

bool hal_i2c_write(uint8_t addr, const uint8_t *buf, uint8_t len)
{
  fake::writes++;
  fake::stuck_last = fake::bus_held;
  if (fake::bus_held) {   // nothing answers: the transfer runs into the timeout
    fake::now_ms += fake::bus_timeout_ms;
    fake::trace.push_back("timeout " + std::to_string(addr));
    return false;
  }
  if (fake::nack[addr & 127]) { return false; }
  char ev[EMU_EVENT_MAX];
  emu_i2c_write(&fake::emu, addr, buf, len, ev, sizeof ev);
  fake::events.push_back(ev);
  fake::trace.push_back(ev);
  return true;
}

uint8_t hal_i2c_read(uint8_t addr, uint8_t *buf, uint8_t len)
{
  fake::trace.push_back("read " + std::to_string(addr));
  fake::stuck_last = fake::bus_held;
  if (fake::bus_held) {
    fake::now_ms += fake::bus_timeout_ms;
    fake::trace.push_back("timeout " + std::to_string(addr));
    return 0;
  }
  if (fake::nack[addr & 127]) { return 0; }
  return emu_i2c_read(&fake::emu, addr, buf, len);
}
