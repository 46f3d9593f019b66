// main_avr.cpp - the sketch: Arduino setup()/loop() around the portable core.
//
// Boot order matters for safety: the radio pin and the serial port first (so the PC can talk
// as soon as possible), then the I2C bus, then venus_boot(), whose first I2C write tells the
// motor board to stop every motor. The AVR's own watchdog (1 s) resets the board if loop()
// ever stops coming round; the reset path is the boot path, so motors stop then too.
//
// Between passes the CPU sleeps (idle mode: the UART, the TWI and the timers run on) until the
// next interrupt: a byte from the radio, the millis() tick (every 1.024 ms), a TWI or UART
// transmit event. Every deadline of the core is in millis(), which only moves in the tick's
// interrupt, so a pass after each wake-up sees exactly what a busy loop would have seen.
#include <Arduino.h>
#include <Wire.h>
#include <avr/sleep.h>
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

// What the sketch does not use is switched off, as battery-powered firmware should: the
// Arduino core starts timers 1 and 2 for analogWrite() (nothing here uses PWM) and the ADC for
// analogRead() (nor that). Only timer 0 (millis()), the UART and the TWI keep running.
static void unused_peripherals_off(void)
{
  TCCR1B = 0;   // timer 1 stopped (no clock source)
  TCCR2B = 0;   // timer 2 stopped
  ADCSRA = 0;   // ADC off (it must be disabled before its power is cut)
  PRR |= _BV(PRTIM1) | _BV(PRTIM2) | _BV(PRADC) | _BV(PRSPI);
}

void setup()
{
  unused_peripherals_off();
  pinMode(RADIO_POWER_PIN, OUTPUT);
  digitalWrite(RADIO_POWER_PIN, HIGH);
  Serial.begin(PROTO_BAUD);
  Wire.begin();
  Wire.setWireTimeout(I2C_TIMEOUT_US, true);
  venus_boot();
  wdt_enable(WDTO_1S);
}

// Sleep until the next interrupt, unless a byte is already waiting for the next pass. The check
// and the sleep are one atomic step: `sei` lets the instruction after it run before any
// interrupt, so a byte arriving after the check still wakes the sleep it would have prevented.
static void idle_until_interrupt(void)
{
  set_sleep_mode(SLEEP_MODE_IDLE);
  cli();
  if (Serial.available() == 0) {
    sleep_enable();
    sei();
    sleep_cpu();
    sleep_disable();
  }
  sei();
}

void loop()
{
  venus_poll();
  wdt_reset();
  idle_until_interrupt();
}
