// venus.h - the firmware's main loop, the same on the Uno, the host build and the tests.
//
// venus_boot() runs once after every reset: all units to their reset state, then the motor
// board is told to stop every motor (the board may have been left running by the program
// before the reset: boot silent, like panda) and the light sensor is set up.
// venus_poll() is one pass of loop(): take what the UART has (never wait for more), answer
// every complete line, then let the encoder poller, the motor scheduler, the job runner and the
// watchdog look at the clock. No pass waits on anything but a short I2C transfer.
// A line is answered as soon as it is checked and its reply known; its motor-board orders go
// out right after the reply byte is handed to the UART (reply, then effect). Replies that need
// a device (A's light reading, T's byte) still do that I2C before replying.
#ifndef VENUS_H
#define VENUS_H

#include <stdint.h>

// Bytes taken from the UART per pass: the Uno's whole receive buffer, so a full buffer is
// drained in one pass, yet a flood of bytes cannot starve the timers.
#define VENUS_RX_BURST 64

void venus_boot(void);
void venus_poll(void);

#endif
