"""The lab router config: credentials are required and the teams cannot see or spoof each other.

Reproduces issue #12 item 5 (another team's valid user received all of our robot's commands,
status and strategy messages, and could publish a heartbeat in our gateway's name) and checks
the whole matrix instead: every writer (the two teams, the camera PC, the operator) puts on
every key kind (each team's commands, status, strategy, field map, heartbeats; the shared keys;
the two control topics) while every user listens on every one, and what arrives must be
exactly what README and router-lab.json5 state. An unauthenticated session cannot join at all.
"""
from __future__ import annotations

import threading
import time

import pytest
import zenoh

from schemas import codec, keys
from tests.conftest import ROOT, free_port, wait_port
from tests.foundation.samples import sample_of
from venus import bus

CONFIG = ROOT / "compose" / "zenoh" / "router-lab.json5"
USERS = ("yellow", "blue", "camera", "operator")
NS = "venus/pitch0"
TEAMS = ("yellow", "blue")
SHARED_READ = (keys.WORLD, keys.FEED, keys.REFEREE, keys.CAMERA_FRAME, keys.VISION_CALIBRATION)


@pytest.fixture
def lab_router(procs, tmp_path):
    port = free_port()
    for name in USERS:
        (tmp_path / name).write_text(f"{name}-secret\n")
    (tmp_path / "wrong").write_text("guess\n")
    procs.python("-m", "services.router", "--config", str(CONFIG), "--listen", f"tcp/127.0.0.1:{port}")
    wait_port(port)
    return port, tmp_path


def opts(port, secrets, user, password=None):
    return bus.SessionOptions(mode="client", connect=[f"tcp/127.0.0.1:{port}"], namespace=NS,
                              user=user, password_file=str(secrets / (password or user)) if user else None)


def test_no_credentials_or_a_wrong_password_cannot_join(lab_router):
    port, secrets = lab_router
    with pytest.raises(SystemExit, match="cannot join the bus"):
        with bus.Node("intruder", opts(port, secrets, None), heartbeat=False):
            pass
    with pytest.raises(SystemExit, match="cannot join the bus"):
        with bus.Node("intruder", opts(port, secrets, "blue", "wrong"), heartbeat=False):
            pass


def key_table() -> dict[str, tuple[str, keys.Topic]]:
    """name -> (concrete key, topic): each team's keys, the camera's own, the shared ones."""
    table = {}
    for team, robot in (("yellow", "yellow-green"), ("blue", "blue-pink")):
        table[f"{team}.cmd"] = (keys.ROBOT_CMD.key(NS, robot=robot), keys.ROBOT_CMD)
        table[f"{team}.status"] = (keys.ROBOT_STATUS.key(NS, robot=robot), keys.ROBOT_STATUS)
        table[f"{team}.strategy"] = (keys.STRATEGY_STATUS.key(NS, robot=robot), keys.STRATEGY_STATUS)
        table[f"{team}.fieldmap"] = (keys.FIELD_MAP.key(NS, robot=robot), keys.FIELD_MAP)
        table[f"{team}.heartbeat"] = (keys.HEARTBEAT.key(NS, team=team, service="strategy", instance="s1"),
                                      keys.HEARTBEAT)
    # the gateway's heartbeat, in the camera PC's subtree: what blue spoofed in the issue
    table["camera.heartbeat"] = (keys.HEARTBEAT.key(NS, team="camera", service="arduino_gateway",
                                                    instance="yellow-green"), keys.HEARTBEAT)
    for t in SHARED_READ + (keys.VISION_CONTROL, keys.SIM_CONTROL, keys.TRUTH):
        table[t.name] = (t.key(NS, **{p: "cam0" for p in t.params}), t)
    return table


def may_write(user: str, name: str) -> bool:
    """What the README states, as a rule per user."""
    owner = name.split(".")[0]
    if user in TEAMS:
        return owner == user
    if user == "camera":
        return name.endswith(".status") or name == "camera.heartbeat" or "." not in name
    if user == "operator":
        return name in ("vision_control", "sim_control", "referee")
    return False


def may_read(user: str, name: str) -> bool:
    if user == "camera":
        return True
    if name in {t.name for t in SHARED_READ}:
        return True
    if user in TEAMS:
        return name.split(".")[0] == user
    if user == "operator":
        return name in ("sim_control", "truth")
    return False


