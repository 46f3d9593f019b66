// main_avr.cpp - the sketch: Arduino setup()/loop() around the portable core.
//
// Boot order matters for safety: the radio pin and the serial port first (so the PC can talk
// as soon as possible), then the I2C bus, then venus_boot(), whose first I2C write tells the
// motor board to stop every motor. The AVR's own watchdog (1 s) resets the board if loop()
// ever stops coming round; the reset path is the boot path, so motors stop then too.
#include <Arduino.h>
#include <Wire.h>
#include <avr/wdt.h>

#include "../src/proto_codes.h"
#include "../src/venus.h"

#define RADIO_POWER_PIN 8     // must be high for the radio stick's receiver to have power
#define I2C_TIMEOUT_US 3000

// After a watchdog reset the watchdog stays armed at its shortest period (16 ms): turn it off
// before the C runtime and init() run, or the board would reset again before setup().
void venus_wdt_off(void) __attribute__((naked, used, section(".init3")));
void venus_wdt_off(void)
{
  MCUSR = 0;
  wdt_disable();
}

void setup()
{
  pinMode(RADIO_POWER_PIN, OUTPUT);
  digitalWrite(RADIO_POWER_PIN, HIGH);
  Serial.begin(PROTO_BAUD);
  Wire.begin();
  Wire.setWireTimeout(I2C_TIMEOUT_US, true);
  venus_boot();
  wdt_enable(WDTO_1S);
}

void loop()
{
  venus_poll();
  wdt_reset();
}
