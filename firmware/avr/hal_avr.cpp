// hal_avr.cpp - the HAL on the Arduino Uno (ATmega328P, 16 MHz): HardwareSerial and Wire.
//
// Serial: the core's interrupt-driven UART, its receive buffer raised from 64 to 128 bytes by
// the Makefile (-DSERIAL_RX_BUFFER_SIZE=128): one maximum-length line (80 chars) then fits while
// loop() is in an I2C transfer, which the stock 64 bytes did not guarantee. Reads never wait.
// Wire: 100 kHz (the motor board's speed in the original code), with the core's bus timeout on
// so that a stuck SDA line aborts a transfer after 3 ms instead of hanging loop() for ever.
#include <Arduino.h>
#include <Wire.h>

#include "../src/hal.h"

uint32_t hal_millis(void) { return millis(); }

int16_t hal_serial_read(void) { return (int16_t)Serial.read(); }   // -1 when empty

void hal_serial_write(uint8_t c) { Serial.write(c); }

static bool hal_stuck;

bool hal_i2c_stuck(void) { return hal_stuck; }

// Wire sets its timeout flag when a transfer ran into the timeout (and then resets the TWI,
// since setWireTimeout was asked to): read it once per transfer and clear it.
static void hal_note_timeout(void)
{
  hal_stuck = Wire.getWireTimeoutFlag();
  if (hal_stuck) { Wire.clearWireTimeoutFlag(); }
}

bool hal_i2c_write(uint8_t addr, const uint8_t *buf, uint8_t len)
{
  Wire.beginTransmission(addr);
  Wire.write(buf, len);
  bool ok = Wire.endTransmission() == 0;
  hal_note_timeout();
  return ok;
}

uint8_t hal_i2c_read(uint8_t addr, uint8_t *buf, uint8_t len)
{
  uint8_t n = Wire.requestFrom(addr, len);
  hal_note_timeout();
  uint8_t got = 0;
  while (Wire.available()) {
    int c = Wire.read();
    if (got < len) { buf[got++] = (uint8_t)c; }
  }
  return n == len ? got : 0;   // a short read is no read: callers treat it as "no answer"
}
