"""Damaged copies that pass the line check: the board's own parser (firmware/src/parse.cpp,
built as `venus_linecheck`) over copies of the gateway's CRC lines damaged by the fault relay's
model (`Direction`: 5 % of bytes lost, 1 % changed, 1 % doubled).

The legacy checksum cannot see a sign (|-50| = |50|), so a lost '-' was caught by the CRC-8
alone; a second change that kept the command (a doubled space, "0" doubled, a space turned into a
tab, a token digit changed to match) let it pass one time in 256. Over the shipped fault bench
(about 246,000 copies for 10^4 commands) that was 1.2 wrong commands per million copies: the one
"corrupted executed" command, a copy with a flipped sign, and the one "lost" command, whose own
copies then came as duplicates of its seq and were acked without running.
"""
from __future__ import annotations

import random
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))

import faults  # noqa: E402
from board import Board  # noqa: E402
from services.arduino_gateway.fault_relay import Direction  # noqa: E402
from services.arduino_gateway.protocol import Codec, crc8, sign_flip_risk  # noqa: E402

LINECHECK = ROOT / "firmware" / "build" / "venus_linecheck"

# Copies that ran on the board before: the relay's model, seeds 1-4 and 11-18 of 20,000 commands
# x 25 copies (7 in 6 million copies), each as sent and as the board got it.
RAN = [
    (b"V 6 250 0 71 1 -76 2 -31 3 -66 *A4", b"V 6 250 00 71 1 76 2 -31 3 -66\t*A4"),  # '-' lost, '0' doubled, tab
    (b"V 1 242 0 84 1 43 2 -67 3 42 *24", b"V 1 242 00 84 1 43 2 67 3 42 *24"),  # '-' lost, '0' doubled
    (b"V 2 236 0 65 1 -84 2 68 3 -13 *DE", b"V 2 236 00 65 1 -84 2 68 3 13 *DE"),
    (b"V 2 222 0 -79 1 -39 2 -45 3 -53 *D8", b"V 2 222 0 -79 1 -39  2 45 3 -53  *D8"),  # spaces doubled
    (b"V 3 229 0 64 1 -64 2 -59 3 36 *9F", b"V 3 229 0 64 1 64 2  -59  3 36 *9F"),
    (b"V 5 207 0 20 1 -39 2 -47 3 95 *0D", b"V 5 207 0 20 1 39 2 -47 3 95 *5D"),  # '-' lost, token 0 -> 5
]


@pytest.fixture(scope="module")
def linecheck() -> Path:
    subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"), "host"], check=True)
    return LINECHECK


def accepted(linecheck: Path, data: bytes) -> list[tuple[int, str, int, tuple[int, ...]]]:
    out = subprocess.run([str(linecheck)], input=data, capture_output=True, check=True).stdout.decode()
    rows = []
    for row in out.splitlines():
        f = row.split()
        rows.append((int(f[0]), f[1], int(f[2]), tuple(map(int, f[3:]))))
    return rows


def test_the_copies_that_ran_are_refused_or_never_sent(linecheck):
    """Five of them are not spelt canonically (refused in CRC mode); the sixth, a lost '-' whose
    CRC changed in one hex digit only, is a spelling the encoder no longer picks."""
    for sent, got in RAN:
        body = sent.rsplit(b" *", 1)[0]
        assert int(sent.rsplit(b"*", 1)[1], 16) == crc8(body)
        if accepted(linecheck, got + b"\r"):
            assert sign_flip_risk(body) > 0, got
            letter, *nums = body.split()
            line = Codec(crc=True).encode(letter.decode(), tuple(map(int, nums[2:])), int(nums[0])).data
            assert line.rsplit(b" *", 1)[0] != body and sign_flip_risk(line.rsplit(b" *", 1)[0]) == 0


def test_the_board_refuses_them_in_crc_mode():
    """The same bytes to the real firmware (venus_host) in CRC mode: C to each, and no motor moves."""
    board = Board("host")
    try:
        import serial
        with serial.Serial(board.pty, 115200, timeout=2) as port:
            port.write(Codec().encode("H", (1,), crc=True).data)
            assert port.read(1) == b"D"
            for _, got in RAN[:5]:
                port.write(got + b"\r")
                assert port.read(1) == b"C", got
            port.write(RAN[0][0] + b"\r")
            assert port.read(1) == b"D"
            assert board.wait_for("motor", 4)
        motors = [a for _, w, a in board.events() if w == "motor"]
        assert motors == [("0", "71"), ("1", "-76"), ("2", "-31"), ("3", "-66")]
    finally:
        board.stop()


