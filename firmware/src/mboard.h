// mboard.h - the motor board at I2C address 4, byte for byte.
//
//   run    two bytes  motor<<5 | 24 | mode<<1, round(|power| * 2.55)   mode 2 forward, 3 backward
//   float  one byte   motor<<5 | 16
//   stop   one byte   1 (every motor at once)
// Power 0 is sent as a float: a motor at 0 is a stopped motor, and the board is told so.
#ifndef MBOARD_H
#define MBOARD_H

#include <stdint.h>

#define MBOARD_MODE_FORWARD 2
#define MBOARD_MODE_BACKWARD 3

// Encode without sending (tests check the bytes). Returns the byte count (1 or 2).
uint8_t mboard_encode_run(uint8_t motor, int8_t power, uint8_t out[2]);

bool mboard_run(uint8_t motor, int8_t power);   // power -100..100
bool mboard_float(uint8_t motor);
bool mboard_stop_all(void);

#endif
