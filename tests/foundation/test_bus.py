"""The bus layer between real processes: a router, services and the test, on loopback."""
from __future__ import annotations

import json
import queue
import signal
import subprocess
import threading
import time

import msgpack
import msgspec
import pytest
import zenoh

from schemas import codec, keys
from schemas import messages as m
from tests.conftest import PY
from tests.foundation.samples import sample_of
from venus import bus

PARAMS = {"robot": "blue-pink", "camera": "cam1", "team": "lab", "service": "tester", "instance": "i1"}


class LineReader:
    """Reads a child's stdout lines on a thread, JSON-decoded."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.lines: queue.Queue = queue.Queue()
        threading.Thread(target=self._pump, args=(proc,), daemon=True).start()

    def _pump(self, proc):
        for raw in proc.stdout:
            try:
                self.lines.put(json.loads(raw))
            except ValueError:
                self.lines.put({"raw": raw.decode(errors="replace")})

    def next(self, timeout=5.0, where=lambda d: True):
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no matching line")
            item = self.lines.get(timeout=left)
            if where(item):
                return item


def start_echo(procs, router):
    proc = procs.python("-m", "tests.foundation.echo_node", *router.argv())
    reader = LineReader(proc)
    reader.next(timeout=15, where=lambda d: d.get("ready"))
    return proc, reader


def test_every_message_type_round_trips_between_processes(procs, router):
    proc, reader = start_echo(procs, router)
    with bus.Node("tester", router.options(), instance="i1", heartbeat=False) as node:
        for topic in keys.TOPICS:
            if topic is keys.HEARTBEAT:
                continue
            params = {p: PARAMS[p] for p in topic.params}
            pub = node.publisher(topic, **params)
            assert pub.wait_matched(10), topic.name
            msg = sample_of(topic.type)
            pub.put(msg)
            got = reader.next(where=lambda d: d.get("topic") == topic.name)
            assert got["key"] == topic.key(router.namespace, **params)
            assert got["msg"] == json.loads(json.dumps(msgspec.to_builtins(msg))), topic.name


def test_bad_payloads_are_dropped_counted_and_the_subscriber_goes_on(procs, router):
    proc, reader = start_echo(procs, router)
    bad_payloads = [b"", b"\xc1\xc1", b"not msgpack at all", msgpack.packb([1, 2]),
                    msgpack.packb({"stamp_ns": "x"}), codec.encode(m.WorldState())[:5],
                    msgpack.packb({}), msgpack.packb({"valid": True, "seq": 3})]  # issue #11: no stamp_ns
    with bus.Node("tester", router.options(), instance="i1", heartbeat=False) as node:
        beats = node.latest(keys.HEARTBEAT, service="testecho", instance="one")
        sent = 0
        for topic in keys.TOPICS:
            if topic is keys.HEARTBEAT:
                continue
            key = topic.key(router.namespace, **{p: PARAMS[p] for p in topic.params})
            raw = node.session.declare_publisher(key)
            deadline = time.monotonic() + 10
            while not raw.matching_status.matching and time.monotonic() < deadline:
                time.sleep(0.01)
            for payload in bad_payloads:
                raw.put(payload)
                sent += 1
            # a wrong-typed message: a camera frame where this key wants something else
            if topic.type is not m.CameraFrame:
                raw.put(msgpack.packb({"data": 12, "stamp_ns": [1]}))
                sent += 1
            raw.undeclare()
        # the subscriber still works after all that
        pub = node.publisher(keys.REFEREE)
        assert pub.wait_matched(5)
        pub.put(m.Referee(stamp_ns=1, score_blue=3))
        got = reader.next(where=lambda d: d.get("topic") == "referee")
        assert got["msg"]["score_blue"] == 3
        assert proc.poll() is None
        deadline = time.monotonic() + 5
        dropped = 0
        while time.monotonic() < deadline:
            hb = beats.wait(1.0)
            if hb is not None:
                dropped = hb.counters.get("dropped", 0)
                if dropped >= sent:
                    break
        assert dropped == sent
        assert hb.counters["referee.received"] >= 1
        for topic in keys.TOPICS:  # `{}` and the stamp-less partial payload: refused with a reason, on every key
            if topic is not keys.HEARTBEAT:
                assert hb.counters.get(f"{topic.name}.dropped.missing_field") == 2, topic.name


def test_freshness_turns_stale_when_the_publisher_stops(procs, router):
    demo = procs.python("-m", "venus", "demo", *router.argv())
    with bus.Node("tester", router.options(), instance="i1", heartbeat=False) as node:
        world = node.latest(keys.WORLD)
        assert world.wait(15) is not None
        deadline = time.monotonic() + 2
        while time.monotonic() < deadline:
            world.poll()
            time.sleep(0.01)
        assert world.fresh
        demo.send_signal(signal.SIGTERM)
        demo.wait(5)
        t0 = time.monotonic()
        while world.fresh:
            world.poll()
            time.sleep(0.005)
            assert time.monotonic() - t0 < 2.0
        assert world.age_s >= world.stale_after_s


def test_liveliness_token_vanishes_within_a_second_of_kill_9(procs, router):
    demo = procs.python("-m", "venus", "demo", *router.argv())
    events: queue.Queue = queue.Queue()
    with bus.Node("tester", router.options(), instance="i1", heartbeat=False) as node:
        def on_token(sample):
            events.put((str(sample.key_expr), sample.kind, time.monotonic()))
        sub = node.session.liveliness().declare_subscriber(keys.alive_pattern(router.namespace), on_token,
                                                           history=True)
        demo_key = keys.alive_key(router.namespace, "demo", f"{__import__('socket').gethostname().lower()}-{demo.pid}")
        deadline = time.monotonic() + 15
        while True:
            key, kind, _ = events.get(timeout=max(0.1, deadline - time.monotonic()))
            if key == demo_key and kind == zenoh.SampleKind.PUT:
                break
        demo.kill()
        killed = time.monotonic()
        while True:
            key, kind, when = events.get(timeout=2.0)
            if key == demo_key and kind == zenoh.SampleKind.DELETE:
                break
        assert when - killed < 1.0
        sub.undeclare()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("argv", [["-m", "tests.foundation.echo_node"], ["-m", "venus", "topic", "echo", "world"],
                                  ["-m", "venus", "demo"]], ids=["service", "echo", "publisher"])
def test_processes_with_open_sessions_exit_promptly_on_signals(procs, router, sig, argv):
    proc = procs.python(*argv, *router.argv())
    time.sleep(1.5)  # let it open its session and declare its subscriptions
    assert proc.poll() is None
    t0 = time.monotonic()
    proc.send_signal(sig)
    proc.wait(timeout=5)
    assert time.monotonic() - t0 < 3.0
    assert proc.returncode in (0, 130, -sig)


def test_a_slow_latest_reader_gets_the_newest_sample_not_a_backlog(procs, router):
    demo = procs.python("-m", "venus", "demo", "--rate", "200", *router.argv())
    with bus.Node("tester", router.options(), instance="i1", heartbeat=False) as node:
        world = node.latest(keys.WORLD)
        assert world.wait(15) is not None
        time.sleep(1.0)  # ~200 samples arrive meanwhile
        first = world.poll().frame_seq
        time.sleep(0.05)
        second = world.poll().frame_seq
        assert second - first >= 5  # a backlog would give first+1
        assert demo.poll() is None


def test_a_failing_callback_is_counted_and_the_subscription_goes_on(router):
    got = []

    def callback(msg, key):
        got.append(msg.score_blue)
        if msg.score_blue % 2:
            raise RuntimeError("a bug in the service")

    with bus.Node("tester", router.options(), instance="i1", heartbeat=False) as node:
        node.subscribe(keys.REFEREE, callback)
        with bus.Node("tester2", router.options(), instance="i2", heartbeat=False) as other:
            pub = other.publisher(keys.REFEREE)
            assert pub.wait_matched(10)
            for i in range(6):
                pub.put(m.Referee(score_blue=i))
            deadline = time.monotonic() + 5
            while len(got) < 6 and time.monotonic() < deadline:
                time.sleep(0.01)
        assert got == list(range(6))
        assert node.counters.get("referee.errors") == 3
        assert node.counters.get("referee.received") == 6


def test_session_options_build_loopback_configs_with_scouting_off():
    conf = bus.SessionOptions(mode="peer", connect=["tcp/127.0.0.1:1"]).zenoh_config()
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/127.0.0.1:0"]
    router_conf = bus.SessionOptions(mode="router").zenoh_config()
    assert json.loads(router_conf.get_json("listen/endpoints")) == [bus.DEFAULT_ROUTER]
    assert json.loads(router_conf.get_json("mode")) == "router"
    with pytest.raises(ValueError):
        bus.SessionOptions(mode="broker").zenoh_config()


def test_session_options_from_a_config_file_with_flags_on_top(tmp_path):
    path = tmp_path / "z.json5"
    path.write_text('{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:9"] }, scouting: { multicast: { enabled: true } } }')
    import argparse
    parser = argparse.ArgumentParser()
    bus.add_session_arguments(parser)
    args = parser.parse_args(["--config", str(path), "--mode", "peer", "--namespace", "lab/t1"])
    opts = bus.SessionOptions.from_args(args)
    conf = opts.zenoh_config()
    assert json.loads(conf.get_json("connect/endpoints")) == ["tcp/127.0.0.1:9"]
    assert json.loads(conf.get_json("mode")) == "peer"
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert opts.namespace == "lab/t1"
    assert bus.SessionOptions.from_args(parser.parse_args(opts.to_argv())) == opts


def test_a_session_that_logs_in_is_a_client_unless_told(tmp_path, caplog):
    """Issue #12 item 4: with the lab router and the default peer mode no data flowed; the
    default for a login is client (tests/foundation/test_lab_netns.py runs a tool so)."""
    import argparse
    parser = argparse.ArgumentParser()
    bus.add_session_arguments(parser)
    (tmp_path / "pw").write_text("yellow-secret\n")
    login = ["--user", "yellow", "--password-file", str(tmp_path / "pw")]
    assert bus.SessionOptions.from_args(parser.parse_args([])).mode == "peer"
    assert bus.SessionOptions.from_args(parser.parse_args(login)).mode == "client"
    told = bus.SessionOptions.from_args(parser.parse_args(["--mode", "peer", *login]))
    assert told.mode == "peer"
    with caplog.at_level("WARNING", logger="venus.bus"):
        assert json.loads(told.zenoh_config().get_json("mode")) == "peer"
    assert "should be a client" in caplog.text


def test_samples_carry_their_publishers_clock_and_liveliness_key(router):
    """Timestamping is on for every session and a Publisher attaches its node's liveliness key:
    a receiver (the gateway) judges ages by the first and watches the second."""
    got = queue.Queue()
    with bus.Node("sender", router.options(), instance="s1", heartbeat=False) as sender, \
            bus.Node("receiver", router.options(), instance="r1", heartbeat=False) as receiver:
        receiver.subscribe(keys.WORLD, lambda msg, key, info: got.put(info), with_info=True)
        alive = queue.Queue()
        receiver.watch_alive(lambda key, up: alive.put((key, up)))
        pub = sender.publisher(keys.WORLD)
        assert pub.wait_matched(10)
        before = time.time_ns()
        pub.put(m.WorldState(stamp_ns=before))
        info = got.get(timeout=10)
        after = time.time_ns()
        assert info.sender == sender.alive_key == keys.alive_key(router.namespace, "sender", "s1")
        assert before <= info.timestamp_ns <= after and info.source_id
        deadline = time.monotonic() + 10
        seen = set()
        while sender.alive_key not in seen and time.monotonic() < deadline:
            key, up = alive.get(timeout=10)
            if up:
                seen.add(key)
        sender.close()
        while True:
            key, up = alive.get(timeout=10)
            if key == sender.alive_key and not up:
                break
