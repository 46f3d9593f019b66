# venus_simavr: the robot's Uno in simavr behind a pty (see README.md).
#   make -C firmware/simavr           ->  firmware/build/venus_simavr
#   make -C firmware/simavr testfw    ->  firmware/build/simavr_testfw.elf (the harness's own test sketch)
BUILD   := ../build
OBJDIR  := $(BUILD)/simavr-obj
BIN     := $(BUILD)/venus_simavr

CC      ?= cc
SIMAVR_CFLAGS := $(shell pkg-config --cflags simavr 2>/dev/null || echo -I/usr/include/simavr)
SIMAVR_LIBS   := $(shell pkg-config --libs simavr 2>/dev/null || echo -lsimavr)
CFLAGS  ?= -O2 -g
CFLAGS  += -std=gnu11 -Wall -Wextra -Wno-unused-parameter $(SIMAVR_CFLAGS) -MMD -MP
LDLIBS  := $(SIMAVR_LIBS) -lelf

SRCS    := main.c side_channel.c i2c_bus.c uart_bridge.c pty_link.c
OBJS    := $(addprefix $(OBJDIR)/,$(SRCS:.c=.o))

all: $(BIN)

$(BIN): $(OBJS)
	$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

$(OBJDIR)/%.o: %.c | $(OBJDIR)
	$(CC) $(CFLAGS) -c -o $@ $<

$(OBJDIR):
	mkdir -p $@

testfw:
	$(MAKE) -C testfw

clean:
	rm -rf $(OBJDIR) $(BIN)
	$(MAKE) -C testfw clean

-include $(OBJS:.o=.d)

.PHONY: all testfw clean
