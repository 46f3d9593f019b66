# A tiny Arduino sketch that exercises the harness: UART echo, motor-board writes, encoder and
# light-sensor reads. It stands in for venus.elf while testing the harness itself.
#   make -C firmware/simavr/testfw      ->  firmware/build/simavr_testfw.elf
BUILD   := ../../build
OBJDIR  := $(BUILD)/simavr-testfw
ELF     := $(BUILD)/simavr_testfw.elf
ARDUINO ?= /usr/share/arduino/hardware/arduino/avr
CORE    := $(ARDUINO)/cores/arduino
WIRE    := $(ARDUINO)/libraries/Wire/src

CC      := avr-gcc
CXX     := avr-g++
MCU     := -mmcu=atmega328p
DEFS    := -DF_CPU=16000000L -DARDUINO=10800 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR \
           -DDECIMAL_DIG=__DECIMAL_DIG__
INCS    := -I$(CORE) -I$(ARDUINO)/variants/standard -I$(WIRE) -I$(WIRE)/utility
CFLAGS  := $(MCU) $(DEFS) $(INCS) -Os -w -ffunction-sections -fdata-sections
CXXFLAGS:= $(CFLAGS) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics
CORE_C  := wiring.c wiring_digital.c hooks.c
CORE_CXX:= main.cpp HardwareSerial.cpp HardwareSerial0.cpp Print.cpp Stream.cpp abi.cpp new.cpp
OBJS    := $(addprefix $(OBJDIR)/,$(CORE_C:.c=.o) $(CORE_CXX:.cpp=.o) Wire.o twi.o testfw.o)

all: $(ELF)

$(ELF): $(OBJS)
	$(CXX) $(MCU) -Os -Wl,--gc-sections -o $@ $^ -lm

$(OBJDIR)/%.o: $(CORE)/%.c | $(OBJDIR)
	$(CC) $(CFLAGS) -c -o $@ $<
$(OBJDIR)/%.o: $(CORE)/%.cpp | $(OBJDIR)
	$(CXX) $(CXXFLAGS) -c -o $@ $<
$(OBJDIR)/Wire.o: $(WIRE)/Wire.cpp | $(OBJDIR)
	$(CXX) $(CXXFLAGS) -c -o $@ $<
$(OBJDIR)/twi.o: $(WIRE)/utility/twi.c | $(OBJDIR)
	$(CC) $(CFLAGS) -c -o $@ $<
$(OBJDIR)/testfw.o: testfw.cpp | $(OBJDIR)
	$(CXX) $(CXXFLAGS) -c -o $@ $<

$(OBJDIR):
	mkdir -p $@

clean:
	rm -rf $(OBJDIR) $(ELF)

.PHONY: all clean
