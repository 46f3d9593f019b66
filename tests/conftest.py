"""Shared fixtures: free loopback ports, a real Zenoh router process, child processes by pid.

Every test that touches Zenoh uses explicit `tcp/127.0.0.1:PORT` endpoints with multicast
scouting off (the bus layer's default), and every process a test starts is ended by its pid.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from venus import bus, measure
from venus.measure import free_port  # noqa: F401 (the tests take it from here)

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"  # the sample frames and original calibration files (data/README.md)
PY = sys.executable


def wait_port(port: int, timeout_s: float = 10.0) -> None:
    if not measure.wait_port(port, timeout_s):
        raise TimeoutError(f"nothing listening on 127.0.0.1:{port} after {timeout_s} s")


def post_json(url: str, body: dict | bytes | str, method: str = "POST") -> tuple[int, dict]:
    """Send body (a dict is JSON-encoded, bytes and text go as they are) as JSON to a page's API:
    the status and the decoded answer, an HTTP error's included."""
    data = json.dumps(body).encode() if isinstance(body, dict) else body.encode() if isinstance(body, str) else body
    req = urllib.request.Request(url, data=data, method=method, headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def wait_for(pred, timeout_s: float = 10.0, period_s: float = 0.02):
    """Poll pred() until it returns something true, and return that; TimeoutError if it never does."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = pred()
        if value:
            return value
        time.sleep(period_s)
    raise TimeoutError(f"condition not met in {timeout_s} s")


class Processes:
    """Child processes of one test, each ended by its pid at teardown."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, argv: list[str], **kw) -> subprocess.Popen:
        kw.setdefault("stdout", subprocess.PIPE)
        kw.setdefault("stderr", subprocess.PIPE)
        kw.setdefault("cwd", ROOT)
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        env.update(kw.pop("env", {}) or {})
        proc = subprocess.Popen(argv, env=env, **kw)
        self.procs.append(proc)
        return proc

    def python(self, *args: str, **kw) -> subprocess.Popen:
        return self.start([PY, *args], **kw)

    def stop_all(self) -> None:
        for proc in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 5.0
        for proc in reversed(self.procs):
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            for stream in (proc.stdout, proc.stderr, proc.stdin):
                if stream:
                    stream.close()


def pytest_sessionstart(session) -> None:
    """Build the firmware binaries the tests run (the AVR image, the simavr harness, the host
    build) before any test is collected: a test never skips for want of them."""
    out = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"), "avr", "simavr", "host"],
                         capture_output=True, text=True)
    if out.returncode != 0:
        raise pytest.UsageError(f"building the firmware failed:\n{out.stdout}\n{out.stderr}")


@pytest.fixture
def procs():
    p = Processes()
    yield p
    p.stop_all()


class Router:
    def __init__(self, port: int, proc: subprocess.Popen, namespace: str) -> None:
        self.port = port
        self.proc = proc
        self.endpoint = f"tcp/127.0.0.1:{port}"
        self.namespace = namespace

    def options(self, mode: str = "peer") -> bus.SessionOptions:
        """Session options for a client of this router, on loopback, scouting off."""
        return bus.SessionOptions(mode=mode, connect=[self.endpoint], namespace=self.namespace)

    def argv(self, mode: str = "peer") -> list[str]:
        return self.options(mode).to_argv()


@pytest.fixture
def router(procs, request):
    """A real router process (`python -m services.router`) on a free loopback port."""
    port = free_port()
    ns = f"venus/test{os.getpid()}x{port}"
    proc = procs.python("-m", "services.router", "--listen", f"tcp/127.0.0.1:{port}", "--namespace", ns)
    wait_port(port)
    return Router(port, proc, ns)


CHROMIUM = "/usr/bin/chromium"  # Debian's (scripts/apt-packages.txt); never `playwright install`
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """A real headless Chromium (Debian's, driven by playwright), one per test module."""
    import shutil

    from playwright import sync_api  # requirements.lock
    assert shutil.which(CHROMIUM), f"{CHROMIUM} is missing: `make test` installs Debian's chromium (as root)"
    with sync_api.sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(str(tmp_path_factory.mktemp("chromium-profile")),
                                                   executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS,
                                                   viewport={"width": 1500, "height": 1300})
        yield ctx
        ctx.close()