def test_every_user_reads_and_writes_exactly_what_the_config_states(lab_router):
    port, secrets = lab_router
    table = key_table()
    got: dict[tuple[str, str, str], int] = {}  # (writer, name, reader) -> deliveries
    lock = threading.Lock()
    nodes = {u: bus.Node("acl", opts(port, secrets, u), instance=f"{u}-probe", heartbeat=False) for u in USERS}
    try:
        for node in nodes.values():
            node.__enter__()
        for reader, node in nodes.items():
            for name, (key, topic) in table.items():
                def on_sample(sample: zenoh.Sample, reader=reader, name=name, topic=topic) -> None:
                    codec.decode(sample.payload.to_bytes(), topic.type)  # a real message of its type
                    writer = sample.attachment.to_bytes().decode()
                    with lock:
                        got[(writer, name, reader)] = got.get((writer, name, reader), 0) + 1
                node.session.declare_subscriber(key, on_sample)
        # a session's own subscribers get its puts without the router: only pairs of two users count
        expected = {(w, name, r) for w in USERS for name in table for r in USERS
                    if w != r and may_write(w, name) and may_read(r, name)}
        pubs = {(w, name): nodes[w].session.declare_publisher(key) for w in USERS for name, (key, _) in table.items()}
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            for (w, name), pub in pubs.items():
                pub.put(codec.encode(sample_of(table[name][1].type)), attachment=w.encode())
            time.sleep(0.05)
            with lock:
                if expected <= got.keys():
                    break
        time.sleep(0.5)  # anything denied that was merely late would show up now
        with lock:
            seen = {(w, name, r) for (w, name, r) in got if w != r}
    finally:
        for node in nodes.values():
            node.close()
    missing = sorted(expected - seen)
    leaked = sorted(seen - expected)
    assert not leaked, f"delivered though the config forbids it (writer, key, reader): {leaked}"
    assert not missing, f"not delivered though allowed (writer, key, reader): {missing}"
    # the figures, named: another team reads none of our robot's traffic, cannot spoof
    for name in ("yellow.cmd", "yellow.status", "yellow.strategy", "yellow.fieldmap", "yellow.heartbeat"):
        assert not any(r == "blue" for (_, n, r) in seen if n == name), name
    assert not any(w == "blue" for (w, n, _) in seen if n in ("camera.heartbeat", "vision_control", "sim_control"))


def test_liveliness_tokens_only_under_ones_own_identity(lab_router):
    """A user's tokens count only in its own subtree: the camera PC (the gateways) sees each
    user's token in its own team's subtree and none that one user declared in another's."""
    port, secrets = lab_router
    seen: set[str] = set()
    lock = threading.Lock()
    nodes = {u: bus.Node("acl", opts(port, secrets, u), instance=f"{u}-probe", heartbeat=False) for u in USERS}
    try:
        for node in nodes.values():
            node.__enter__()

        def on_token(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.PUT:
                with lock:
                    seen.add(str(sample.key_expr))

        nodes["camera"].session.liveliness().declare_subscriber(keys.alive_pattern(NS), on_token, history=True)
        spy: set[str] = set()
        nodes["blue"].session.liveliness().declare_subscriber(
            keys.alive_pattern(NS, team="yellow"), lambda s: spy.add(str(s.key_expr)), history=True)
        in_yellow: set[str] = set()
        nodes["yellow"].session.liveliness().declare_subscriber(
            keys.alive_pattern(NS, team="yellow"), lambda s: in_yellow.add(str(s.key_expr)), history=True)
        tokens = []
        for user, node in nodes.items():
            for team in USERS:
                tokens.append(node.session.liveliness().declare_token(
                    keys.alive_key(NS, "probe", f"{user}-as-{team}", team=team)))
        own = {keys.alive_key(NS, "probe", f"{u}-as-{u}", team=u) for u in USERS}
        nodes_own = {n.alive_key for n in nodes.values()}
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not (own | nodes_own) <= seen:
            time.sleep(0.05)
        time.sleep(0.5)
        with lock:  # (a session sees its own tokens without the router: those do not count)
            probes = {k for k in seen if "/alive/probe/" in k and "/probe/camera-as-" not in k}
    finally:
        for node in nodes.values():
            node.close()
    assert probes == own - {keys.alive_key(NS, "probe", "camera-as-camera", team="camera")}
    foreign = {k for k in in_yellow if "/probe/" in k and "/probe/yellow-as-" not in k}
    assert not foreign  # nobody else's token appears in yellow's subtree
    assert nodes_own <= seen  # every Node's own token is declared in its user's subtree
    assert keys.alive_key(NS, "probe", "yellow-as-yellow", team="yellow") in in_yellow
    assert not {k for k in spy if "/probe/blue-as-" not in k}  # blue cannot watch yellow's tokens
