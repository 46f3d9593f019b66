"""The lab router config: credentials are required and a team commands only its own robots."""
from __future__ import annotations

import time

import pytest

from schemas import keys
from schemas import messages as m
from tests.conftest import ROOT, free_port, wait_port
from venus import bus

CONFIG = ROOT / "compose" / "zenoh" / "router-lab.json5"


@pytest.fixture
def lab_router(procs, tmp_path):
    port = free_port()
    for name in ("camera", "yellow", "blue"):
        (tmp_path / name).write_text(f"{name}-secret\n")
    (tmp_path / "wrong").write_text("guess\n")
    procs.python("-m", "services.router", "--config", str(CONFIG), "--listen", f"tcp/127.0.0.1:{port}")
    wait_port(port)
    return port, tmp_path


def opts(port, secrets, user, password=None):
    return bus.SessionOptions(mode="client", connect=[f"tcp/127.0.0.1:{port}"], namespace="venus/pitch0",
                              user=user, password_file=str(secrets / (password or user)) if user else None)


def test_no_credentials_or_a_wrong_password_cannot_join(lab_router):
    port, secrets = lab_router
    with pytest.raises(SystemExit, match="cannot join the bus"):
        with bus.Node("intruder", opts(port, secrets, None), heartbeat=False):
            pass
    with pytest.raises(SystemExit, match="cannot join the bus"):
        with bus.Node("intruder", opts(port, secrets, "blue", "wrong"), heartbeat=False):
            pass


def test_a_team_commands_its_own_robots_only(lab_router):
    port, secrets = lab_router
    got = []
    with bus.Node("gateway", opts(port, secrets, "camera"), heartbeat=False) as gw, \
            bus.Node("strategy", opts(port, secrets, "blue"), heartbeat=False) as blue:
        gw.subscribe(keys.ROBOT_CMD, lambda msg, key: got.append(key))
        time.sleep(0.5)
        own = blue.publisher(keys.ROBOT_CMD, robot="blue-pink")
        other = blue.publisher(keys.ROBOT_CMD, robot="yellow-green")
        for _ in range(3):
            own.put(m.MotionCommand(source="test", stop=True))
            other.put(m.MotionCommand(source="test", speed=1.0))
        deadline = time.monotonic() + 3
        while len(got) < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(0.3)
    assert got == [keys.ROBOT_CMD.key("venus/pitch0", robot="blue-pink")] * 3
