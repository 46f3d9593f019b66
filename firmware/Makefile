# Venus firmware: one portable core (src/), three shells (avr/, host/, test/).
#
#   make -C firmware all     AVR image, venus_host, gtest binaries, fuzzer, venus_simavr
#   make -C firmware test    ctest (units + shared vectors + drift check), then a bounded fuzz run
#   make -C firmware proto   regenerate src/proto_codes.h from schemas/protocol/protocol.json
#   make -C firmware flash PORT=/dev/ttyACM0   upload build/venus.hex to a real Uno with avrdude
#
# Everything lands in build/ (gitignored). No arduino-mk: the Debian Arduino core is compiled
# here directly, with the flags of its platform.txt.

BUILD   := build
PYTHON  ?= $(shell command -v python3 || echo python3)
JOBS    ?= 2

CORE_SRC := $(wildcard src/*.cpp)
CORE_HDR := $(wildcard src/*.h) $(wildcard emu/*.h)

# ---------------------------------------------------------------------------------------------
# AVR: Arduino Uno (ATmega328P, 16 MHz, optiboot: 32256 bytes of flash for the sketch, 2 KB RAM)
ARDUINO  ?= /usr/share/arduino/hardware/arduino/avr
ACORE    := $(ARDUINO)/cores/arduino
AVARIANT := $(ARDUINO)/variants/standard
AWIRE    := $(ARDUINO)/libraries/Wire/src
AVR_OBJ  := $(BUILD)/avr
MCU      := atmega328p
FLASH_MAX := 32256
RAM_MAX   := 2048
LIMIT_PCT := 90

AVR_DEFS  := -mmcu=$(MCU) -DF_CPU=16000000L -DARDUINO=10807 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR \
             -DDECIMAL_DIG=__DECIMAL_DIG__ -DSERIAL_RX_BUFFER_SIZE=128
AVR_INC   := -I$(ACORE) -I$(AVARIANT) -I$(AWIRE) -I$(AWIRE)/utility
AVR_COMMON := -g -Os -Wall -ffunction-sections -fdata-sections -flto -MMD $(AVR_DEFS) $(AVR_INC)
AVR_CFLAGS   := $(AVR_COMMON) -std=gnu11 -fno-fat-lto-objects
AVR_CXXFLAGS := $(AVR_COMMON) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -Wno-error=narrowing
AVR_OURFLAGS := -Wextra -Werror

ACORE_C   := $(wildcard $(ACORE)/*.c)
ACORE_CPP := $(wildcard $(ACORE)/*.cpp)
ACORE_S   := $(wildcard $(ACORE)/*.S)
AVR_LIB_OBJS := $(patsubst $(ACORE)/%,$(AVR_OBJ)/core/%.o,$(ACORE_C) $(ACORE_CPP) $(ACORE_S)) \
                $(AVR_OBJ)/wire/Wire.cpp.o $(AVR_OBJ)/wire/twi.c.o
AVR_OUR_OBJS := $(patsubst %,$(AVR_OBJ)/%.o,$(CORE_SRC) $(wildcard avr/*.cpp))

# ---------------------------------------------------------------------------------------------
# Host
HOST_CXX      ?= g++
HOST_CXXFLAGS := -std=c++11 -O2 -g -Wall -Wextra -Werror -Wpedantic
FUZZ_CXX      ?= clang++
FUZZ_FLAGS    := -std=c++11 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
FUZZ_SECONDS  ?= 40

.PHONY: all avr host tests fuzz simavr test ctest fuzz-run proto proto-check size flash clean

all: proto-check avr host tests fuzz simavr

# ---- protocol header -------------------------------------------------------------------------
proto:
	$(PYTHON) tools/gen_protocol.py header src/proto_codes.h

proto-check:
	@$(PYTHON) tools/gen_protocol.py check src/proto_codes.h

# ---- AVR image --------------------------------------------------------------------------------
avr: $(BUILD)/venus.hex size

$(AVR_OBJ)/core/%.c.o: $(ACORE)/%.c
	@mkdir -p $(dir $@)
	avr-gcc $(AVR_CFLAGS) -c $< -o $@
$(AVR_OBJ)/core/%.cpp.o: $(ACORE)/%.cpp
	@mkdir -p $(dir $@)
	avr-g++ $(AVR_CXXFLAGS) -fpermissive -c $< -o $@
$(AVR_OBJ)/core/%.S.o: $(ACORE)/%.S
	@mkdir -p $(dir $@)
	avr-gcc -x assembler-with-cpp $(AVR_COMMON) -c $< -o $@
$(AVR_OBJ)/wire/Wire.cpp.o: $(AWIRE)/Wire.cpp
	@mkdir -p $(dir $@)
	avr-g++ $(AVR_CXXFLAGS) -c $< -o $@
$(AVR_OBJ)/wire/twi.c.o: $(AWIRE)/utility/twi.c
	@mkdir -p $(dir $@)
	avr-gcc $(AVR_CFLAGS) -c $< -o $@
$(AVR_OBJ)/%.cpp.o: %.cpp
	@mkdir -p $(dir $@)
	avr-g++ $(AVR_CXXFLAGS) $(AVR_OURFLAGS) -c $< -o $@

$(BUILD)/venus.elf: $(AVR_OUR_OBJS) $(AVR_LIB_OBJS)
	avr-gcc -mmcu=$(MCU) -Os -g -flto -fuse-linker-plugin -Wl,--gc-sections -o $@ $^ -lm

$(BUILD)/venus.hex: $(BUILD)/venus.elf
	avr-objcopy -O ihex -R .eeprom $< $@

# Flash = .text + .data (initialised data is stored in flash); RAM = .data + .bss + .noinit.
# Fails the build above LIMIT_PCT of either, so there is always room to grow and for the stack.
size: $(BUILD)/venus.elf
	@avr-size -A $< | awk -v fmax=$(FLASH_MAX) -v rmax=$(RAM_MAX) -v pct=$(LIMIT_PCT) ' \
	  $$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} $$1==".noinit"{n=$$2} \
	  END { f=t+d; r=d+b+n; \
	    printf "venus.elf: flash %d / %d bytes (%.1f%%), RAM %d / %d bytes (%.1f%%)\n", \
	      f, fmax, 100*f/fmax, r, rmax, 100*r/rmax; \
	    if (f*100 > fmax*pct || r*100 > rmax*pct) { print "venus.elf: over " pct "% of flash or RAM" > "/dev/stderr"; exit 1 } }'

PORT ?= /dev/ttyACM0
flash: $(BUILD)/venus.hex
	avrdude -p $(MCU) -c arduino -P $(PORT) -b 115200 -D -U flash:w:$<:i

# ---- host binary ------------------------------------------------------------------------------
host: $(BUILD)/venus_host $(BUILD)/venus_linecheck

$(BUILD)/venus_host: $(CORE_SRC) emu/boards.cpp host/main_host.cpp $(CORE_HDR)
	@mkdir -p $(BUILD)
	$(HOST_CXX) $(HOST_CXXFLAGS) -o $@ $(CORE_SRC) emu/boards.cpp host/main_host.cpp

# The board's line check as a filter (tools/line_check.cpp): statistics over damaged lines.
$(BUILD)/venus_linecheck: src/line.cpp src/parse.cpp src/crc8.cpp tools/line_check.cpp $(CORE_HDR)
	@mkdir -p $(BUILD)
	$(HOST_CXX) $(HOST_CXXFLAGS) -Isrc -o $@ src/line.cpp src/parse.cpp src/crc8.cpp tools/line_check.cpp

# ---- GoogleTest (CMake + ctest) ---------------------------------------------------------------
tests:
	cmake -S . -B $(BUILD)/cmake -DCMAKE_BUILD_TYPE=Debug -DPython3_EXECUTABLE=$(PYTHON) >/dev/null
	cmake --build $(BUILD)/cmake -j $(JOBS)

# ---- libFuzzer target -------------------------------------------------------------------------
fuzz: $(BUILD)/fuzz_core

$(BUILD)/fuzz_core: $(CORE_SRC) emu/boards.cpp test/fake_hal.cpp test/parse_ref.cpp fuzz/fuzz_core.cpp $(CORE_HDR) test/parse_ref.h
	@mkdir -p $(BUILD)
	$(FUZZ_CXX) $(FUZZ_FLAGS) -o $@ $(CORE_SRC) emu/boards.cpp test/fake_hal.cpp test/parse_ref.cpp fuzz/fuzz_core.cpp

# ---- simavr harness (the other half of the firmware team owns simavr/) -----------------------
simavr:
	@if [ -f simavr/Makefile ]; then $(MAKE) -C simavr; else echo "simavr/: no Makefile yet, skipped"; fi

# ---- tests ------------------------------------------------------------------------------------
test: ctest fuzz-run

ctest: tests
	ctest --test-dir $(BUILD)/cmake --output-on-failure -j $(JOBS)

# Seeds: every line of the shared vectors. Fresh corpus each run; artifacts (crash inputs) in build/.
fuzz-run: $(BUILD)/fuzz_core
	@rm -rf $(BUILD)/fuzz-corpus && mkdir -p $(BUILD)/fuzz-corpus $(BUILD)/fuzz-seeds
	@$(PYTHON) tools/fuzz_seeds.py $(BUILD)/fuzz-seeds
	$(BUILD)/fuzz_core -max_total_time=$(FUZZ_SECONDS) -timeout=10 -rss_limit_mb=1024 -print_final_stats=1 \
	  -artifact_prefix=$(BUILD)/fuzz- $(BUILD)/fuzz-corpus $(BUILD)/fuzz-seeds 2>$(BUILD)/fuzz.log \
	  || { tail -50 $(BUILD)/fuzz.log; exit 1; }
	@grep -E "stat::number_of_executed_units|Done" $(BUILD)/fuzz.log | head -3

clean:
	rm -rf $(BUILD)/avr $(BUILD)/cmake $(BUILD)/venus.elf $(BUILD)/venus.hex $(BUILD)/venus_host \
	  $(BUILD)/fuzz_core $(BUILD)/fuzz-* $(BUILD)/fuzz.log
	@if [ -f simavr/Makefile ]; then $(MAKE) -C simavr clean; fi

-include $(shell find $(AVR_OBJ) -name '*.d' 2>/dev/null)
