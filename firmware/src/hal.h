// hal.h - the only door between the portable core and the world.
//
// The core (everything in src/) calls these six functions and nothing else that touches
// hardware. Three builds implement them: avr/hal_avr.cpp (Arduino Uno: HardwareSerial + Wire),
// host/hal_host.cpp (a pty and emulated boards, for venus_host) and test/fake_hal.cpp (an
// in-memory clock, serial queue and boards for GoogleTest and the fuzzer). Link-time
// polymorphism, as grbl does: no virtual calls, no function pointers, nothing to set up.
#ifndef HAL_H
#define HAL_H

#include <stdint.h>

// Milliseconds since reset. Wraps after 49 days; every comparison in the core is wrap-safe
// ((int32_t)(now - then) >= 0).
uint32_t hal_millis(void);

// One received byte, or -1 when none is waiting. Never blocks: loop() must not wait on the wire.
int16_t hal_serial_read(void);

// Queue one byte for sending. May wait only while the transmit buffer is full (64 bytes on the
// Uno, 5.5 ms of wire at 115200), which one reply per line never fills in practice.
void hal_serial_write(uint8_t c);

// I2C master write of len bytes to a 7-bit address. False when the device did not acknowledge.
bool hal_i2c_write(uint8_t addr, const uint8_t *buf, uint8_t len);

// I2C master read of len bytes. Returns how many arrived (0 when the device did not answer).
uint8_t hal_i2c_read(uint8_t addr, uint8_t *buf, uint8_t len);

// True when the last hal_i2c_write/hal_i2c_read was aborted by the bus timeout (the bus is held
// low: nothing answered at all), as opposed to a device that said NACK. The core then leaves
// the bus alone for a while (bus.h).
bool hal_i2c_stuck(void);

#endif
