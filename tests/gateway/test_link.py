"""The link state machine with synthetic time and a few-line fake board: no ports, no threads."""
from __future__ import annotations

import statistics
import sys
from pathlib import Path

from hypothesis import given, settings, strategies as st

from services.arduino_gateway.link import Link, Request

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fakeboard import FakeBoard  # noqa: E402


class Wire:
    """Link <-> fake board with a clock; `lose` decides which written lines vanish."""

    def __init__(self, link: Link, board: FakeBoard, lose=lambda n, data: False, lose_reply=lambda n: False):
        self.link, self.board, self.now = link, board, 0.0
        self.lose, self.lose_reply = lose, lose_reply
        self.written: list[bytes] = []
        self.inflight_max = 0

    def run(self, until: float, dt: float = 0.0005) -> None:
        end = self.now + until
        while self.now < end:
            out = self.link.poll(self.now)
            if out:
                n = len(self.written)
                self.written.append(out)
                if not self.lose(n, out):
                    reply = self.board.feed(out)
                    if reply and not self.lose_reply(n):
                        self.link.feed(reply, self.now + 0.0002)
            self.now += dt

    def up(self) -> None:
        self.link.opened(self.now)
        self.run(0.05)
        assert self.link.up


def test_handshake_switches_crc_on_with_venus_firmware():
    w = Wire(Link(firmware="auto"), FakeBoard())
    w.up()
    # the handshake carries its CRC token (valid in both modes); the bare probe is refused with C
    assert w.written[0] == b"H 1 *EE\r" and w.written[1] == b"I\r"
    assert w.link.detected == "venus" and w.link.codec.crc and w.board.crc


def test_a_restarted_gateway_handshakes_a_board_left_in_crc_mode():
    for firmware in ("venus", "auto", "original"):
        board = FakeBoard()
        board.crc, board.last_seq = True, 7  # a previous gateway's H 1; the board did not reset
        w = Wire(Link(firmware=firmware), board)
        w.up()
        assert w.link.detected == ("original" if firmware == "original" else "venus"), firmware
        assert board.crc == (firmware != "original") and board.last_seq is None
        if firmware == "original":  # the bare H is refused: the same handshake with its token
            assert w.written[:2] == [b"H\r", b"H *FF\r"]
        done = []
        w.link.submit(Request("V", (0, 30), on_done=done.append))
        w.run(0.05)
        assert done == ["done"] and board.executed[-1].startswith(b"V 1 30")


def test_auto_falls_back_to_the_original_format():
    w = Wire(Link(firmware="auto"), FakeBoard(original=True))
    w.up()
    assert w.link.detected == "original" and not w.link.codec.crc
    done = []
    for i in range(5):
        w.link.submit(Request("V", (0, 10 + i), on_done=done.append))
    w.run(0.2)
    # the ten D's of each ack are let pass: every command ran once, in order, none taken for another
    assert done == ["done"] * 5
    assert w.board.executed == [b"V %d %d 0 %d" % (i + 1, 10 + i, 10 + i) for i in range(5)]


def test_one_line_in_flight_and_seq_wraps_0_to_9():
    w = Wire(Link(firmware="venus", confirm="never"), FakeBoard())
    w.up()
    for i in range(25):
        w.link.submit(Request("V", (1, i + 1)))
    sent = []
    orig = w.board.feed

    def feed(data):
        sent.append(data)
        assert w.link._inflight is not None  # a reply is only ever for the one line in flight
        return orig(data)

    w.board.feed = feed
    w.run(0.3)
    seqs = [int(s.split()[1]) for s in sent if s.startswith(b"V")]
    assert len(w.board.executed) == 25
    assert seqs == [(i + 1) % 10 for i in range(25)]


def test_ack_timeout_is_the_wire_time_plus_margin_and_the_same_line_is_resent():
    link = Link(firmware="venus", margin_s=0.01, confirm="never")
    w = Wire(link, FakeBoard(), lose=lambda n, data: data.startswith(b"V") and n < 5)
    w.up()
    link.submit(Request("V", (0, 50, 1, -50)))
    t0 = w.now
    w.run(0.2)
    copies = [d for d in w.written if d.startswith(b"V")]
    assert len(set(copies)) == 1 and len(copies) >= 2
    line = copies[0]
    expected = (len(line) + 1) * 10 / 115200 + 0.01
    assert link.stats.timeouts >= 1 and abs(link._timeout(link.codec.encode("V", (0, 50, 1, -50), 1)) - expected) < 1e-9
    assert len(w.board.executed) == 1 and w.now - t0 > expected


