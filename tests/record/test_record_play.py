"""`venus record`, `venus play` and `venus info` on a short simulated match, each a real process
over a real Zenoh router.

One match (the simulator, vision on its camera, and the topics nothing publishes yet, FieldMap,
StrategyStatus and MotionCommand, published here) is recorded by four recorders at once: one
stopped with Ctrl-C (SIGINT), one with SIGTERM, one killed with SIGKILL, one on a disk that
fills. The tests then read the files, and play the first into fresh namespaces at --rate 1
and 4 and compare what arrives with what was recorded.
"""
from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from mcap.reader import make_reader

from schemas import codec as wire
from schemas import keys
from schemas.messages import FieldMap, MotionCommand, StrategyStatus, now_ns
from tests.conftest import PY, Processes, free_port, wait_for, wait_port
from venus import bus
from venus.bag import codec
from venus.bag.reader import open_bag
from venus.bag.topics import COMMANDS

RECORD_S = 6.0
KILL_AT_S = 3.0
TERM_AT_S = 4.0


@dataclass
class Match:
    root: Path
    router_endpoint: str
    namespace: str
    procs: Processes
    files: dict[str, Path] = field(default_factory=dict)
    results: dict[str, subprocess.CompletedProcess] = field(default_factory=dict)
    killed_at_ns: int = 0
    main_span_s: float = 0.0  # from the main recorder's first flush to its SIGINT
    mount: Path | None = None

    def argv(self, namespace: str | None = None) -> list[str]:
        return bus.SessionOptions(mode="peer", connect=[self.router_endpoint],
                                  namespace=namespace or self.namespace).to_argv()

    def options(self, namespace: str | None = None) -> bus.SessionOptions:
        return bus.SessionOptions(mode="peer", connect=[self.router_endpoint], namespace=namespace or self.namespace)


def publish_extras(match: Match, stop: threading.Event) -> None:
    """What strategy and fieldmap will publish in a match, which no service publishes yet."""
    with bus.Node("match-extras", match.options(), heartbeat=False, handle_signals=False) as node:
        cmd = node.publisher(keys.ROBOT_CMD, robot="yellow-green")
        status = {r: node.publisher(keys.STRATEGY_STATUS, robot=r) for r in ("yellow-green", "blue-pink")}
        maps = {r: node.publisher(keys.FIELD_MAP, robot=r) for r in ("yellow-green", "blue-pink")}
        i = 0
        while not stop.wait(1 / 30):
            i += 1
            t = now_ns()
            cmd.put(MotionCommand(stamp_ns=t, source="test-strategy", seq=i, direction=0.1 * (i % 30), speed=0.2))
            if i % 3 == 0:
                for r, p in status.items():
                    p.put(StrategyStatus(stamp_ns=t, robot=r, state="ATTACK", potential=-0.01 * i, action="go",
                                         target_x=0.5, target_y=-0.2))
            if i % 15 == 0:
                for r, p in maps.items():
                    rows, cols = 12, 16
                    p.put(FieldMap(stamp_ns=t, robot=r, state="ATTACK", x0=-1.2, y0=-0.9, resolution=0.15,
                                   rows=rows, cols=cols, potential=[float((j * i) % 17) for j in range(rows * cols)],
                                   force_x=[0.1] * (rows * cols), force_y=[-0.2] * (rows * cols)))


def record(match: Match, name: str, *extra: str, namespace: str | None = None) -> subprocess.Popen:
    path = match.files.setdefault(name, match.root / f"{name}.mcap")
    return match.procs.python("-m", "venus", "record", "-o", str(path), *extra, *match.argv(namespace), text=True)


def finish(proc: subprocess.Popen, sig: int | None = None, timeout_s: float = 30.0) -> subprocess.CompletedProcess:
    if sig is not None:
        proc.send_signal(sig)
    out, err = proc.communicate(timeout=timeout_s)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.fixture(scope="module")
