"""Several deployments on one machine (scripts/run.sh, what `make run` runs).

Issue #11: a second `make run` silently joined the first's router, doubled the simulator, started
eight gateways for four robots, shared out/run.log, and on exit deleted the first one's pty links;
Ctrl-C ended in `make: *** Error 130`. Each deployment here is a light one (VENUS_COMPOSE: its
router, the simulator on the host build without rendering, one gateway), the script the real one.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from schemas import keys
from tests.conftest import ROOT, free_port, wait_for
from tests.teleop.tmux import Tmux
from venus import bus, child

ROBOT = "yellow-green"


@pytest.fixture
def compose(tmp_path) -> Path:
    path = tmp_path / "light.yaml"
    path.write_text(f"""
roles:
  laptop:
    - name: router
      module: services.router
      args: [--listen, "tcp/127.0.0.1:${{VENUS_ROUTER_PORT}}"]
      delay_s: 0.3
    - name: sim
      module: services.sim
      args: [--start, --fast-firmware, --no-render]
      session: true
    - name: gateway-{ROBOT}
      module: services.arduino_gateway
      args: [--robot, {ROBOT}, --port, sim]
      session: true
""")
    return path


@pytest.fixture
def namespaces():
    """Namespaces of this test; their folders (run lock, ports, logs) are removed afterwards."""
    made: list[str] = []

    def new(suffix: str) -> str:
        made.append(f"venus/ctrtest{os.getpid()}x{free_port()}{suffix}")
        return made[-1]

    yield new
    for ns in made:
        slug = ns.replace("/", "-")
        for folder in (Path("/tmp/venus-run") / slug, Path("/tmp/venus-sim") / slug, ROOT / "out" / slug):
            shutil.rmtree(folder, ignore_errors=True)


class Run:
    """One `scripts/run.sh` without a terminal (it then shows the world's rate instead of teleop)."""

    def __init__(self, compose: Path, ns: str, port: int) -> None:
        self.ns, self.port, self.slug = ns, port, ns.replace("/", "-")
        env = dict(os.environ, VENUS_COMPOSE=str(compose), PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(["bash", "scripts/run.sh", "--namespace", ns, "--port", str(port)], cwd=ROOT,
                                     env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)

    def wait_up(self, timeout_s: float = 90.0) -> str:
        deadline = time.monotonic() + timeout_s
        lines = []
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            lines.append(line)
            if "link is up" in line:
                return "".join(lines)
            if not line and self.proc.poll() is not None:
                break
        raise AssertionError(f"{self.ns} did not come up: {''.join(lines)} {self.proc.stderr.read()}")

    def options(self) -> bus.SessionOptions:
        return bus.SessionOptions(connect=[f"tcp/127.0.0.1:{self.port}"], namespace=self.ns)

    @property
    def link(self) -> Path:
        return Path("/tmp/venus-sim") / self.slug / ROBOT

    def interrupt(self) -> tuple[int, str, str]:
        self.proc.send_signal(signal.SIGINT)
        out, err = self.proc.communicate(timeout=30)
        return self.proc.returncode, out, err

    def kill(self) -> None:
        child.end(self.proc, signal.SIGTERM, 20)


def live_status(run: Run) -> bool:
    """A fresh RobotStatus with the link up, from this deployment's own router."""
    with bus.Node("run-test", run.options(), heartbeat=False, handle_signals=False) as node:
        status = node.latest(keys.ROBOT_STATUS, robot=ROBOT)
        return wait_for(lambda: (m := status.poll()) is not None and m.link_up, timeout_s=10)


def test_two_deployments_side_by_side_and_a_second_in_the_same_namespace_refused(compose, namespaces):
    a = Run(compose, namespaces("a"), free_port())
    b = Run(compose, namespaces("b"), free_port())
    try:
        a.wait_up()
        b.wait_up()
        wait_for(lambda: a.link.is_symlink() and b.link.is_symlink())
        assert a.link.resolve() != b.link.resolve()
        log_a, log_b = ROOT / "out" / a.slug / "run.log", ROOT / "out" / b.slug / "run.log"
        assert log_a.exists() and log_b.exists()
        # one in the same namespace as a: one line, a's pid, and a left alone
        again = subprocess.run(["bash", "scripts/run.sh", "--namespace", a.ns, "--port", str(free_port())],
                               cwd=ROOT, env=dict(os.environ, VENUS_COMPOSE=str(compose)), stdin=subprocess.DEVNULL,
                               capture_output=True, text=True, timeout=60)
        assert again.returncode == 0 and again.stderr == ""
        assert again.stdout.splitlines() == [f"venus: already running in namespace {a.ns} (pid {a.proc.pid}); "
                                             "leave it, or run another beside it with --namespace"]
        assert a.proc.poll() is None and a.link.is_symlink() and live_status(a) and live_status(b)
        # a simulator or a gateway started by hand in a's namespace: refused, a untouched
        py = str(ROOT / ".venv/bin/python")
        for argv, who in ((["-m", "services.sim", "--fast-firmware", "--no-render"], "sim main"),
                          (["-m", "services.arduino_gateway", "--robot", ROBOT, "--port", "sim"],
                           f"arduino_gateway {ROBOT}")):
            out = subprocess.run([py, *argv, *a.options().to_argv()], cwd=ROOT, capture_output=True, text=True,
                                 timeout=60)
            assert out.returncode != 0 and f"{who} (pid " in out.stderr and f"already runs in namespace {a.ns}" \
                in out.stderr, out.stderr
        # and one in another namespace refuses a's ports folder
        out = subprocess.run([py, "-m", "services.sim", "--fast-firmware", "--no-render", "--link-dir",
                              str(a.link.parent), "--connect", f"tcp/127.0.0.1:{b.port}", "--namespace", f"{a.ns}x"],
                             cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert out.returncode != 0 and f"{a.link.parent} is in use by another simulator" in out.stderr, out.stderr
        assert a.link.is_symlink() and live_status(a)
        # Ctrl-C (SIGINT) leaves quietly with status 0, and b goes on
        code, out, err = a.interrupt()
        assert code == 0 and err == "" and out.splitlines()[-1] == f"venus: stopped (namespace {a.ns})"
        assert live_status(b) and b.link.is_symlink()
        assert not (Path("/tmp/venus-run") / a.slug / "pid").exists()
        code, _, err = b.interrupt()
        assert code == 0 and err == ""
    finally:
        a.kill()
        b.kill()


def test_ctrl_c_in_make_run_leaves_quietly_with_status_0(compose, tmp_path, namespaces):
    """In a terminal: Ctrl-C during start-up, then Ctrl-C during the match (the score on the
    screen); `make run` exits 0 both times and prints no error (it printed `make: *** Error 130`)."""
    ns, port = namespaces("c"), free_port()
    status = tmp_path / "status"
    script = (f"env VENUS_COMPOSE={compose} make -s run ARGS='--namespace {ns} --port {port}'; "
              f"echo $? > {status}; sleep 60")
    for when in ("start-up", "match"):
        status.unlink(missing_ok=True)
        term = Tmux(["bash", "-c", script], cwd=str(ROOT))
        try:
            if when == "start-up":
                term.wait_for("venus: starting", timeout_s=60)
                time.sleep(0.5)
            else:
                term.wait_for("Ctrl-C stops the match", timeout_s=90)
                term.wait_for("yellow 0 - 0 blue", timeout_s=30)
            term.keys("C-c")
            wait_for(lambda: status.exists() and status.read_text().strip(), timeout_s=30)
            screen = term.screen()
            assert status.read_text().strip() == "0", screen
            assert "make: ***" not in screen and "Error" not in screen and "Traceback" not in screen, screen
            assert f"venus: stopped (namespace {ns})" in screen, screen
        finally:
            term.kill()