def test_lost_acks_never_run_a_command_twice():
    w = Wire(Link(firmware="venus", confirm="never"), FakeBoard(), lose_reply=lambda n: n > 1 and n % 3 != 2)
    w.up()
    done = []
    for i in range(10):
        w.link.submit(Request("V", (2, i + 1), on_done=done.append))
    w.run(2.0)
    assert done == ["done"] * 10 and len(w.board.executed) == 10


def test_retry_limit_fails_the_request_and_handshakes_again():
    link = Link(firmware="venus", retries=3, margin_s=0.005, silence_s=0.1)
    w = Wire(link, FakeBoard(), lose=lambda n, data: data.startswith(b"S"))
    w.up()
    done = []
    link.submit(Request("S", on_done=done.append))
    w.run(0.3)
    assert done == [None] and link.stats.failures == 1 and link.stats.handshakes == 2 and link.up
    assert link.stats.retries >= 3   # and not before silence_s of hearing nothing: more copies


def test_a_board_that_goes_quiet_for_less_than_the_silence_bound_loses_nothing():
    """A loaded host (the shipped-defaults bench at a load of 13-27 on two cores) left the board
    behind simavr without a byte for up to 0.6 s: 30 copies at the 20 ms margin. Its commands
    must wait for it, not fail and handshake again (3 of 10,000 lost so); a board silent for
    longer than silence_s is a dead link as before."""
    for silence_s, quiet_s, lost in ((2.0, 1.2, False), (0.3, 1.2, True)):
        link = Link(firmware="venus", retries=30, margin_s=0.02, silence_s=silence_s)
        w = Wire(link, FakeBoard())
        w.up()
        start = w.now
        w.lose = lambda n, data: w.now - start < quiet_s   # nothing reaches the board, nothing comes back
        done = []
        link.submit(Request("V", (0, 40), on_done=done.append))
        w.run(quiet_s + 0.2)
        assert link.stats.retries > 30
        if lost:
            assert done == [None] and link.stats.failures >= 1
        else:
            assert done == ["done"] and link.stats.failures == 0 and link.stats.handshakes == 1
            assert w.board.executed[-1].startswith(b"V 1 40")


def test_a_reset_board_is_found_by_the_probe_and_handshaken():
    link = Link(firmware="venus", probe_period_s=0.05)
    w = Wire(link, FakeBoard())
    w.up()
    gen = link.generation
    w.board.reset()
    w.run(0.2)
    assert link.stats.resets_detected == 1 and link.generation == gen + 1 and w.board.crc


def test_noisy_link_confirms_an_ack_with_a_duplicate():
    """A 'C' garbled into 'D' would lose a command: on a noisy link each ack is confirmed."""
    board = FakeBoard()
    fake_ack = {"done": False}
    orig = board.feed

    def feed(data):
        if data.startswith(b"V") and not fake_ack["done"]:
            fake_ack["done"] = True
            return b"D"  # as if the line arrived broken and its C became a D on the way back
        return orig(data)

    board.feed = feed
    link = Link(firmware="venus", confirm="noisy")
    w = Wire(link, board)
    w.up()
    link._mark_noisy(w.now)
    link.submit(Request("V", (0, 40)))
    w.run(0.2)
    assert len(board.executed) == 1 and link.stats.confirms == 1


@settings(max_examples=40, deadline=None)
@given(losses=st.lists(st.booleans(), min_size=40, max_size=40), reply_losses=st.lists(st.booleans(), min_size=40, max_size=40))
def test_any_pattern_of_lost_lines_and_replies_runs_each_command_once(losses, reply_losses):
    link = Link(firmware="venus", margin_s=0.002, retries=100, confirm="never")
    w = Wire(link, FakeBoard(), lose=lambda n, d: n > 1 and losses[n % 40],
             lose_reply=lambda n: n > 1 and reply_losses[(n * 7) % 40] and reply_losses[n % 40])
    w.up()
    done = []
    for i in range(8):
        link.submit(Request("V", (3, i + 1), on_done=done.append))
    w.run(3.0)
    assert done == ["done"] * 8
    assert [b.split()[-1] for b in w.board.executed] == [str(i + 1).encode() for i in range(8)]


