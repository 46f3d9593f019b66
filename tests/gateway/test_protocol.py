"""The line codec: both wire formats, the shared vectors, the hardened CRC spelling."""
from __future__ import annotations

import itertools
import json
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from services.arduino_gateway.protocol import PROTOCOL_JSON, Codec, ProtocolError, crc8, load_spec, reply_name

sys.path.insert(0, str(Path(__file__).resolve().parent))
VECTORS = PROTOCOL_JSON.parent / "vectors.json"


def parse(line: bytes) -> tuple[str, list[int], int | None]:
    """Split a line the way the board does: letter, numbers, CRC (or None)."""
    body = line.rstrip(b"\r")
    crc = None
    if b" *" in body:
        body, token = body.rsplit(b" *", 1)
        crc = int(token, 16)
        assert crc8(body) == crc
    tokens = body.split()
    return tokens[0].decode(), [int(t) for t in tokens[1:]], crc


def test_crc_is_crc8_smbus_from_the_protocol_file():
    spec = load_spec()
    assert crc8(b"123456789", spec.crc_poly, spec.crc_init) == spec.crc_check == 0xF4


def test_original_format_lines():
    c = Codec(crc=False)
    assert c.encode("M", (400, 0, 50, 1, -100), seq=0).data == b"M 0 551 400 0 50 1 -100\r"
    assert c.encode("S", (), seq=7).data == b"S 7 0\r"
    assert c.encode("V", (2, -30, 3, 30), seq=9).data == b"V 9 65 2 -30 3 30\r"
    assert c.encode("A", (100,)).data == b"A 100\r"
    assert c.encode("H").data == b"H\r"
    assert c.encode("I").data == b"I\r"


def test_crc_lines_append_the_token_to_the_original_line():
    c = Codec(crc=True, harden=False)
    line = c.encode("V", (0, 50, 1, -50), seq=3).data
    assert line.startswith(b"V 3 101 0 50 1 -50 *")
    assert parse(line)[2] is not None


def _vector_sends():
    cases = json.loads(VECTORS.read_text())["cases"]
    return [s["send"] for c in cases for s in c["steps"] if "send" in s]


def test_codec_writes_the_shared_vectors_byte_for_byte():
    """Every well-formed legacy command in the shared vectors is exactly what the codec writes."""
    spec = load_spec()
    checked = 0
    for raw in _vector_sends():
        for line in raw.replace("\n", "\r").split("\r"):
            if not line or "*" in line or "  " in line or line != line.strip():
                continue
            tokens = line.split(" ")
            cmd = spec.commands.get(tokens[0])
            try:
                nums = [int(t) for t in tokens[1:]]
            except ValueError:
                continue
            if [str(n) for n in nums] != tokens[1:]:
                continue  # '+1', '007': spellings the board refuses or the codec never writes
            if cmd is None:
                continue
            seq = None
            if cmd.state_changing or (cmd.seq == "optional" and len(nums) == len(cmd.params) + 2):
                if len(nums) < 2 or nums[1] != sum(abs(n) for n in nums[2:]):
                    continue
                seq, nums = nums[0], nums[2:]
            try:
                encoded = Codec(crc=False).encode(tokens[0], tuple(nums), seq).data
            except ProtocolError:
                continue  # a vector of a line the board must refuse
            assert encoded == line.encode() + b"\r"
            checked += 1
    assert checked >= 10


@pytest.mark.parametrize("letter, params, seq", [
    ("Q", (), None), ("M", (100, 0, 101), 1), ("M", (100, 6, 50), 1), ("V", (), 1), ("V", (0, 1, 0, 2), 1),
    ("M", (60001, 0, 50), 1), ("S", (), 10), ("S", (), None), ("I", (), 3), ("A", (256,), None),
    ("V", (0, 1.5), 1),
])
def test_out_of_range_or_malformed_commands_never_become_lines(letter, params, seq):
    with pytest.raises(ProtocolError):
        Codec().encode(letter, params, seq)


def test_reply_codes_come_from_the_protocol_file():
    spec = load_spec()
    assert reply_name(spec, ord("D")) == "done" and reply_name(spec, ord("C")) == "checksum"
    assert reply_name(spec, ord("x")) is None and reply_name(spec, 0xC4) is None


powers = st.integers(-100, 100)
pair_lists = st.lists(st.tuples(st.integers(0, 5), powers), min_size=1, max_size=4, unique_by=lambda p: p[0])


