// fake_hal.h - the HAL for GoogleTest and the fuzzer: a hand-driven clock, an in-memory serial
// line and the emulated boards of emu/boards.h, with every motor-board event recorded.
#ifndef FAKE_HAL_H
#define FAKE_HAL_H

#include <stdint.h>
#include <deque>
#include <string>
#include <vector>

#include "../emu/boards.h"

namespace fake {

void reset();                                 // clock 0, empty queues, fresh boards
void set_ms(uint32_t ms);
uint32_t ms();
void feed(const std::string &bytes);          // bytes the board will read
size_t rx_pending();
std::string take_tx();                        // bytes the board wrote
std::vector<std::string> take_events();       // one entry per I2C write, as on the side channel
// Serial bytes written, I2C writes and I2C reads, interleaved in the order they happened:
// "tx D", "motor 0 50", "read 57".
std::vector<std::string> take_trace();
emu_boards_t &boards();
void set_nack(uint8_t addr, bool nack);       // make a device ignore its address
// Hold the bus low: every transfer then fails after timeout_ms of board time (the clock jumps,
// as loop() would be held), and hal_i2c_stuck() says so.
void hold_bus(bool held, uint32_t timeout_ms = 3);
uint32_t i2c_writes();

// A booted board driven by hand: the tests' and the vectors' view of the firmware.
struct Board {
  Board();                                    // reset + venus_boot, boot events/trace dropped
  // Send bytes, poll until they are consumed, return what the board wrote back.
  std::string send(const std::string &bytes);
  // Advance the clock by ms, one millisecond and one venus_poll() at a time.
  void run_ms(uint32_t ms);
  std::vector<std::string> events() { return take_events(); }
};

}  // namespace fake

#endif
