/* pty_link.c - pseudo-terminal and symlink (see pty_link.h) */
#define _GNU_SOURCE
#include "pty_link.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

static char link_path[4096];

void pty_link_remove(void)
{
	if (link_path[0]) {
		unlink(link_path);
		link_path[0] = 0;
	}
}

int pty_link_open(const char *link, char *slave_name, size_t name_len)
{
	int master = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
	if (master < 0 || grantpt(master) < 0 || unlockpt(master) < 0) {
		perror("venus_simavr: pty");
		return -1;
	}
	if (ptsname_r(master, slave_name, name_len) != 0) {
		perror("venus_simavr: ptsname");
		return -1;
	}

	/* Raw from the start, so that no client ever sees an echo or a line discipline; and
	 * opening then closing the slave once leaves the master reporting POLLHUP until a
	 * client comes. The settings stay with the pty as long as we hold the master. */
	int slave = open(slave_name, O_RDWR | O_NOCTTY);
	if (slave < 0) {
		perror("venus_simavr: open pty slave");
		return -1;
	}
	struct termios t;
	if (tcgetattr(slave, &t) == 0) {
		cfmakeraw(&t);
		cfsetispeed(&t, B115200);
		cfsetospeed(&t, B115200);
		tcsetattr(slave, TCSANOW, &t);
	}
	close(slave);

	if (link) {
		struct stat st;
		if (lstat(link, &st) == 0) {
			if (!S_ISLNK(st.st_mode)) {
				fprintf(stderr, "venus_simavr: %s exists and is not a symlink\n", link);
				return -1;
			}
			unlink(link);
		}
		if (symlink(slave_name, link) < 0) {
			fprintf(stderr, "venus_simavr: symlink %s: %s\n", link, strerror(errno));
			return -1;
		}
		snprintf(link_path, sizeof link_path, "%s", link);
	}
	return master;
}

int pty_link_client_present(int master)
{
	struct pollfd p = { .fd = master, .events = 0 };
	if (poll(&p, 1, 0) < 0)
		return 0;
	return !(p.revents & POLLHUP);
}