def match(tmp_path_factory):
    root = tmp_path_factory.mktemp("match")
    procs = Processes()
    port = free_port()
    ns = f"venus/rec{os.getpid()}x{port}"
    m = Match(root, f"tcp/127.0.0.1:{port}", ns, procs)
    stop = threading.Event()
    try:
        procs.python("-m", "services.router", "--listen", m.router_endpoint, "--namespace", ns,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wait_port(port)
        procs.python("-m", "services.sim", "--firmware", "none", "--start", "--link-dir", str(root / "links"),
                     *m.argv(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs.python("-m", "services.vision", "--source", "zenoh", *m.argv(),
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        extras = threading.Thread(target=publish_extras, args=(m, stop), daemon=True)
        extras.start()
        with bus.Node("match-waiter", m.options(), heartbeat=False, handle_signals=False) as node:
            world = node.latest(keys.WORLD)
            assert wait_for(lambda: world.poll(), timeout_s=60), "vision publishes no world"
        # a disk that fills: a 1.5 MB tmpfs (raw frames fill it within a second or two)
        m.mount = root / "small"
        m.mount.mkdir()
        subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1500k", "tmpfs", str(m.mount)], check=True)
        m.files["full"] = m.mount / "full.mcap"
        main = record(m, "main", "--all")
        termed = record(m, "termed", "world", "referee", "field_map")
        killed = record(m, "killed", "--all", "--chunk-s", "0.5")
        full = m.procs.python("-m", "venus", "record", "-o", str(m.files["full"]), "--all", "--chunk-size", "200000",
                              *m.argv(), text=True)
        # each recorder is recording once its file has its header (a loaded machine takes seconds
        # to start four Pythons); the timeline starts then
        for path in (m.files["main"], m.files["termed"], m.files["killed"], m.files["full"]):
            wait_for(lambda: path.exists() and path.stat().st_size > 0, timeout_s=60)
            if path == m.files["main"]:
                main_started = time.monotonic()
        t0 = time.monotonic()
        time.sleep(KILL_AT_S)  # the recording's length is the point here, not a wait for an event
        m.killed_at_ns = time.time_ns()
        m.results["killed"] = finish(killed, signal.SIGKILL)
        time.sleep(max(0.0, TERM_AT_S - (time.monotonic() - t0)))
        m.results["termed"] = finish(termed, signal.SIGTERM)
        m.results["full"] = finish(full, timeout_s=30)
        time.sleep(max(0.0, RECORD_S - (time.monotonic() - t0)))
        m.main_span_s = time.monotonic() - main_started
        m.results["main"] = finish(main, signal.SIGINT)
        stop.set()
        extras.join(5)
        # the live services end here, so that replay runs on a quieter machine
        procs.stop_all()
        procs.procs.clear()
        procs.python("-m", "services.router", "--listen", m.router_endpoint, "--namespace", ns,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wait_port(port)
        yield m
    finally:
        stop.set()
        procs.stop_all()
        if m.mount is not None and m.mount.is_mount():
            subprocess.run(["umount", str(m.mount)], check=False)


# --------------------------------------------------------------------------- the files


def mcap_messages(path: Path) -> list[tuple[str, int, int, bytes]]:
    """(key, log time, publish time, data) through mcap's own reader, independent of ours."""
    with open(path, "rb") as f:
        return [(c.topic, msg.log_time, msg.publish_time, msg.data)
                for _, c, msg in make_reader(f).iter_messages(log_time_order=True)]


def recorded_by_main_too(match: Match, got: list[tuple[str, int, bytes]]) -> bool:
    """Every (key, stamp, data) the main recorder was already subscribed for is in its file too
    (arrival times differ between recorders; each joined the bus at its own moment)."""
    main = mcap_messages(match.files["main"])
    content = {(k, p, d) for k, _, p, d in main}
    first: dict[str, int] = {}
    for k, _, p, _ in main:
        first.setdefault(k, p)
    def recorders_own(k: str) -> bool:
        # a recorder gets its own heartbeats even as it closes; and each one asks vision for its
        # calibration (vision_control) as it starts, when the others' subscriptions may not have
        # reached the router yet (CI saw the killed recorder's ask missing from the main file)
        if k == keys.VISION_CONTROL.key(match.namespace):
            return True
        params = keys.HEARTBEAT.match(match.namespace, k)
        return params is not None and params["service"] == "venus-record"

    missing = [(k, p, d) for k, p, d in got
               if p > first.get(k, 0) and (k, p, d) not in content and not recorders_own(k)]
    # Zenoh drops a sample rather than block its publisher when a subscriber's queue is full; on a
    # loaded machine that is a camera frame (the biggest sample on the bus) to one recorder and not the
    # other. Such a frame must still be one the camera sent: a whole CameraFrame.
    dropped = [(k, p, d) for k, p, d in missing if keys.CAMERA_FRAME.match(match.namespace, k) is not None]
    for _, _, d in dropped:
        codec.from_json(d, keys.CAMERA_FRAME.type)
    assert len(dropped) <= 0.05 * sum(1 for k, _, _ in got if keys.CAMERA_FRAME.match(match.namespace, k)), \
        f"{len(dropped)} camera frames in one file only"
    missing = [(k, p) for k, p, d in missing if keys.CAMERA_FRAME.match(match.namespace, k) is None]
    assert not missing, missing[:5]
    return True


def test_ctrl_c_writes_a_whole_file_of_the_match(match):
    r = match.results["main"]
    assert r.returncode == 0, r.stderr
    assert "0 dropped" in r.stderr and "wrote" in r.stderr
    bag = open_bag(match.files["main"])
    assert bag.complete and bag.compression == {"zstd"}
    by_topic = {}
    for c in bag.channels.values():
        by_topic.setdefault(c.topic.name, 0)
        by_topic[c.topic.name] += c.count
    for t in (keys.CAMERA_FRAME, keys.WORLD, keys.FEED, keys.TRUTH, keys.REFEREE, keys.HEARTBEAT, keys.SIM_BOARD,
              keys.ROBOT_CMD, keys.STRATEGY_STATUS, keys.FIELD_MAP, keys.VISION_CALIBRATION):
        assert by_topic.get(t.name, 0) > 0, (t.name, by_topic)
    # one channel per key, each with its type's schema, JSON, publish time = stamp_ns
    with open(match.files["main"], "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert len({c.topic for c in summary.channels.values()}) == len(summary.channels)
        for c in summary.channels.values():
            schema = summary.schemas[c.schema_id]
            topic = keys.resolve(match.namespace, c.topic)[0]
            assert c.message_encoding == "json" and schema.encoding == "jsonschema"
            assert json.loads(schema.data) == codec.viewer_schema(topic.type)
        n = 0
        last_log = 0
        for _, c, msg in reader.iter_messages(log_time_order=False):  # in file order
            topic = keys.resolve(match.namespace, c.topic)[0]
            decoded = codec.from_json(msg.data, topic.type)
            assert msg.publish_time == decoded.stamp_ns
            assert msg.log_time >= last_log  # arrival order is file order
            last_log = msg.log_time
            n += 1
        assert n == bag.message_count


def test_sigterm_writes_a_whole_file_too(match):
    r = match.results["termed"]
    assert r.returncode == 0, r.stderr
    bag = open_bag(match.files["termed"])
    assert bag.complete
    assert {c.topic.name for c in bag.channels.values()} == {"world", "referee", "field_map"}
    mine = mcap_messages(match.files["termed"])
    assert len(mine) > 50 and recorded_by_main_too(match, [(k, p, d) for k, _, p, d in mine])


def test_a_recorder_killed_outright_leaves_a_file_readable_to_its_last_chunk(match):
    assert match.results["killed"].returncode == -signal.SIGKILL
    path = match.files["killed"]
    with open(path, "rb") as f:  # mcap's own reader refuses it: no footer, no summary
        with pytest.raises(Exception):
            list(make_reader(f).iter_messages())
    bag = open_bag(path)
    assert not bag.complete and bag.chunk_count >= 2
    got = [(ch.channel.topic, m.publish_time, m.data) for ch, m in bag.messages()]
    assert len(got) == bag.message_count > 100
    assert recorded_by_main_too(match, got)
    # chunks closed every 0.5 s: about that much (and the writer's last tick) is lost, no more
    assert bag.end_ns >= match.killed_at_ns - 1_500_000_000, (match.killed_at_ns - bag.end_ns) / 1e9
    info = subprocess.run([PY, "-m", "venus", "info", str(path)], capture_output=True, text=True, timeout=30)
    assert info.returncode == 0 and "INCOMPLETE" in info.stdout


def test_a_full_disk_stops_the_recording_with_a_clear_error_and_a_readable_file(match):
    r = match.results["full"]
    assert r.returncode == 1
    assert "the disk is full" in r.stderr and "readable up to its last whole chunk" in r.stderr
    bag = open_bag(match.files["full"])
    assert bag.message_count > 0
    assert sum(1 for _ in bag.messages()) == bag.message_count


def test_clear_errors_for_an_existing_file_and_an_unknown_topic(match, tmp_path):
    existing = tmp_path / "there.mcap"
    existing.write_bytes(b"keep me")
    out = subprocess.run([PY, "-m", "venus", "record", "-o", str(existing), *match.argv()],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 1 and "exists" in out.stderr and "--overwrite" in out.stderr
    assert existing.read_bytes() == b"keep me"
    out = subprocess.run([PY, "-m", "venus", "record", "wrld", "-o", str(tmp_path / "x.mcap"), *match.argv()],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 2 and "unknown topic 'wrld'" in out.stderr and "did you mean world" in out.stderr
    assert not (tmp_path / "x.mcap").exists()
    out = subprocess.run([PY, "-m", "venus", "play", str(match.files["main"]), "--topics", "nothing", *match.argv()],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 2 and "unknown topic 'nothing'" in out.stderr
    out = subprocess.run([PY, "-m", "venus", "info", str(existing)], capture_output=True, text=True, timeout=30)
    assert out.returncode == 1 and "not an MCAP file" in out.stderr
    # --overwrite replaces it; in a namespace where nothing publishes the recorder says so, and records on
    out = subprocess.run([PY, "-m", "venus", "record", "-o", str(existing), "--overwrite", "--duration", "4",
                          *match.argv(f"{match.namespace}/nobody")], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "nothing from the bus after 3 s" in out.stderr
    assert open_bag(existing).complete


def test_info_figures_match_the_recording(match):
    path = match.files["main"]
    out = subprocess.run([PY, "-m", "venus", "info", "--json", str(path)], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stderr
    f = json.loads(out.stdout)
    msgs = mcap_messages(path)
    assert f["messages"] == len(msgs) and f["complete"] and f["namespace"] == match.namespace
    assert f["start_ns"] == min(m[1] for m in msgs) and f["end_ns"] == max(m[1] for m in msgs)
    assert f["duration_s"] == pytest.approx((f["end_ns"] - f["start_ns"]) / 1e9)
    assert match.main_span_s - 1.5 < f["duration_s"] < match.main_span_s + 0.5
    per_key: dict[str, list[int]] = {}
    for k, t, _, _ in msgs:
        per_key.setdefault(k, []).append(t)
    assert {t["key"] for t in f["topics"]} == set(per_key)
    for t in f["topics"]:
        times = per_key[t["key"]]
        assert t["count"] == len(times)
        topic = keys.resolve(match.namespace, t["key"])[0]
        assert t["type"] == topic.type.__name__ and t["topic"] == topic.name
        if len(times) > 1:
            assert t["rate_hz"] == pytest.approx((len(times) - 1) / ((times[-1] - times[0]) / 1e9), rel=1e-3)
    world = next(t for t in f["topics"] if t["topic"] == "world")
    assert 10 < world["rate_hz"] < 35  # vision at the camera's 30 Hz (18 Hz seen at load 18): in Hz, not per ms
    assert f["match"] is not None and f["match"]["phase"] == "play"
    text = subprocess.run([PY, "-m", "venus", "info", str(path)], capture_output=True, text=True, timeout=30).stdout
    assert f"Messages:          {len(msgs)}" in text and "complete" in text
    for t in f["topics"]:
        assert t["key"] in text and str(t["count"]) in text


# --------------------------------------------------------------------------- replay


class Receiver:
    """Everything under a namespace, in arrival order, from one subscriber (one callback sequence)."""

    def __init__(self, match: Match, namespace: str) -> None:
        self.got: list[tuple[str, float, bytes]] = []
        self.node = bus.Node("receiver", match.options(namespace), heartbeat=False, handle_signals=False)
        self.node.__enter__()
        self.sub = self.node.session.declare_subscriber(f"{namespace}/**", self._on)

    def _on(self, sample) -> None:
        self.got.append((str(sample.key_expr), time.monotonic(), sample.payload.to_bytes()))

    def close(self) -> None:
        self.sub.undeclare()
        self.node.close()


def play(match: Match, namespace: str, *extra: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([PY, "-m", "venus", "play", str(match.files["main"]), *extra,
                           *match.argv(namespace)], capture_output=True, text=True, timeout=timeout_s)


def expected(match: Match, namespace: str, commands: bool, skip: tuple = ()) -> list[tuple[str, int, bytes]]:
    """(key in the new namespace, log time, bus payload) of what a replay should publish."""
    out = []
    for key, log_time, _, data in mcap_messages(match.files["main"]):
        topic, _, params = keys.resolve(match.namespace, key)
        if (topic in COMMANDS and not commands) or topic in skip:
            continue
        out.append((topic.key(namespace, **params), log_time, codec.json_to_msgpack(data, topic.type)))
    return out


def compare(want, got, rate: float) -> dict:
    """Same messages, same order, and the gaps between arrivals those recorded / rate."""
    assert [(k, p) for k, _, p in got] == [(k, p) for k, _, p in want]
    errs = []
    for i in range(1, len(want)):
        recorded = (want[i][1] - want[i - 1][1]) / 1e9 / rate
        replayed = got[i][1] - got[i - 1][1]
        errs.append(abs(replayed - recorded) * 1e3)
    errs.sort()
    span_want = (want[-1][1] - want[0][1]) / 1e9 / rate
    span_got = got[-1][1] - got[0][1]
    return {"p50": statistics.median(errs), "p95": errs[int(len(errs) * 0.95)], "span_err": abs(span_got - span_want),
            "span": span_want}


@pytest.mark.parametrize("rate", [1.0, 4.0])
def test_play_into_a_fresh_namespace_gives_the_same_messages_in_order_on_time(match, rate):
    ns = f"{match.namespace}/replay{int(rate)}"
    receiver = Receiver(match, ns)
    try:
        out = play(match, ns, "--rate", f"{rate:g}", "--commands")
        assert out.returncode == 0, out.stderr
        want = expected(match, ns, commands=True)
        try:
            wait_for(lambda: len(receiver.got) >= len(want), timeout_s=10)
        except TimeoutError:
            raise AssertionError(f"{len(receiver.got)} of {len(want)} messages arrived; {out.stderr}") from None
    finally:
        receiver.close()
    got = receiver.got
    by_key = {}
    for k, _, p in got:
        by_key.setdefault(k, []).append(p)
    assert len(by_key) == len({k for k, _, _ in want})
    figures = compare(want, got, rate)
    # the machine is shared and loaded: tolerances well above what an idle one does (bench/record.py)
    assert figures["p50"] < 3.0, figures
    assert figures["p95"] < 20.0, figures
    assert figures["span_err"] < 0.05 * figures["span"] + 0.15, figures
    assert f"played {len(want)} messages" in out.stderr


def test_play_leaves_commands_out_unless_asked_and_replayed_frames_feed_vision(match, procs):
    """By default no robot_cmd reaches the new namespace; vision there sees the replayed frames
    (vision's own topics excluded from the replay) and `venus topic echo` reads the replay."""
    ns = f"{match.namespace}/vision"
    procs.python("-m", "services.vision", "--source", "zenoh", *match.argv(ns),
                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worlds = []
    with bus.Node("vision-watch", match.options(ns), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.WORLD, lambda msg, key: worlds.append(msg))
        cmds = []
        node.subscribe(keys.ROBOT_CMD, lambda msg, key: cmds.append(msg))
        alive = node.latest(keys.HEARTBEAT, service="vision")
        assert wait_for(lambda: alive.poll(), timeout_s=60), "vision did not start"
        echo = procs.python("-m", "venus", "topic", "echo", "referee", "--once", "--timeout", "30", *match.argv(ns),
                            text=True)
        time.sleep(0.5)  # echo's subscription joins the router; nothing to wait on from here
        out = play(match, ns, "--rate", "2", "--exclude-topics", "world", "feed", "vision_calibration")
        assert out.returncode == 0, out.stderr
        assert "not replayed: robot_cmd" in out.stderr
        frames = {wire.decode(p, keys.CAMERA_FRAME.type).stamp_ns for k, _, p in expected(match, ns, False)
                  if keys.resolve(ns, k)[0] is keys.CAMERA_FRAME}
        assert wait_for(lambda: len(worlds) >= 10, timeout_s=20)
    assert not cmds
    assert all(w.stamp_ns in frames for w in worlds)  # from the replayed frames, stamped with their capture
    e_out, _ = echo.communicate(timeout=30)
    assert echo.returncode == 0 and "match_time_s" in e_out
