#!/usr/bin/env bash
# Check that every tool the build and the tests use can really do its job on this machine: each
# compiler builds (and runs, where it is a host binary) a tiny program the way the build does, so
# a missing runtime or library shows here, named, rather than as a link error deep in `make test`.
# A package being "installed" is not enough: clang links fuzzers only with its runtimes
# (libclang-rt-N-dev), which Debian ships apart and does not pull in without recommends.
#
#   scripts/toolcheck.sh          check; on failure one line per missing piece and the packages
#                                 to install, exit 1
#
# scripts/bootstrap.sh runs it (cached by the installed packages' versions). The compilers are
# the firmware Makefile's: HOST_CXX (g++), FUZZ_CXX (clang++), CC (cc), avr-gcc; ARDUINO is the
# Arduino core's folder.
set -uo pipefail

HOST_CXX=${HOST_CXX:-g++}
FUZZ_CXX=${FUZZ_CXX:-clang++}
CC=${CC:-cc}
ARDUINO=${ARDUINO:-/usr/share/arduino/hardware/arduino/avr}

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failed=()   # "what failed: install PACKAGES"
packages=()

fail() {  # fail "message" package...
  local msg=$1; shift
  failed+=("$msg: install $*")
  packages+=("$@")
}

have() { command -v "$1" >/dev/null 2>&1; }

# Builds "$@" quietly; on failure keeps the compiler's first error line for the message.
build() {
  local out
  if ! out=$("$@" 2>&1); then
    why=$(printf '%s\n' "$out" | grep -m1 -E "error|cannot find|No such file" || printf '%s\n' "$out" | head -1)
    return 1
  fi
}

# ---- AVR: the firmware image (gcc-avr, avr-libc) and the Arduino core it is built with
cat >"$tmp/avr.c" <<'EOF'
#include <avr/io.h>
int main(void) { DDRB = 1; for (;;) PORTB ^= 1; }
EOF
if ! have avr-gcc; then
  fail "avr-gcc not found" gcc-avr avr-libc
elif ! build avr-gcc -mmcu=atmega328p -Os -o "$tmp/avr.elf" "$tmp/avr.c"; then
  fail "avr-gcc cannot build an ATmega328P image ($why)" avr-libc
fi
[ -f "$ARDUINO/cores/arduino/Arduino.h" ] || fail "no Arduino AVR core in $ARDUINO" arduino-core-avr

# ---- host C++ (venus_host) and GoogleTest (the firmware's units, through cmake)
cat >"$tmp/host.cpp" <<'EOF'
#include <cstdio>
int main() { std::puts("ok"); return 0; }
EOF
if ! have "$HOST_CXX"; then
  fail "$HOST_CXX not found" g++
elif ! build "$HOST_CXX" -std=c++11 -o "$tmp/host" "$tmp/host.cpp" || ! "$tmp/host" >/dev/null; then
  fail "$HOST_CXX cannot build a C++ program ($why)" g++
else
  cat >"$tmp/gtest.cpp" <<'EOF'
#include <gtest/gtest.h>
TEST(Probe, Runs) { EXPECT_EQ(1, 1); }
EOF
  if ! build "$HOST_CXX" -std=c++14 -o "$tmp/gtest" "$tmp/gtest.cpp" -lgtest -lgtest_main -pthread \
     || ! "$tmp/gtest" >/dev/null; then
    fail "GoogleTest cannot be linked ($why)" libgtest-dev
  fi
fi
have cmake || fail "cmake not found" cmake

# ---- clang: the libFuzzer target, with ASan and UBSan (their runtimes are libclang-rt-N-dev)
cat >"$tmp/fuzz.cpp" <<'EOF'
extern "C" int LLVMFuzzerTestOneInput(const unsigned char *data, unsigned long size) {
  return size > 0 && data[0] == 0xff ? 0 : 0;
}
EOF
if ! have "$FUZZ_CXX"; then
  fail "$FUZZ_CXX not found" clang
else
  major=$("$FUZZ_CXX" -dumpversion 2>/dev/null | cut -d. -f1)
  rt=libclang-rt-${major:-N}-dev
  if ! build "$FUZZ_CXX" -g -O1 -fsanitize=fuzzer,address,undefined -o "$tmp/fuzz" "$tmp/fuzz.cpp"; then
    fail "$FUZZ_CXX cannot link a fuzzer with ASan/UBSan, its runtimes are missing ($why)" "$rt"
  elif ! "$tmp/fuzz" -runs=1 >/dev/null 2>&1; then
    fail "a fuzzer built by $FUZZ_CXX does not run" "$rt"
  fi
fi

# ---- simavr: the harness venus_simavr links libsimavr and libelf, found through pkg-config
cat >"$tmp/simavr.c" <<'EOF'
#include <sim_avr.h>
int main(void) { return avr_make_mcu_by_name("atmega328p") ? 0 : 1; }
EOF
if ! have pkg-config; then
  fail "pkg-config not found" pkg-config
elif ! pkg-config --exists simavr; then
  fail "simavr's pkg-config file not found" libsimavr-dev
elif ! build "$CC" $(pkg-config --cflags simavr) -o "$tmp/simavr" "$tmp/simavr.c" $(pkg-config --libs simavr) -lelf \
     || ! "$tmp/simavr" >/dev/null 2>&1; then
  fail "cannot build and run a program on libsimavr ($why)" libsimavr-dev libelf-dev simavr
fi

# ---- the terminal and browser tests
have tmux || fail "tmux not found" tmux
have chromium || fail "chromium not found" chromium
have chromedriver || fail "chromedriver not found" chromium-driver

if [ ${#failed[@]} -gt 0 ]; then
  for line in "${failed[@]}"; do echo "toolcheck: $line" >&2; done
  echo "toolcheck: as root: apt-get install --no-install-recommends $(printf '%s\n' "${packages[@]}" | awk '!seen[$0]++' | paste -sd' ')" >&2
  exit 1
fi
