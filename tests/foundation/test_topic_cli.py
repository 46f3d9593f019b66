"""`venus topic list|echo|hz|pub` against a running publisher, each as its own process."""
from __future__ import annotations

import re
import subprocess
import threading
import time

import yaml

from schemas import codec, keys
from schemas import messages as m
from tests.conftest import PY
from venus import bus


def venus(router, *args, timeout=30):
    return subprocess.run([PY, "-m", "venus", "topic", *args, *router.argv()], capture_output=True, text=True,
                          timeout=timeout)


def start_demo(procs, router):
    demo = procs.python("-m", "venus", "demo", *router.argv())
    with bus.Node("waiter", router.options(), heartbeat=False) as node:
        assert node.latest(keys.WORLD).wait(15) is not None
    return demo


def test_list_shows_keys_types_and_live_publishers(procs, router):
    start_demo(procs, router)
    out = venus(router, "list", "-t", "--timeout", "1.5")
    assert out.returncode == 0, out.stderr
    # issue #11: the registry's expected publisher (vision) was shown; now the live one beside it
    assert re.search(rf"^{router.namespace}/world \[WorldState\]  live: demo/[\w.-]+  registry: vision$",
                     out.stdout, re.M), out.stdout
    assert re.search(r"alive: .*demo \(1\)", out.stdout)
    # a raw publisher (no node, no heartbeat) is seen, but nobody says it publishes
    with bus.Node("raw", router.options(), heartbeat=False, handle_signals=False) as node:
        raw = node.session.declare_publisher(keys.REFEREE.key(router.namespace))
        stop = threading.Event()

        def publish():
            while not stop.wait(0.05):
                raw.put(codec.encode(m.Referee(stamp_ns=time.time_ns())))

        threading.Thread(target=publish, daemon=True).start()
        try:
            out = venus(router, "list", "-t", "--timeout", "1.0")
        finally:
            stop.set()
    assert f"{router.namespace}/referee [Referee]  live: none that says so  registry: sim, referee" in out.stdout
    verbose = venus(router, "list", "-t", "-v", "--timeout", "0.5")
    assert f"{router.namespace}/team/*/robot/*/cmd [MotionCommand]" in verbose.stdout


def test_list_counts_heartbeats_heard_when_no_query_is_answered(router):
    """CI saw `live: none that says so` beside a running demo: on a loaded machine its answer to the
    heartbeat query came after the window while its periodic heartbeats arrived. An instance that
    only publishes heartbeats (a teammate's own code, no queryable) is shown live the same way."""
    with bus.Node("plain", router.options(), heartbeat=False, handle_signals=False) as node:
        world = keys.WORLD.key(router.namespace)
        beat = node.session.declare_publisher(keys.HEARTBEAT.key(router.namespace, team=node.team, service="plain",
                                                                 instance=node.instance))
        stop = threading.Event()

        def publish():
            while not stop.wait(0.1):
                beat.put(codec.encode(m.Heartbeat(stamp_ns=time.time_ns(), service="plain", instance=node.instance,
                                                  publishes=[world])))

        threading.Thread(target=publish, daemon=True).start()
        try:
            out = venus(router, "list", "-t", "--timeout", "1.0")
        finally:
            stop.set()
    assert re.search(rf"^{world} \[WorldState\]  live: plain/{node.instance}  registry: vision$", out.stdout, re.M), \
        out.stdout


def test_echo_once_prints_the_decoded_message_as_yaml(procs, router):
    start_demo(procs, router)
    out = venus(router, "echo", "world", "--once")
    assert out.returncode == 0, out.stderr
    body, sep, rest = out.stdout.partition("---")
    assert sep and rest.strip() == ""
    doc = yaml.safe_load(body)
    assert doc["camera_id"] == "demo" and len(doc["robots"]) == 4
    assert doc["ball"]["visible"] is True


def test_echo_field_and_a_full_key(procs, router):
    start_demo(procs, router)
    out = venus(router, "echo", f"{router.namespace}/world", "--once", "--field", "robots.2.team")
    assert out.stdout.split("---")[0].strip() == "blue"
    out = venus(router, "echo", "world", "--once", "--field", "ball.x")
    float(out.stdout.split("---")[0])


def test_echo_several_messages_separated(procs, router):
    start_demo(procs, router)
    proc = procs.python("-m", "venus", "topic", "echo", "world", "--field", "frame_seq", *router.argv(), text=True)
    seqs = []
    deadline = time.monotonic() + 15
    while len(seqs) < 6 and time.monotonic() < deadline:
        line = proc.stdout.readline().strip()
        if line and line != "---":
            seqs.append(int(line))
    assert len(seqs) == 6 and seqs == sorted(seqs) and len(set(seqs)) == 6


def test_hz_prints_the_rate_like_ros2(procs, router):
    start_demo(procs, router)
    out = venus(router, "hz", "world", "--duration", "3")
    assert out.returncode == 0, out.stderr
    rates = [float(x) for x in re.findall(r"average rate: ([0-9.]+)", out.stdout)]
    assert rates, out.stdout
    assert 20 < rates[-1] < 40  # the demo publishes at 30 Hz
    assert re.search(r"min: [0-9.]+s max: [0-9.]+s std dev: [0-9.]+s window: \d+", out.stdout)


def test_pub_sends_typed_messages_a_subscriber_decodes(procs, router):
    got = []
    with bus.Node("listener", router.options(), heartbeat=False) as node:
        node.subscribe(keys.ROBOT_CMD, lambda msg, key: got.append((key, msg)), robot="blue-pink")
        out = venus(router, "pub", "robot/blue-pink/cmd", "{stop: true, source: cli, priority: 100}", "--times", "3",
                    "--rate", "20")
        assert out.returncode == 0, out.stderr
        deadline = time.monotonic() + 5
        while len(got) < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
    assert len(got) == 3
    key, msg = got[0]
    assert key == keys.ROBOT_CMD.key(router.namespace, robot="blue-pink")
    assert isinstance(msg, m.MotionCommand) and msg.stop and msg.priority == 100 and msg.stamp_ns > 0


def test_pub_refuses_bad_values_and_unknown_keys(router):
    out = venus(router, "pub", "robot/blue-pink/cmd", "{speed: fast}", "--once")
    assert out.returncode == 2 and "speed" in out.stderr
    out = venus(router, "pub", "no/such/key", "{}", "--once")
    assert out.returncode == 2 and "not a concrete key" in out.stderr
    out = venus(router, "pub", "robot_cmd", "{}", "--once")  # a pattern, not one robot
    assert out.returncode == 2


def test_echo_once_gives_up_after_its_timeout(router):
    out = venus(router, "echo", "referee", "--once", "--timeout", "1")
    assert out.returncode == 1 and "no message" in out.stderr
