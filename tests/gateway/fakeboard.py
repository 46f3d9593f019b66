"""A few lines of board for the pure tests of the link: dedup by seq, CRC mode, one reply a line.

Not the firmware (that runs in the firmware tests): just enough to answer the link's lines so
the state machine can be driven with synthetic time, lost bytes and resets.
"""
from __future__ import annotations

from services.arduino_gateway.protocol import crc8


class FakeBoard:
    def __init__(self, original: bool = False) -> None:
        self.original = original
        self.crc = False
        self.last_seq: int | None = None
        self.executed: list[bytes] = []
        self.buf = b""

    def reset(self) -> None:
        self.crc, self.last_seq, self.buf = False, None, b""

    def feed(self, data: bytes) -> bytes:
        out = b""
        self.buf += data
        while b"\r" in self.buf:
            line, self.buf = self.buf.split(b"\r", 1)
            out += self.line(line)
        return out

    def line(self, line: bytes) -> bytes:
        reply = self._line(line)
        return reply * 10 if self.original and reply == b"D" else reply

    def _line(self, line: bytes) -> bytes:
        body = line
        if b" *" in line:
            body, token = line.rsplit(b" *", 1)
            if int(token, 16) != crc8(body):
                return b"C"
        elif self.crc:  # every line needs its token in CRC mode, H included
            return b"C"
        tokens = body.split()
        letter, nums = tokens[0].decode(), [int(t) for t in tokens[1:]]
        if letter == "H":
            self.last_seq = None
            self.crc = not self.original and nums == [1]
            return b"D"
        if letter in "IYA":
            return b"D"
        seq, chk, params = nums[0], nums[1], nums[2:]
        if chk != sum(abs(p) for p in params):
            return b"C"
        if seq != self.last_seq:
            self.last_seq = seq
            self.executed.append(body)
        return b"D"
