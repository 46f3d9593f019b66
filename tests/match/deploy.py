"""A whole deployment for a test: `venus launch COMPOSE` in a namespace of its own, with its own
router and dashboard ports (as scripts/run.sh gives them), and a bus node to watch and steer it."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

from schemas import keys
from schemas.messages import GroundTruth, SimControl
from tests.conftest import PY, ROOT, free_port, wait_for
from venus import bus, child


def test_namespace(tag: str) -> str:
    return f"venus/{tag}{os.getpid()}x{free_port()}"


def forget(ns: str) -> None:
    """A test namespace's folders (ports, run lock, logs)."""
    slug = ns.replace("/", "-")
    for folder in (Path("/tmp/venus-run") / slug, Path("/tmp/venus-sim") / slug, ROOT / "out" / slug):
        shutil.rmtree(folder, ignore_errors=True)


class Launched:
    """`venus launch FILE` with this deployment's ports; its output in `log`."""

    def __init__(self, compose: str | Path, tag: str, log_dir: Path, extra: list[str] = (), env: dict | None = None,
                 role: str | None = None) -> None:
        self.ns = test_namespace(tag)
        self.port, self.dashboard_port = free_port(), free_port()
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        self.log = log_dir / f"{tag}.log"
        env = dict(os.environ, PYTHONUNBUFFERED="1", VENUS_ROUTER_PORT=str(self.port),
                   VENUS_DASHBOARD_PORT=str(self.dashboard_port), **(env or {}))
        argv = [PY, "-m", "venus", "launch", str(compose), *(["--role", role] if role else []),
                "--connect", self.endpoint, "--namespace", self.ns, *extra]
        with open(self.log, "w") as out:
            self.proc = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)
        self.node: bus.Node | None = None

    def options(self) -> bus.SessionOptions:
        return bus.SessionOptions(connect=[self.endpoint], namespace=self.ns)

    def __enter__(self) -> "Launched":
        self.node = bus.Node("match-test", self.options(), heartbeat=False, handle_signals=False).__enter__()
        self.truth = self.node.latest(keys.TRUTH)
        self.referee = self.node.latest(keys.REFEREE)
        self.control = self.node.publisher(keys.SIM_CONTROL)
        return self

    def __exit__(self, *exc) -> None:
        if self.node is not None:
            self.node.close()
        self.stop()
        forget(self.ns)

    def stop(self) -> int:
        return child.end(self.proc, signal.SIGINT, 40)

    def output(self) -> str:
        return self.log.read_text(errors="replace")

    def status(self, robot: str, timeout_s: float = 10.0):
        sub = self.node.latest(keys.ROBOT_STATUS, robot=robot)
        try:
            return sub.wait(timeout_s)
        finally:
            self.node.undeclare(sub)

    def wait_control(self, robot: str, source: str, timeout_s: float = 90.0) -> None:
        """Until `robot`'s gateway says `source` is in control."""
        sub = self.node.latest(keys.ROBOT_STATUS, robot=robot)
        try:
            wait_for(lambda: (m := sub.poll()) is not None and m.source_in_control == source, timeout_s, 0.1)
        except TimeoutError:
            raise AssertionError(f"{source} never took {robot} (last status {sub.msg}):\n{self.output()[-4000:]}")
        finally:
            self.node.undeclare(sub)

    def now(self) -> GroundTruth:
        msg = self.truth.wait(5.0)
        assert msg is not None, "no truth from the simulator"
        return msg

    def robot(self, robot: str):
        truth = self.now()
        return next(r for r in truth.robots if f"{r.team}-{r.marker}" == robot)

    def order(self, action: str, **fields) -> None:
        self.control.put(SimControl(action=action, **fields))

    def wait_referee(self, pred, timeout_s: float):
        return wait_for(lambda: (m := self.referee.poll()) is not None and pred(m) and m, timeout_s, 0.1)


def wait_log(launched: Launched, text: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while text not in launched.output():
        assert launched.proc.poll() is None, launched.output()[-4000:]
        assert time.monotonic() < deadline, f"{text!r} not in the output:\n{launched.output()[-4000:]}"
        time.sleep(0.2)


class RunScript:
    """`scripts/run.sh` (what `make run` runs) without a terminal, its output read line by line."""

    def __init__(self, tag: str, *args: str, env: dict | None = None) -> None:
        import threading

        self.ns, self.port, self.dashboard_port = test_namespace(tag), free_port(), free_port()
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        argv = ["bash", "scripts/run.sh", "--namespace", self.ns, "--port", str(self.port),
                "--dashboard-port", str(self.dashboard_port), *args]
        self.proc = subprocess.Popen(argv, cwd=ROOT, env=dict(os.environ, PYTHONUNBUFFERED="1", **(env or {})),
                                     stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        self.lines: list[str] = []
        self.err: list[str] = []
        self._readers = [threading.Thread(target=self._read, args=(self.proc.stdout, self.lines), daemon=True),
                         threading.Thread(target=self._read, args=(self.proc.stderr, self.err), daemon=True)]
        for t in self._readers:
            t.start()

    @staticmethod
    def _read(stream, into: list[str]) -> None:
        for line in stream:
            into.append(line.rstrip("\n"))

    def options(self) -> bus.SessionOptions:
        return bus.SessionOptions(connect=[self.endpoint], namespace=self.ns)

    def wait_line(self, text: str, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        while True:
            found = next((line for line in self.lines if text in line), None)
            if found is not None:
                return found
            log = ROOT / "out" / self.ns.replace("/", "-") / "run.log"
            tail = log.read_text(errors="replace")[-3000:] if log.exists() else ""
            assert self.proc.poll() is None, f"run.sh ended: {self.lines} {self.err}\n{tail}"
            assert time.monotonic() < deadline, f"{text!r} not printed: {self.lines} {self.err}\n{tail}"
            time.sleep(0.1)

    def interrupt(self) -> int:
        self.proc.send_signal(signal.SIGINT)
        code = self.proc.wait(40)
        for t in self._readers:
            t.join(5)
        return code

    def kill(self) -> None:
        child.end(self.proc, signal.SIGTERM, 30)
        forget(self.ns)
