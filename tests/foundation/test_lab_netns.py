"""The lab config across machines (issue #12 item 4): two network namespaces joined by a veth
pair stand for the camera PC and a team's laptop, with the router on the lab config
(compose/zenoh/router-lab.json5) and every process logged in, each in the mode compose/lab.yaml
gives its sessions.

The issue saw, with the lab config and the default `--mode peer`: 0 of 20 messages peer to peer,
the gateway's status link_up false in all 1224 messages, and vision with no frames. Here the
camera PC runs the router, the simulator (its camera), vision and a robot's gateway (its board
the host build behind a pty); the laptop runs a team's command source and reads the world and
its robot's status with `venus topic echo`, over the veth link only.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import time

import pytest

from tests.conftest import PY, ROOT
from venus import launch

CONFIG = ROOT / "compose" / "zenoh" / "router-lab.json5"
USERS = ("camera", "yellow", "blue", "operator")
ROBOT = "yellow-green"
NS = "venus/pitch0"


def ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True, timeout=20)


@pytest.fixture
def lab(tmp_path):
    """Two namespaces (vsafety-cam-PID, vsafety-lap-PID) and a veth pair between them."""
    if shutil.which("ip") is None or os.geteuid() != 0:
        pytest.fail("this test needs iproute2's `ip` and root (network namespaces)")
    tag = f"{os.getpid() % 100000}"
    cam, lap = f"vsafety-cam-{tag}", f"vsafety-lap-{tag}"
    net = f"10.77.{os.getpid() % 250}"
    ip("netns", "add", cam)
    try:
        ip("netns", "add", lap)
        ip("link", "add", f"vsc{tag}", "type", "veth", "peer", "name", f"vsl{tag}")
        ip("link", "set", f"vsc{tag}", "netns", cam)
        ip("link", "set", f"vsl{tag}", "netns", lap)
        for ns, dev, addr in ((cam, f"vsc{tag}", f"{net}.1"), (lap, f"vsl{tag}", f"{net}.2")):
            ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            ip("-n", ns, "link", "set", dev, "up")
            ip("-n", ns, "link", "set", "lo", "up")
        for user in USERS:
            (tmp_path / user).write_text(f"{user}-secret\n")
        yield cam, lap, f"tcp/{net}.1:7447", tmp_path
    finally:
        for ns in (cam, lap):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=20)


def in_ns(ns: str, *argv: str) -> list[str]:
    return ["ip", "netns", "exec", ns, *argv]


def login(user: str, secrets, endpoint: str, compose_mode: bool = True) -> list[str]:
    """The bus flags of a process of the lab: the mode compose/lab.yaml gives its sessions, or
    (compose_mode False) none at all, as a user running a tool by hand would."""
    mode = launch.bus_defaults(ROOT / "compose" / "lab.yaml")["mode"]
    return [*(["--mode", mode] if compose_mode else []), "--connect", endpoint, "--namespace", NS,
            "--user", user, "--password-file", str(secrets / user)]


def echo(lap: str, key: str, user: str, secrets, endpoint: str, timeout_s: float = 20.0, field: str | None = None,
         compose_mode: bool = True):
    argv = in_ns(lap, PY, "-m", "venus", "topic", "echo", key, "--once", "--timeout", str(timeout_s),
                 *(["--field", field] if field else []), *login(user, secrets, endpoint, compose_mode))
    out = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, timeout=timeout_s + 30)
    out.value = out.stdout.split("---")[0].strip()  # the one message, without the separator
    return out


def test_the_lab_config_works_between_two_machines(lab, procs):
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "gateway"))
    from board import Board

    cam, lap, endpoint, secrets = lab
    host = endpoint.split("/")[1]
    procs.start(in_ns(cam, PY, "-m", "services.router", "--config", str(CONFIG), "--listen", f"tcp/{host}"))
    deadline = time.monotonic() + 15
    while subprocess.run(in_ns(cam, PY, "-c", f"import socket; socket.create_connection(('{host.split(':')[0]}', "
                                               f"{host.split(':')[1]}), 1)"), capture_output=True).returncode:
        assert time.monotonic() < deadline, "the router did not listen"
        time.sleep(0.2)
    board = Board("host", link=str(secrets / "ttyACM0"))
    try:
        camera = login("camera", secrets, endpoint)
        procs.start(in_ns(cam, PY, "-m", "services.sim", "--firmware", "none", "--start", *camera),
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs.start(in_ns(cam, PY, "-m", "services.vision", "--source", "zenoh", "--pitch", "0", *camera),
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs.start(in_ns(cam, PY, "-m", "services.arduino_gateway", "--robot", ROBOT, "--port",
                          str(secrets / "ttyACM*"), *camera), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        client = procs.start(in_ns(lap, PY, "-m", "tests.gateway.cmd_client", "--robot", ROBOT, "--source", "teleop",
                                   "--priority", "50", *login("yellow", secrets, endpoint)),
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        assert client.stdout.readline().strip() == "ready"   # the gateway's subscriber, seen from the laptop
        client.stdin.write("speed 0.3\n")
        client.stdin.flush()
        # the team's command crossed to the camera PC and reached the board
        assert board.wait_for("motor", pred=lambda e: e[2][1] != "0", timeout=20)
        # the robot's status and the world came back to the laptop
        status = echo(lap, f"robot/{ROBOT}/status", "yellow", secrets, endpoint, field="link_up")
        assert status.returncode == 0 and status.value == "True", status.stderr
        control = echo(lap, f"robot/{ROBOT}/status", "yellow", secrets, endpoint, field="source_in_control")
        assert control.value == "teleop", control.stderr
        world = echo(lap, "world", "yellow", secrets, endpoint, field="frame_seq")
        assert world.returncode == 0 and int(world.value) > 0, world.stderr   # vision has frames
        # a tool run by hand with its default mode (no --mode: a session that logs in is a client;
        # as a peer, the 0 of 20) gets the same
        by_hand = echo(lap, f"robot/{ROBOT}/status", "yellow", secrets, endpoint, field="link_up", compose_mode=False)
        assert by_hand.returncode == 0 and by_hand.value == "True", by_hand.stderr
        # and the other team sees nothing of it
        spy = echo(lap, f"robot/{ROBOT}/status", "blue", secrets, endpoint, timeout_s=2.0)
        assert not spy.value, spy.stdout
    finally:
        board.stop()
