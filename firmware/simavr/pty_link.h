/*
 * pty_link.h - the robot's serial port: a pseudo-terminal pyserial opens like /dev/ttyACM0.
 *
 * We hold the master. Whether a client has the slave open is read from the master: with no
 * slave open, poll() reports POLLHUP on it (and read() fails with EIO). That is how the harness
 * sees a port open and close, to hold and reset the board as an Uno's DTR line does.
 */
#ifndef VENUS_SIMAVR_PTY_LINK_H
#define VENUS_SIMAVR_PTY_LINK_H

#include <stddef.h>

/* create the pty (raw, 115200) and the optional symlink; returns the master fd or -1 */
int pty_link_open(const char *link, char *slave_name, size_t name_len);

/* 1 if some client has the slave open now */
int pty_link_client_present(int master);

/* remove the symlink (safe to call from anywhere, more than once) */
void pty_link_remove(void);

#endif
