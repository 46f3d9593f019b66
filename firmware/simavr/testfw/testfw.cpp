// Test sketch for the simavr harness (not the robot firmware). One command a line, ended by
// '\n' or '\r'; every line gets exactly one reply line:
//   m M P      run motor M at power P (-100..100) on the motor board (address 4) -> "ok"
//   f M        float motor M                                                  -> "ok"
//   s          stop all motors                                                -> "ok"
//   w A B..    write bytes B.. (decimal) to I2C address A                     -> "ok N" (Wire status)
//   r          read 5 bytes from the encoder board (address 5)                -> "enc c0 .. c4 n=N"
//   l          set up the light sensor (address 57) and read one byte         -> "light V"
//   d MS       block for MS ms without reading the serial port                -> "slept"
//   t          the board clock                                                -> "ms T"
//   V S C (M P)+  like the robot's V: reply the single byte 'D' (no line end), then run each
//                 motor; for bench/firmware.py to measure the harness without the real firmware
//   H          'D'; S ..: stop all motors, 'D' (the bench's handshake and its last line)
//   p...       "p US": board microseconds from reading this line's first byte to its end
//   z          hang with the AVR watchdog armed (60 ms): the watchdog resets the board
//   anything else                                                             -> "echo <line>"
// It prints "boot" once Serial is up.
#include <Arduino.h>
#include <Wire.h>
#include <avr/wdt.h>
#include <stdlib.h>

// after a watchdog reset the watchdog stays armed: off before init(), or it fires again
void testfw_wdt_off(void) __attribute__((naked, used, section(".init3")));
void testfw_wdt_off(void) { MCUSR = 0; wdt_disable(); }

static char line[128];
static uint8_t line_len;
static unsigned long line_t0, line_us; /* micros() at a line's first byte; first to last byte */

static long next_number(char **p) { return strtol(*p, p, 10); }

static void motor_run(int motor, int power) {
  uint8_t mode = power < 0 ? 3 : 2;
  Wire.beginTransmission(4);
  Wire.write((uint8_t)(motor << 5 | 24 | mode << 1));
  Wire.write((uint8_t)lround(abs(power) * 2.55));
  Wire.endTransmission();
}

static void one_byte(uint8_t addr, uint8_t b) {
  Wire.beginTransmission(addr);
  Wire.write(b);
  Wire.endTransmission();
}

static void run_line() {
  line[line_len] = 0;
  char *p = line + 1;
  switch (line[0]) {
  case 'm': { int m = next_number(&p); int pw = next_number(&p); motor_run(m, pw); Serial.print("ok\n"); break; }
  case 'f': one_byte(4, (uint8_t)(next_number(&p) << 5 | 16)); Serial.print("ok\n"); break;
  case 's': one_byte(4, 1); Serial.print("ok\n"); break;
  case 'w': {
    int addr = next_number(&p);
    Wire.beginTransmission((uint8_t)addr);
    while (*p) { char *q = p; long b = strtol(p, &p, 10); if (p == q) break; Wire.write((uint8_t)b); }
    uint8_t st = Wire.endTransmission();
    Serial.print("ok "); Serial.print(st); Serial.print('\n');
    break;
  }
  case 'r': {
    uint8_t n = Wire.requestFrom((uint8_t)5, (uint8_t)5);
    Serial.print("enc");
    for (uint8_t i = 0; i < 5; i++) { Serial.print(' '); Serial.print(Wire.available() ? (int)(int8_t)Wire.read() : 999); }
    Serial.print(" n="); Serial.print(n); Serial.print('\n');
    break;
  }
  case 'l': {
    Wire.beginTransmission(57); Wire.write(0x43); Wire.write(0x18); Wire.write(0x03); Wire.endTransmission();
    uint8_t n = Wire.requestFrom((uint8_t)57, (uint8_t)1);
    Serial.print("light "); Serial.print(n ? Wire.read() : -1); Serial.print('\n');
    break;
  }
  case 'd': delay(next_number(&p)); Serial.print("slept\n"); break;
  case 't': Serial.print("ms "); Serial.print(millis()); Serial.print('\n'); break;
  case 'p': Serial.print("p "); Serial.print(line_us); Serial.print('\n'); break;
  case 'H': Serial.write('D'); break;
  case 'z': Serial.print("hanging\n"); Serial.flush(); wdt_enable(WDTO_60MS); for (;;) {} break;
  case 'S': Serial.write('D'); one_byte(4, 1); break;
  case 'V': {
    next_number(&p); next_number(&p); /* seq and checksum, unchecked */
    Serial.write('D'); /* ack first: the motor writes go out while it is on the wire */
    while (*p) { char *q = p; int m = next_number(&p); if (p == q) break; motor_run(m, next_number(&p)); }
    break;
  }
  default: Serial.print("echo "); Serial.print(line); Serial.print('\n'); break;
  }
}

void setup() {
  pinMode(8, OUTPUT);
  digitalWrite(8, HIGH);  // the radio's power, as on the robot
  Serial.begin(115200);
  Wire.begin();
  Serial.print("boot\n");
}

void loop() {
  while (Serial.available()) {
    char c = Serial.read();
    if (c == '\n' || c == '\r') {
      line_us = micros() - line_t0;
      if (line_len) run_line();
      line_len = 0;
    } else if (line_len < sizeof(line) - 1) {
      if (!line_len) line_t0 = micros();
      line[line_len++] = c;
    }
  }
}