def second_change(line: bytes, rng: random.Random) -> bytes:
    """One change that leaves a legacy line's command as it was: a space doubled, a lone "0"
    doubled, a space turned into a tab, one leading space lost or added, or one hex digit of the
    CRC token changed (which mends a CRC changed in that digit only)."""
    body, token = line[:-1].rsplit(b" *", 1)
    kind = rng.randrange(5)
    spaces = [k for k, b in enumerate(body) if b == 0x20]
    if kind == 0:
        k = rng.choice(spaces + [len(body)])
        return body[:k] + b" " + body[k:] + b" *" + token + b"\r"
    if kind == 1:
        zeros = [k for k in range(len(body)) if body[k:k + 1] == b"0" and body[k - 1:k] == b" "
                 and body[k + 1:k + 2] in (b" ", b"")]
        if zeros:
            k = rng.choice(zeros)
            return body[:k] + b"0" + body[k:] + b" *" + token + b"\r"
    if kind == 2:
        k = rng.choice(spaces + [len(body)])
        if k == len(body):
            return body + b"\t*" + token + b"\r"
        return body[:k] + b"\t" + body[k + 1:] + b" *" + token + b"\r"
    if kind == 3:
        body = body[1:] if body.startswith(b" ") and rng.random() < 0.5 else b" " + body
        return body + b" *" + token + b"\r"
    k = rng.randrange(2)
    token = token[:k] + rng.choice(b"0123456789ABCDEFabcdef").to_bytes(1, "big") + token[k + 1:]
    return body + b" *" + token + b"\r"


def sign_flipped_copies(n: int, seed: int, codec: Codec) -> tuple[bytes, list[int], list[tuple]]:
    """n copies of distinct V lines, each with one '-' lost (the change the legacy checksum cannot
    see) and one change that keeps the command (`second_change`), then damaged by the relay's
    model: its likeliest way to a wrong command, forced (importance sampling: such a copy is
    about 3,000 times rarer than a copy in the plain model). Returns the bytes, each copy's end
    offset and what each copy asked."""
    rng = random.Random(seed)
    direction = Direction("to_board", random.Random(f"{seed}:to_board"), 0.05, 0.01, 0.01, 0.0)
    out, ends, asked = bytearray(), [], []
    i = 0
    while len(ends) < n:
        cmd, seq = faults.command(i), i % 10
        i += 1
        line = codec.encode("V", cmd, seq).data
        minus = [k for k, b in enumerate(line) if b == ord("-")]
        if not minus:
            continue
        k = rng.choice(minus)
        direction.queue.clear()
        direction.take(second_change(line[:k] + line[k + 1:], rng), 0.0)
        out += bytes(b for _, b in direction.queue)
        ends.append(len(out))
        asked.append((seq, tuple(sorted(zip(cmd[0::2], cmd[1::2])))))
    return bytes(out), ends, asked


def wrong_commands(linecheck: Path, data: bytes, ends: list[int], asked: list[tuple]) -> list:
    import bisect
    wrong = []
    for off, letter, seq, nums in accepted(linecheck, data):
        j = min(bisect.bisect_left(ends, off + 1), len(ends) - 1)
        if letter != "V" or (seq, tuple(sorted(zip(nums[0::2], nums[1::2])))) != asked[j]:
            wrong.append((asked[j], letter, seq, nums))
    return wrong


def test_no_sign_flip_passes_under_the_relay_model(linecheck):
    """100,000 copies with a lost '-', a change that keeps the command and the relay's damage:
    before (the CRC-8 alone against a flipped sign, any spelling taken) 29 of them ran as commands
    with a flipped sign; now none does."""
    data, ends, asked = sign_flipped_copies(100_000, seed=3, codec=Codec(crc=True))
    assert wrong_commands(linecheck, data, ends, asked) == []


def test_a_kept_run_replays_through_the_board_parser(tmp_path, linecheck):
    """bench/gateway.py --replay: the relay's trace, board-bound bytes only, in order, through the
    board's parser; a line the board would take that no command asked for is named."""
    codec = Codec(crc=True)
    flipped = list(faults.command(1))
    flipped[1] = -flipped[1]
    lines = [Codec().encode("H", (1,), crc=True).data, codec.encode("V", faults.command(0), 1).data,
             codec.encode("V", tuple(flipped), 2).data]
    data = b"".join(lines)
    trace = tmp_path / "relay_trace.txt"
    trace.write_text(f"1.0 > {data[:20].hex()}\n1.1 < 44\n1.2 > {data[20:].hex()}\n")
    assert faults.board_bytes(trace) == data
    got = faults.replay(trace, 2)
    assert got["taken"] == 1
    assert [(seq, pairs) for _, seq, pairs in got["unasked"]] == [(2, tuple(sorted(zip(flipped[0::2], flipped[1::2]))))]


def test_one_stray_motor_event_costs_one_corrupted_run_not_every_later_one():
    """faults.match read events four at a time: one lone event (a damaged line that ran with
    fewer motors) shifted every later group, and 2,000 commands then looked corrupted."""
    def run(i, order=(0, 1, 2, 3)):
        p = faults.powers_for(i)
        return [(0, m, p[m]) for m in order]

    events = run(0) + run(1, (2, 0, 3, 1)) + [(0, 3, 55)] + run(2) + run(3) + run(4)[:2] + run(5) + run(5)
    runs, corrupted, in_order = faults.match_events(events, 6)
    assert [runs[i] for i in range(6)] == [1, 1, 1, 1, 0, 2] and corrupted == 2 and not in_order
    sign = [(0, m, -p if m == 2 else p) for _, m, p in run(1)]
    runs, corrupted, in_order = faults.match_events(run(0) + sign + run(2), 3)
    assert [runs[i] for i in range(3)] == [1, 0, 1] and corrupted == 1 and in_order
