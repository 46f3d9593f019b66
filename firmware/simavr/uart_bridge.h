/*
 * uart_bridge.h - the Uno's USART0 on one side, the pty on the other.
 *
 * PC -> board: bytes read from the pty wait in a queue and enter the AVR one per byte time at
 * 115200 8N1 (86.8 us), never faster than the real wire, so the sketch's 64-byte receive buffer
 * fills and overflows exactly as on the board. simavr's XOFF (its own input FIFO is full) holds
 * the queue until XON. Bytes wait, too, until the firmware has enabled the receiver (RXEN0):
 * the harness does not lose what a client wrote during the reset.
 * Board -> PC: each byte the AVR sends is written to the pty as it leaves UDR0 (simavr itself
 * spaces them by the configured baud rate); with no client on the port it is dropped.
 */
#ifndef VENUS_SIMAVR_UART_BRIDGE_H
#define VENUS_SIMAVR_UART_BRIDGE_H

#include <stddef.h>
#include <stdint.h>
#include "sim_avr.h"

void uart_bridge_attach(avr_t *avr);

/* where the board's bytes go: the pty master, or -1 to drop them */
void uart_bridge_set_sink(int fd);

/* room left in the PC -> board queue */
size_t uart_bridge_room(void);

/* queue bytes from the PC that arrived at the AVR's cycle `arrival` (the wall clock in its
 * cycles; 0: at once); they go in at wire pace, none before it: a board behind the wall clock
 * or asleep sees them when they came, not at the cycle it happens to be at */
void uart_bridge_push(const uint8_t *bytes, size_t n, avr_cycle_count_t arrival);

/* the pacing gave lost time up (the wall clock's mapping to cycles moved): a wait for an
 * arrival under the old mapping is dropped */
void uart_bridge_rebase(void);

/* the AVR was reset (simavr dropped every cycle timer): start feeding again */
void uart_bridge_on_reset(void);

/* bytes waiting to enter the AVR */
size_t uart_bridge_pending(void);

/* `trace rx on|off`: report each line terminator (\r or \n) as it enters the UART, as an
 * `rx` event with the board's clock: "the last line the board got" for the watchdog's tests */
void uart_bridge_trace_rx(int on);

#endif
