#!/usr/bin/env python3
"""Write vectors.json: the shared test vectors of the serial protocol.

The expectations below are written by hand; this script only spells the lines (checksums and
CRC tokens) so that a typo in a checksum cannot make a vector test the wrong thing. Run it after
editing, commit both files; tests/firmware and the firmware's gtest runner read vectors.json.

    python3 schemas/protocol/make_vectors.py
"""
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def crc8(data: bytes) -> int:
    """CRC-8/SMBUS: poly 0x07, init 0, MSB first, no final xor."""
    crc = 0
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def body(letter, seq=None, *params):
    """A legacy line without terminator: seq commands get their checksum, queries none."""
    if seq is None:
        return " ".join([letter] + [str(p) for p in params])
    chk = sum(abs(p) for p in params)
    return " ".join([letter, str(seq), str(chk)] + [str(p) for p in params])


def with_crc(text):
    return "%s *%02X" % (text, crc8(text.encode()))


def L(letter, seq=None, *params, crc=False, end="\r"):
    t = body(letter, seq, *params)
    return (with_crc(t) if crc else t) + end


def send(line, reply, events=()):
    return {"send": line, "reply": reply, "events": list(events)}


def wait(ms, events=()):
    return {"wait_ms": ms, "events": list(events)}


def enc(counts, events=()):
    return {"enc": list(counts), "events": list(events)}


def light(v):
    return {"light": v, "events": []}


def case(name, doc, *steps):
    return {"name": name, "doc": doc, "steps": list(steps)}


def motors(pairs, crc=False):
    """The events of motors set to powers: in the original format power 0 is written as the
    original firmware wrote it (a run at 0, `motor M 0`), in CRC mode as a float."""
    return ["motor %d %d" % (m, p) if p or not crc else "float %d" % m for m, p in pairs]