def test_rtt_counts_the_acks_of_state_changing_lines_only():
    """The fake board answers at once; the Wire feeds each reply 0.2 ms after its write. A probe,
    or the reply after a timeout (it may be an older copy's), is no sample."""
    link = Link(firmware="venus", confirm="never", probe_period_s=0.001, keep_rtts=100)
    lost = []

    def lose(n, data):  # the first V's first copy
        if data.startswith(b"V") and not lost:
            lost.append(n)
            return True
        return False

    w = Wire(link, FakeBoard(), lose=lose)
    w.up()
    for i in range(5):
        link.submit(Request("V", (0, 10 + i)))
    w.run(0.3)
    assert link.stats.timeouts == 1 and len(link.stats.rtts) == 4
    assert link.stats.rtt_s == statistics.median(link.stats.rtts) and abs(link.stats.rtt_s - 0.0002) < 1e-9


def test_one_garbled_probe_reply_is_no_reset_two_are():
    """The reset probe's C garbled into D (1 % corruption, every 0.25 s for half an hour) made
    the shipped link handshake again for nothing; a D/N is now asked again before it counts."""
    link = Link(firmware="venus", probe_period_s=0.01, confirm="never")
    garble = {"on": False}

    class Garbling(FakeBoard):
        def feed(self, data: bytes) -> bytes:
            reply = super().feed(data)
            if data == b"I\r" and garble["on"]:
                garble["on"] = False  # the first probe's C arrives as a D
                return b"D"
            return reply

    w = Wire(link, Garbling())
    w.up()
    garble["on"] = True  # the next probe's C arrives as a D
    w.run(0.1)
    assert link.up and link.stats.reset_doubts == 1 and link.stats.resets_detected == 0
    assert link.stats.handshakes == 1
    w.board.reset()  # a real reset: every probe now answers D
    w.run(0.1)
    assert link.stats.resets_detected == 1 and link.stats.handshakes == 2 and link.up


def test_late_replies_in_one_read_neither_ack_nor_confirm_a_line():
    """Replies of the last line's copies that a relay (or a radio) held come in one read right
    after the next line went: the first D acked it, the second confirmed it before the confirming
    copy was even written, and the line never ran (1 of 1,500 in the host fault test at a load
    of 6). A confirmation now counts only after its copy went."""
    board = FakeBoard()
    link = Link(firmware="venus", confirm="noisy")
    w = Wire(link, board)
    w.up()
    link._mark_noisy(w.now)
    swallowed = {"n": 0}
    orig = board.feed

    def feed(data):
        if data.lstrip().startswith(b"V") and swallowed["n"] == 0:
            swallowed["n"] += 1
            return b"DD"  # the line was lost on the way; two late Ds arrive instead, together
        return orig(data)

    board.feed = feed
    link.submit(Request("V", (0, 40)))
    w.run(0.2)
    assert len(board.executed) == 1 and not link.busy
    assert link.stats.stray_bytes >= 1


def test_the_settle_grows_with_late_replies():
    """A line that took two copies, whose reply came 15 ms after the last one: a second late D
    18 ms after it, past the settle of a 5 ms margin, acked the next line unseen. The settle now
    covers replies as late as they have lately come."""
    board = FakeBoard()
    link = Link(firmware="venus", confirm="never", margin_s=0.005, probe_period_s=0)
    w = Wire(link, board)
    w.up()
    t = w.now
    link.submit(Request("V", (0, 40)))
    assert link.poll(t)  # copy 1: lost
    t += 0.02
    copy2 = link.poll(t)
    assert copy2  # the timeout: copy 2, which the board runs
    late_d = board.feed(copy2)
    assert late_d == b"D"
    link.feed(late_d, t + 0.015)  # its D, 15 ms later
    link.submit(Request("V", (0, 60)))
    assert link.poll(t + 0.016) is None  # still settling: a later reply may come
    link.feed(b"D", t + 0.018)  # and one does (a doubled copy's)
    w.now = t + 0.018
    w.run(0.1)
    assert [int(l.split()[-1]) for l in board.executed] == [40, 60] and not link.busy
