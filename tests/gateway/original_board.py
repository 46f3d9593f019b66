"""A fake of the original team's board (SDP 2016 firmware) behind a pty, at real serial timing.

What it does as the original did (hardware-and-protocol-facts.md, and the issue's findings
with the original sketch in simavr): `CMD seq checksum params...` lines, checksum = sum of
|params|, a duplicate seq acked and not run; every D sent ten times, one byte time apart (the
other replies once); no answer at all to `I` or `Y m` while a motor runs; no watchdog (a `V`
runs until told otherwise); `S` stops all; `R` ends when its encoder mean reaches its units,
here at 1 unit per second per percent of mean power (80 units/s at 80); a reset (the
port opened again, as DTR resets an Uno) forgets the seq but does not stop the motor board,
which keeps what it was told. Nothing here is the Venus firmware's code.

    board = OriginalBoard().start()    # board.path is the port to open
    ... board.powers, board.events, board.opens, board.early_lines ...
    board.stop()
"""
from __future__ import annotations

import os
import select
import threading
import time
import tty

BYTE_S = 10 / 115200  # 8N1 at 115200
REPEAT = 10


class OriginalBoard:
    def __init__(self, light: int = 0) -> None:
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.path = os.ttyname(slave)
        os.close(slave)
        self.light = light
        self.powers = [0] * 6
        self.rotary: tuple[float, float] | None = None  # (units left, last update time)
        self.timed: dict[int, float] = {}  # motor -> stop time
        self.seq: int | None = None
        self.events: list[tuple[float, str]] = []  # (time, "V 1 80 ..." / "motor 0 80" / "reset")
        self.lines: list[tuple[float, str]] = []
        self.opens = 0
        self.early_lines = 0  # lines that began while this board was still sending a reply
        self.mute = False  # the radio is gone: nothing in, nothing out
        self._busy_until = 0.0  # the last reply byte leaves then
        self._buf = b""
        self._open = False
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="original-board", daemon=True)

    def start(self) -> "OriginalBoard":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        os.close(self.master)

    # -- what the board does
    def running(self) -> bool:
        return any(self.powers)

    def _event(self, text: str) -> None:
        self.events.append((time.monotonic(), text))

    def _set(self, motor: int, power: int) -> None:
        self.powers[motor] = power
        self._event(f"motor {motor} {power}")

    def _stop_all(self) -> None:
        self.powers = [0] * 6
        self.rotary = None
        self.timed.clear()
        self._event("stopall")

    def _advance(self, now: float) -> None:
        for m, t in list(self.timed.items()):
            if now >= t:
                del self.timed[m]
                self._set(m, 0)
        if self.rotary is not None:
            left, last = self.rotary
            rate = 1.0 * sum(abs(p) for p in self.powers[:4]) / 4
            left -= rate * (now - last)
            if left <= 0 or rate == 0:
                self._stop_all()
            else:
                self.rotary = (left, now)

    def _reply(self, code: str, now: float) -> None:
        n = REPEAT if code == "D" else 1
        early = False
        for k in range(n):
            if k and not early and select.select([self.master], [], [], 0)[0]:
                early = True  # the PC's next line is coming in while its copies still go out
                self.early_lines += 1
            start = max(now, self._busy_until)
            delay = start - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if not self.mute:
                os.write(self.master, code.encode())
            self._busy_until = max(start, time.monotonic()) + BYTE_S
            now = self._busy_until

    def _line(self, text: str, now: float) -> None:
        self.lines.append((now, text))
        tok = text.split()
        if not tok:
            return
        cmd, args = tok[0], tok[1:]
        try:
            nums = [int(a) for a in args]
        except ValueError:
            return self._reply("U", now)
        if cmd in ("I", "Y", "A"):
            if cmd == "I":
                return None if self.running() else self._reply("D", now)   # silent while moving
            if cmd == "Y":
                return None if nums and self.powers[nums[0]] else self._reply("D", now)
            return self._reply("D" if nums and self.light > nums[0] else "N", now)
        if cmd == "H":
            self.seq = None
            return self._reply("D", now)
        if cmd not in ("M", "R", "V", "S", "T") or len(nums) < 2:
            return self._reply("U", now)
        seq, chk, params = nums[0], nums[1], nums[2:]
        if chk != sum(abs(p) for p in params):
            return self._reply("C", now)
        if seq == self.seq:
            return self._reply("D", now)
        self.seq = seq
        self._event(text)
        if cmd == "S":
            self._stop_all()
        elif cmd == "T":
            pass
        else:
            head = 0 if cmd == "V" else 1
            pairs = list(zip(params[head::2], params[head + 1::2]))
            for m, p in pairs:
                self._set(m, p)
                self.timed.pop(m, None)
            if cmd == "M":
                for m, _ in pairs:
                    self.timed[m] = now + params[0] / 1000.0
            elif cmd == "R":
                self.rotary = (float(params[0]), now)
        self._reply("D", now)

    # -- the pump
    def _run(self) -> None:
        poller = select.poll()
        poller.register(self.master, select.POLLIN | select.POLLHUP)
        while not self._stop.is_set():
            events = poller.poll(1)
            now = time.monotonic()
            with self._lock:
                self._advance(now)
            hup = any(ev & select.POLLHUP for _, ev in events)
            if not hup and not self._open:
                self._open = True
                self.opens += 1
                if self.opens > 1:  # DTR: the Uno resets, the motor board does not
                    self.seq = None
                    self._event("reset")
            if hup:
                self._open = False
                time.sleep(0.002)
                continue
            if not any(ev & select.POLLIN for _, ev in events):
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                continue
            if self.mute:
                continue
            for b in data:
                c = bytes([b])
                if c in (b"\r", b"\n"):
                    line, self._buf = self._buf.decode(errors="replace"), b""
                    with self._lock:
                        self._line(line, time.monotonic())
                else:
                    self._buf += c