CASES = [
    case("move_timed", "M runs each motor for ms, then floats it; nothing stops early",
         send(L("M", 0, 400, 0, 50, 1, -100), "D", motors([(0, 50), (1, -100)])),
         wait(200),
         wait(400, ["float 0", "float 1"]),
         send(L("I"), "D")),
    case("move_timed_zero_power", "power 0 is written as the original firmware wrote it (a run at "
         "0), and the motor counts as stopped; a query about a running motor gets no reply in the "
         "original format",
         send(L("M", 1, 300, 2, 0, 3, 1), "D", ["motor 2 0", "motor 3 1"]),
         send(L("Y", None, 2), "D"),
         send(L("Y", None, 3), ""),
         wait(500, ["float 3"])),
    case("crc_mode_zero_power", "in CRC mode power 0 is a float and a running motor's query is N",
         send(with_crc("H 1") + "\r", "D"),
         send(L("W", 0, 60000, crc=True), "D"),   # past CRC mode's 250 ms watchdog
         send(L("M", 1, 300, 2, 0, 3, 1, crc=True), "D", ["float 2", "motor 3 1"]),
         send(L("Y", None, 2, crc=True), "D"),
         send(L("Y", None, 3, crc=True), "N"),
         send(L("I", crc=True), "N"),
         wait(500, ["float 3"]),
         send(L("I", crc=True), "D")),
    case("move_timed_zero_ms", "M with 0 ms starts and floats the motor at once",
         send(L("M", 2, 0, 4, 100), "D", ["motor 4 100", "float 4"])),
    case("power_rounding", "power*2.55 rounds both ways and decodes back to whole percent",
         send(L("V", 0, 0, 1, 1, -1, 2, 33, 3, -99, 4, 100, 5, -100), "D",
              motors([(0, 1), (1, -1), (2, 33), (3, -99), (4, 100), (5, -100)])),
         send(L("S", 1), "D", ["stopall"])),
    case("replace_power", "a new command for a running motor changes its power without a stop",
         send(L("V", 0, 0, 60), "D", ["motor 0 60"]),
         send(L("V", 1, 0, -30), "D", ["motor 0 -30"]),
         send(L("M", 2, 300, 0, 20), "D", ["motor 0 20"]),
         wait(500, ["float 0"])),
    case("move_rotary", "R stops all when the mean of |counts| of drive motors 0..3 reaches units",
         send(L("R", 0, 100, 0, 50, 1, -50, 2, 50, 3, -50), "D",
              motors([(0, 50), (1, -50), (2, 50), (3, -50)])),
         enc([100, -100, 100, -99, 0]),
         enc([0, 0, 0, 0, 500]),
         send(L("I"), ""),
         enc([0, 0, 0, -1, 0], ["stopall"]),
         send(L("I"), "D")),
    case("move_rotary_big_counts", "counts beyond one poll's 127 arrive over several polls",
         send(L("R", 3, 300, 0, 100, 1, 100, 2, 100, 3, 100), "D",
              motors([(0, 100), (1, 100), (2, 100), (3, 100)])),
         enc([299, 299, 299, 299, 0]),
         enc([1, 1, 1, 1, 0], ["stopall"])),
    case("move_rotary_zero", "R with 0 units stops all at the first look",
         send(L("R", 4, 0, 0, 50), "D", ["motor 0 50", "stopall"])),
    case("rotary_with_grabber", "R's stop-all stops the grabber's M too (one byte, all at once)",
         send(L("M", 0, 5000, 4, 100), "D", ["motor 4 100"]),
         send(L("R", 1, 50, 0, 40, 1, 40, 2, 40, 3, 40), "D",
              motors([(0, 40), (1, 40), (2, 40), (3, 40)])),
         enc([50, 50, 50, 50, 0], ["stopall"]),
         send(L("Y", None, 4), "D")),
    case("move_forever_watchdog", "V runs until the watchdog (1500 ms in the original format) has "
         "accepted no line for its time",
         send(L("V", 0, 0, 50, 1, 50), "D", motors([(0, 50), (1, 50)])),
         wait(1000),
         send(L("V", 1, 0, 40, 1, 40), "D", motors([(0, 40), (1, 40)])),
         wait(1200),
         wait(500, ["stopall"]),
         send(L("I"), "D")),
    case("watchdog_fed_by_accepted_lines_not_duplicates",
         "every line that passes its checks feeds the watchdog, queries too (the original PC "
         "resends I while it waits for a move's end); duplicates and refused lines do not",
         send(L("V", 5, 2, 70), "D", ["motor 2 70"]),
         wait(1000),
         send(L("I"), ""),
         wait(1000),
         send(L("Y", None, 2), ""),
         wait(1000),
         send(L("V", 5, 2, 70), "D"),
         send("V 6 99 2 70\r", "C"),
         wait(300),
         wait(400, ["stopall"])),
    case("watchdog_set", "W sets the watchdog time until the next H or reset",
         send(L("W", 0, 3000), "D"),
         send(L("V", 1, 3, -80), "D", ["motor 3 -80"]),
         wait(2700),
         wait(500, ["stopall"]),
         send(L("W", 2, 200), "D"),
         send(L("V", 3, 3, -80), "D", ["motor 3 -80"]),
         wait(300, ["stopall"]),
         send("H\r", "D"),
         send(L("V", 4, 3, -80), "D", ["motor 3 -80"]),
         wait(1300),
         wait(400, ["stopall"])),
    case("watchdog_watches_every_motion", "M, R and jobs end by themselves when all goes well, and "
         "are stopped by the watchdog when nothing arrives for its time",
         send(L("M", 0, 1000, 1, 30), "D", ["motor 1 30"]),
         wait(1200, ["float 1"]),
         send(L("M", 1, 5000, 4, 100), "D", ["motor 4 100"]),
         wait(1300),
         wait(400, ["stopall"]),
         send(L("J", 2, 0, 5000, 4, 100), "D", ["motor 4 100"]),
         wait(1300),
         wait(400, ["stopall"]),
         send(L("I"), "D")),
    case("rotary_stalls", "an R whose encoder counts stop moving (a dead encoder board, wheels "
         "that cannot turn) stops all after 500 ms without progress, as does a rotary job",
         send(L("R", 0, 1000, 0, 50, 1, 50, 2, 50, 3, 50), "D",
              motors([(0, 50), (1, 50), (2, 50), (3, 50)])),
         enc([100, 100, 100, 100, 0]),
         wait(350),
         enc([10, 10, 10, 10, 0]),
         wait(380),
         wait(250, ["stopall"]),
         send(L("J", 1, 1, 1000, 0, 50), "D", ["motor 0 50"]),
         wait(400),
         wait(250, ["stopall"]),
         send(L("I"), "D")),
    case("stop", "S stops every motor with the stop-all byte",
         send(L("V", 0, 0, 50, 4, -50), "D", ["motor 0 50", "motor 4 -50"]),
         send(L("M", 1, 5000, 5, 10), "D", ["motor 5 10"]),
         send(L("S", 2), "D", ["stopall"]),
         send(L("I"), "D"),
         send(L("S", 3), "D", ["stopall"])),
    case("idle_queries", "I: all stopped; Y motor: that motor stopped; no reply while not (the "
         "original format)",
         send(L("I"), "D"),
         send(L("M", 7, 2000, 2, 25), "D", ["motor 2 25"]),
         send(L("I"), ""),
         send(L("Y", None, 2), ""),
         send(L("Y", None, 3), "D"),
         send(L("S", 8), "D", ["stopall"]),
         send(L("Y", None, 2), "D")),
    case("duplicate_seq", "a resent line (same seq as the last accepted) is acked, not executed",
         send(L("M", 3, 200, 0, 50), "D", ["motor 0 50"]),
         send(L("M", 3, 200, 0, 50), "D"),
         send(L("V", 3, 1, 90), "D"),
         wait(400, ["float 0"]),
         send(L("H"), "D"),
         send(L("M", 3, 200, 0, 50), "D", ["motor 0 50"]),
         wait(400, ["float 0"])),
    case("seq_wrap", "seq counts 0..9 and wraps; any seq other than the last one is new",
         send(L("V", 8, 0, 10), "D", ["motor 0 10"]),
         send(L("V", 9, 0, 20), "D", ["motor 0 20"]),
         send(L("V", 0, 0, 30), "D", ["motor 0 30"]),
         send(L("V", 5, 0, 40), "D", ["motor 0 40"]),
         send(L("S", 6), "D", ["stopall"])),
    case("checksum_mismatch", "a wrong checksum is answered C and nothing runs",
         send("M 0 999 100 0 50\r", "C"),
         send("V 0 49 0 50\r", "C"),
         send("T 0 8 7\r", "C"),
         send(L("I"), "D")),
    case("stop_whatever_follows", "in the original format an S line stops whatever its arguments "
         "(the original firmware did); in CRC mode it is checked like any line",
         send(L("V", 0, 0, 50), "D", ["motor 0 50"]),
         send("S 12 0\r", "D", ["stopall"]),
         send(L("V", 1, 0, 50), "D", ["motor 0 50"]),
         send("S 0 1\r", "D", ["stopall"]),
         send("S\r", "D", ["stopall"]),
         send("S x y z\r", "D", ["stopall"]),
         send(L("V", 1, 0, 50), "D"),
         send(L("S", 2), "D", ["stopall"]),
         send(with_crc("H 1") + "\r", "D"),
         send(with_crc("S 12 0") + "\r", "O"),
         send(with_crc("S 0") + "\r", "K"),
         send(L("S", 3, crc=True), "D", ["stopall"])),
    case("checksum_blind_spots", "what the legacy sum cannot see: a sign flip, a changed letter, a "
         "seq turned into the last one (acked as a duplicate and dropped)",
         send(body("V", 1, 0, 50, 1, 50).replace("0 50", "0 -50") + "\r", "D",
              ["motor 0 -50", "motor 1 50"]),
         send(body("R", 2, 100, 0, 50).replace("R", "M") + "\r", "D", ["motor 0 50"]),
         send(body("V", 3, 0, 10).replace("V 3", "V 2") + "\r", "D"),
         send(L("S", 3), "D", ["stopall"])),
    case("unknown_command", "anything that is not a command letter is U",
         send("Q 1 2\r", "U"),
         send("MM 0 50 0 50\r", "U"),
         send("m 0 50 0 50\r", "U"),
         send("5\r", "U"),
         send("*12\r", "U"),
         send("\x00\xff\r", "U")),
    case("bad_token", "a parameter that is not a decimal integer is B",
         send("M 0 60 1O 0 50\r", "B"),
         send("V 0 50 0 5x0\r", "B"),
         send("Y +1\r", "B"),
         send("V 0 50 0 --50\r", "B"),
         send("V 0 50 0 -\r", "B"),
         send("A 1.5\r", "B"),
         send("I *1\r", "B"),
         send("I *G1\r", "B"),
         send("I *123\r", "B"),
         send(L("I"), "D")),
    case("wrong_count", "the wrong number of parameters is K",
         send("M 0 50 0 50\r", "K"),
         send("V 0 0\r", "K"),
         send("V 0 50 0\r", "K"),
         send("I 1\r", "K"),
         send("Y\r", "K"),
         send("Y 1 2\r", "K"),
         send("H 1 0\r", "K"),
         send("A\r", "K"),
         send("T 1 2\r", "K"),
         send("T\r", "K"),
         send("J 0 1 1\r", "K"),
         send(L("V", 0, 0, 1, 1, 1, 2, 1, 3, 1, 4, 1, 5, 1, 0, 1), "K"),
         send("V 0 0 " + " ".join(["0"] * 20) + "\r", "K"),
         send(L("I"), "D")),
    case("out_of_range", "a value outside its range is O and nothing runs",
         send("Y 6\r", "O"),
         send("Y -1\r", "O"),
         send(L("V", 0, 0, 101), "O"),
         send(L("V", 0, 0, -101), "O"),
         send(L("V", 0, 6, 50), "O"),
         send(L("V", 0, 0, 50, 7, 50), "O"),
         send(L("M", 10, 100, 0, 50), "O"),
         send(L("M", 0, 60001, 0, 50), "O"),
         send(L("R", 0, 60001, 0, 50), "O"),
         send("A 256\r", "O"),
         send("T 256\r", "O"),
         send(L("T", 1, 300), "O"),
         send(L("W", 0, 5), "O"),
         send(L("W", 0, 60001), "O"),
         send(L("J", 0, 2, 100, 0, 50), "O"),
         send(L("P", 0, 70000), "O"),
         send("H 2\r", "O"),
         send("Y 1234567890\r", "O"),
         send(L("I"), "D")),
    case("line_too_long", "a line over 80 characters is L, once, and the next line is fine",
         send("V 0 50 0 50" + " " * 60 + "0 0 0 0 0 0 0 0 0 0\r", "L"),
         send("I" + "x" * 200 + "\r", "L"),
         send("I" + " " * 79 + "\r", "D"),
         send(L("I"), "D")),
    case("line_endings", "\\r, \\n and \\r\\n all end a line; blank lines get no reply",
         send("I\r", "D"),
         send("I\n", "D"),
         send("I\r\n", "D"),
         send("\r", ""),
         send("\n\n\r\n", ""),
         send("   \r", ""),
         send("I\rY 0\nI\r\n", "DDD"),
         send("  I  \r", "D"),
         send(L("M", 0, 200, 0, 50, end="\n") + L("M", 1, 200, 1, 50, end="\r\n"), "DD",
              ["motor 0 50", "motor 1 50"]),
         wait(400, ["float 0", "float 1"])),
    case("light_sensor", "A threshold: D when the reading is above the threshold, else N",
         light(200),
         send("A 100\r", "D"),
         send("A 199\r", "D"),
         send("A 200\r", "N"),
         send("A 255\r", "N"),
         light(0),
         send("A 0\r", "N")),
    case("transfer", "T writes one byte to the receiver board at address 69, with or without seq",
         send("T 7\r", "D", ["i2c 69 07"]),
         send(L("T", 3, 200), "D", ["i2c 69 c8"]),
         send(L("T", 3, 200), "D"),
         send("T 0\r", "D", ["i2c 69 00"]),
         send("T 0\r", "D", ["i2c 69 00"])),
    case("handshake", "H forgets the last seq so a restarted PC can begin anywhere",
         send(L("V", 0, 1, 20), "D", ["motor 1 20"]),
         send(L("V", 0, 1, 20), "D"),
         send("H\r", "D"),
         send(L("V", 0, 1, 20), "D", ["motor 1 20"]),
         send("H 0\r", "D"),
         send(L("S", 0), "D", ["stopall"])),
    case("jobs_run_in_order", "J/P jobs run one after another; the handover keeps motors turning",
         send(L("J", 0, 0, 300, 0, 50, 1, 50), "D", motors([(0, 50), (1, 50)])),
         send(L("J", 1, 1, 100, 0, -50, 1, -50, 2, -50, 3, -50), "D"),
         send(L("P", 2, 300), "D"),
         send(L("J", 3, 0, 400, 4, 100), "D"),
         send(L("I"), ""),
         wait(450, motors([(0, -50), (1, -50), (2, -50), (3, -50)])),
         enc([100, 100, 100, 100, 0], ["float 0", "float 1", "float 2", "float 3"]),
         send(L("I"), ""),
         wait(500, ["motor 4 100"]),
         wait(500, ["float 4"]),
         send(L("I"), "D")),
    case("jobs_last_rotary_stops_all", "the last job, when rotary, ends with stop-all like R",
         send(L("J", 0, 1, 50, 0, 30, 1, 30, 2, 30, 3, 30), "D",
              motors([(0, 30), (1, 30), (2, 30), (3, 30)])),
         enc([50, 50, 50, 50, 0], ["stopall"]),
         send(L("I"), "D")),
    case("jobs_full", "the buffer takes 20 jobs, the running one included; the 21st is X and keeps its seq",
         *([send(L("J", 0, 0, 60000, 0, 10), "D", ["motor 0 10"])] +
           [send(L("J", i % 10, 0, 60000, 0, 10 + i), "D") for i in range(1, 20)] +
           [send(L("J", 0, 0, 60000, 0, 99), "X"),
            send(L("J", 0, 0, 60000, 0, 99), "X"),
            send(L("F", 1), "D"),
            send(L("J", 0, 0, 60000, 0, 99), "D"),
            send(L("I"), ""),
            send(L("S", 3), "D", ["stopall"]),
            send(L("I"), "D")])),
    case("jobs_flush", "F drops the queued jobs; the running one finishes",
         send(L("J", 0, 0, 300, 2, 40), "D", ["motor 2 40"]),
         send(L("J", 1, 0, 300, 3, 40), "D"),
         send(L("F", 2), "D"),
         wait(500, ["float 2"]),
         send(L("I"), "D")),
    case("jobs_stop", "S stops the running job and drops the queue",
         send(L("J", 0, 0, 5000, 2, 40), "D", ["motor 2 40"]),
         send(L("J", 1, 0, 300, 3, 40), "D"),
         send(L("S", 2), "D", ["stopall"]),
         wait(300),
         send(L("I"), "D")),
    case("jobs_taken_over", "a direct command may take a job's motors; the job then ends",
         send(L("J", 0, 1, 1000, 0, 40), "D", ["motor 0 40"]),
         send(L("J", 1, 0, 300, 1, 40), "D"),
         send(L("M", 2, 200, 0, 60), "D", ["motor 0 60", "motor 1 40"]),
         wait(450, ["float 0", "float 1"])),
    case("crc_mode", "H 1 turns CRC mode on: every line, H included, needs a valid *HH token",
         send("H 1\r", "D"),
         send(L("I"), "C"),
         send(L("I", crc=True), "D"),
         send(L("W", 9, 60000, crc=True), "D"),   # refused lines do not feed the 250 ms watchdog
         send(L("M", 0, 300, 0, 50, crc=True), "D", ["motor 0 50"]),
         send(L("M", 0, 300, 0, 50, crc=True), "D"),
         send(L("Y", None, 0, crc=True), "N"),
         send(L("S", 1), "C"),
         send(L("S", 1, crc=True), "D", ["stopall"]),
         send(L("I", crc=True).lower().replace("i", "I"), "D"),
         send("H\r", "C"),
         send(with_crc("H") + "\r", "D"),
         send(L("I"), "D")),
    case("crc_catches_what_the_sum_misses", "in CRC mode the corruptions of checksum_blind_spots are C",
         send("H 1\r", "D"),
         send(L("W", 0, 60000, crc=True), "D"),   # refused lines do not feed the 250 ms watchdog
         send(L("V", 3, 0, 50, 1, 50, crc=True), "D", ["motor 0 50", "motor 1 50"]),
         # sign flip: the checksum still matches, the CRC does not
         send(with_crc(body("V", 4, 0, 50, 1, 50)).replace("0 50", "0 -50") + "\r", "C"),
         # changed letter
         send(with_crc(body("R", 4, 100, 0, 50)).replace("R", "M") + "\r", "C"),
         # seq turned into the last one: a duplicate to the sum, a corruption to the CRC
         send(with_crc(body("V", 4, 0, 60, 1, 40)).replace("V 4", "V 3") + "\r", "C"),
         # swapped values (same sum)
         send(with_crc(body("V", 4, 0, 60, 1, 40)).replace("0 60 1 40", "0 40 1 60") + "\r", "C"),
         # one bit changed in the CRC token itself
         send("%s *%02X\r" % (body("V", 4, 0, 60, 1, 40), crc8(body("V", 4, 0, 60, 1, 40).encode()) ^ 1),
              "C"),
         send(L("V", 4, 0, 60, 1, 40, crc=True), "D", ["motor 0 60", "motor 1 40"]),
         send(L("S", 5, crc=True), "D", ["stopall"])),
    case("crc_optional_in_legacy_mode", "without H 1 a CRC token is optional but checked when there",
         send(L("V", 0, 0, 50, crc=True), "D", ["motor 0 50"]),
         send(with_crc(body("V", 1, 0, 50)).replace("0 50", "0 -50") + "\r", "C"),
         send(L("V", 1, 0, 20), "D", ["motor 0 20"]),
         send(L("S", 2, crc=True), "D", ["stopall"])),
    case("crc_handshake_any_mode", "H with a valid CRC token works in both modes; a bad CRC is C",
         send(with_crc("H 1") + "\r", "D"),
         send("H 1 *%02X\r" % (crc8(b"H 1") ^ 0x80), "C"),
         send(with_crc("H 1") + "\r", "D"),
         send(L("I"), "C"),
         send(with_crc("H 0") + "\r", "D"),
         send(L("I"), "D"),
         send(with_crc("H 0") + "\r", "D"),
         send("H 1 *%02X\r" % (crc8(b"H 1") ^ 0x01), "C"),
         send(L("I"), "D")),
    case("crc_mode_bare_handshake_refused", "in CRC mode an H without its token is C: CRC mode and "
         "the last seq stay",
         send(with_crc("H 1") + "\r", "D"),
         send(L("W", 9, 60000, crc=True), "D"),   # these steps take longer than 500 ms at real time
         send(L("V", 2, 0, 30, crc=True), "D", ["motor 0 30"]),
         send("H\r", "C"),
         send("H 0\r", "C"),
         send("H 1\r", "C"),
         send("  H \r", "C"),
         send(L("V", 2, 0, 30, crc=True), "D"),
         send(L("I"), "C"),
         send(L("S", 3, crc=True), "D", ["stopall"])),
    case("crc_probe_bit_flips", "in CRC mode no single-bit corruption of the probe I\\r changes "
         "anything: a changed letter is a token-less line (C), a tab a blank line (no reply), and a "
         "changed terminator joins the probe to the next line, whose CRC then fails (C)",
         send(with_crc("H 1") + "\r", "D"),
         send(L("W", 9, 60000, crc=True), "D"),   # these steps take longer than 500 ms at real time
         send(L("V", 4, 1, 25, crc=True), "D", ["motor 1 25"]),
         *[send(chr(0x49 ^ (1 << b)) + "\r", "" if 0x49 ^ (1 << b) == 0x09 else "C") for b in range(8)],
         *[send("I" + chr(0x0D ^ (1 << b)) + "I\r", "C") for b in range(8)],
         *[send("I" + chr(0x0D ^ (1 << b)) + L("V", 5, 1, 35, crc=True), "C") for b in range(8)],
         send(L("V", 4, 1, 25, crc=True), "D"),
         send(L("I"), "C"),
         send(L("V", 5, 1, 35, crc=True), "D", ["motor 1 35"]),
         send(L("S", 6, crc=True), "D", ["stopall"])),
    case("crc_before_everything", "in CRC mode a line without its token is C, whatever else is wrong",
         send("H 1\r", "D"),
         send("Q\r", "C"),
         send("Y 9\r", "C"),
         send("M 0 0\r", "C"),
         send(with_crc("Q") + "\r", "U"),
         send(with_crc("Y 9") + "\r", "O"),
         send(with_crc("Y x") + "\r", "B"),
         send(with_crc("Y") + "\r", "K")),
]


def main():
    out = {
        "doc": "Shared vectors of the Venus serial protocol (see README.md). Each case starts on a "
               "freshly reset board (boot events already seen, CRC mode off, watchdog 1500 ms). "
               "Steps: send (raw bytes, terminators included) -> reply (the bytes answered, in "
               "order) and events (motor-board events of SIDE_CHANNEL.md, without timestamps, in "
               "order; send strings are bytes, one latin-1 code point each); wait_ms (let board time pass); enc (an `enc` side-channel line, then "
               "20 ms); light (a `light` side-channel line). events lists every event the step "
               "causes, so an empty list means nothing happened.",
        "generator": "schemas/protocol/make_vectors.py",
        "cases": CASES,
    }
    names = [c["name"] for c in CASES]
    assert len(names) == len(set(names)), "duplicate case names"
    with open(os.path.join(HERE, "vectors.json"), "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