@settings(max_examples=300, deadline=None)
@given(pairs=pair_lists, seq=st.integers(0, 9), letter=st.sampled_from("VMR"), crc=st.booleans())
def test_lines_round_trip_and_carry_the_original_checksum(pairs, seq, letter, crc):
    fixed = () if letter == "V" else (500,)
    params = fixed + tuple(v for p in pairs for v in p)
    line = Codec(crc=crc).encode(letter, params, seq).data
    assert len(line) - 1 <= load_spec().line_max
    got_letter, nums, token = parse(line)
    assert got_letter == letter and nums[0] == seq and (token is not None) == crc
    assert nums[1] == sum(abs(n) for n in nums[2:])
    got_pairs = sorted(zip(nums[2 + len(fixed)::2], nums[3 + len(fixed)::2]))
    assert got_pairs == sorted(pairs) and tuple(nums[2:2 + len(fixed)]) == fixed


@settings(max_examples=300, deadline=None)
@given(pairs=st.lists(st.tuples(st.integers(0, 3), st.integers(-100, -1)), min_size=1, max_size=4,
                      unique_by=lambda p: p[0]), seq=st.integers(0, 9))
def test_hardened_lines_catch_every_lost_minus(pairs, seq):
    """A lost '-' leaves the original checksum intact; the CRC must see every such loss."""
    line = Codec(crc=True).encode("V", tuple(v for p in pairs for v in p), seq).data
    body, token = line.rstrip(b"\r").rsplit(b" *", 1)
    good = int(token, 16)
    minus = [i for i, b in enumerate(body) if b == ord("-")]
    for i in minus:
        assert crc8(body[:i] + body[i + 1:]) != good
    for i in minus:
        for j in minus:
            if i < j:
                assert crc8(body[:i] + body[i + 1:j] + body[j + 1:]) != good


def naive_sign_flip_risk(body: bytes) -> float:
    """sign_flip_risk spelt out: every mutated body built whole, its CRC computed afresh."""
    from services.arduino_gateway.protocol import FLIPS_MAX, LEAD_MAX, P_DROP, P_DUP, P_MEND
    minus = [i for i, b in enumerate(body) if b == ord("-")]
    lead = len(body) - len(body.lstrip(b" "))
    good, risk = crc8(body), 0.0
    for k in range(1, min(len(minus), FLIPS_MAX) + 1):
        for drop in itertools.combinations(minus, k):
            kept = bytes(b for i, b in enumerate(body) if i not in drop)
            variants = [(kept, 1.0)]
            if lead:
                variants.append((kept[1:], P_DROP))
            if 0 < lead < LEAD_MAX:
                variants.append((b" " + kept, P_DUP))
            for mutated, p in variants:
                diff = crc8(mutated) ^ good
                if diff == 0:
                    risk += P_DROP ** k * p
                elif diff < 16 or diff % 16 == 0:
                    risk += P_DROP ** k * p * P_MEND
    return risk


@settings(max_examples=300, deadline=None)
@given(pairs=st.lists(st.tuples(st.integers(0, 5), powers), min_size=1, max_size=6, unique_by=lambda p: p[0]),
       seq=st.integers(0, 9), lead=st.integers(0, 2))
def test_sign_flip_risk_is_what_it_says(pairs, seq, lead):
    from services.arduino_gateway.protocol import sign_flip_risk
    params = tuple(v for p in pairs for v in p)
    body = b" " * lead + b"V %d %d " % (seq, sum(map(abs, params))) + " ".join(map(str, params)).encode()
    assert sign_flip_risk(body) == pytest.approx(naive_sign_flip_risk(body), rel=1e-12, abs=0)


@settings(max_examples=200, deadline=None)
@given(pairs=st.lists(st.tuples(st.integers(0, 5), powers), min_size=1, max_size=4, unique_by=lambda p: p[0]),
       seq=st.integers(0, 9), letter=st.sampled_from("VMR"))
def test_the_encoder_picks_the_spelling_of_least_risk(pairs, seq, letter):
    from services.arduino_gateway.protocol import sign_flip_risk
    codec = Codec(crc=True)
    fixed = () if letter == "V" else (500,)
    params = fixed + tuple(v for p in pairs for v in p)
    body = codec.encode(letter, params, seq).data.rsplit(b" *", 1)[0]
    head = (seq, sum(abs(p) for p in params))
    risks = [sign_flip_risk(b) for b in codec._candidates(letter, head, params, codec.spec.commands[letter])]
    assert sign_flip_risk(body) == min(risks)


def test_bench_commands_leave_no_likely_sign_flip():
    """The fault bench's commands (four pairs, both signs): every lost '-', any two, any three, with
    or without a leading space lost or doubled, changes the CRC in both hex digits, but for a few
    lines whose leftover risk is a leading-space change and a mended digit together."""
    import faults
    from services.arduino_gateway.protocol import sign_flip_risk
    codec = Codec(crc=True)
    risks = [sign_flip_risk(codec.encode("V", faults.command(i), i % 10).data.rsplit(b" *", 1)[0])
             for i in range(3000)]
    assert sum(r > 0 for r in risks) <= 10 and max(risks) < 1e-6
