"""compose files and `venus launch`: start a role, restart a crashed process, stop all by pid."""
from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from schemas import keys
from tests.conftest import PY, ROOT, free_port, wait_port, wait_for
from venus import bus, launch


def test_every_compose_file_loads():
    files = sorted((ROOT / "compose").glob("*.yaml"))
    assert files
    for path in files:
        doc_roles = launch.yaml.safe_load(path.read_text())["roles"]
        for role in doc_roles:
            name, specs = launch.load(path, role)
            assert specs and all(s.argv for s in specs), (path, role)


def test_bad_compose_files_are_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    for text in ["[]", "roles: {}", "roles: {a: [{module: x}]}", "roles: {a: [{name: x}]}"]:
        bad.write_text(text)
        with pytest.raises(ValueError):
            launch.load(bad)
    bad.write_text("roles: {a: [{name: x, module: m}], b: [{name: y, module: m}]}")
    with pytest.raises(ValueError, match="choose a role"):
        launch.load(bad)


def test_every_service_has_help():
    for main in sorted((ROOT / "services").glob("*/__main__.py")):
        module = f"services.{main.parent.name}"
        out = subprocess.run([PY, "-m", module, "--help"], capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert out.returncode == 0 and "usage:" in out.stdout, (module, out.stderr)
    out = subprocess.run([PY, "-m", "venus", "topic", "echo", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert "--connect" in out.stdout and "--namespace" in out.stdout


def _alive(node, service):
    found = []
    for reply in node.session.liveliness().get(keys.alive_pattern(node.namespace), timeout=1.0):
        if reply.ok is not None and str(reply.ok.key_expr).split("/")[-2] == service:
            found.append(str(reply.ok.key_expr).split("/")[-1])
    return found


def test_launch_starts_restarts_and_stops_everything(procs, tmp_path):
    port = free_port()
    ns = f"venus/launch{port}"
    compose = tmp_path / "one.yaml"
    compose.write_text(f"""
roles:
  laptop:
    - name: router
      module: services.router
      args: [--listen, "tcp/127.0.0.1:{port}", --namespace, {ns}]
      delay_s: 0.5
    - name: demo
      module: venus
      args: [demo]
      session: true
""")
    launcher = procs.python("-m", "venus", "launch", str(compose), "--connect", f"tcp/127.0.0.1:{port}",
                            "--namespace", ns, stdout=open(tmp_path / "launch.log", "w"), stderr=subprocess.STDOUT)
    wait_port(port)
    opts = bus.SessionOptions(connect=[f"tcp/127.0.0.1:{port}"], namespace=ns)
    with bus.Node("tester", opts, heartbeat=False) as node:
        world = node.latest(keys.WORLD)
        beats: set[int] = set()
        node.subscribe(keys.HEARTBEAT, lambda msg, key: beats.add(msg.pid), service="demo")
        assert world.wait(20) is not None
        first = wait_for(lambda: _alive(node, "demo"), timeout_s=10)  # (a loaded host answers late)
        assert len(first) == 1
        os.kill(int(first[0].rsplit("-", 1)[1]), signal.SIGKILL)
        deadline = time.monotonic() + 20
        while True:
            now = _alive(node, "demo")
            if now and now != first:
                break
            assert time.monotonic() < deadline, "the demo was not restarted"
            time.sleep(0.2)
        restarted_pid = int(now[0].rsplit("-", 1)[1])
        # a process that hangs (its heartbeat stops, the process still there) is restarted too;
        # (one that stops before its first heartbeat is not judged: wait until it has sent some)
        wait_for(lambda: restarted_pid in beats, timeout_s=20)
        os.kill(restarted_pid, signal.SIGSTOP)
        try:
            again = wait_for(lambda: (a := _alive(node, "demo")) and a != now and a, timeout_s=40, period_s=0.2)
        except TimeoutError:
            raise AssertionError("the hung demo was not restarted:\n" + (tmp_path / "launch.log").read_text()[-3000:])
        finally:
            if os.path.exists(f"/proc/{restarted_pid}"):
                os.kill(restarted_pid, signal.SIGCONT)
        assert not _exists(restarted_pid), "the hung demo was not killed"
        restarted_pid = int(again[0].rsplit("-", 1)[1])
    launcher.send_signal(signal.SIGINT)
    launcher.wait(15)
    assert launcher.returncode == 0
    with pytest.raises(ProcessLookupError):
        os.kill(restarted_pid, 0)


def _exists(pid: int) -> bool:
    """A process that is there and not a zombie (its parent has not reaped it yet)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_the_lab_file_states_its_sessions_mode_and_the_launcher_gives_it():
    """compose/lab.yaml runs every session as a client of the lab router (issue #12: peers behind
    the lab config exchanged nothing); `--mode` on the command line still wins."""
    lab = ROOT / "compose" / "lab.yaml"
    assert launch.bus_defaults(lab) == {"mode": "client"}
    listed = subprocess.run([PY, "-m", "venus", "launch", str(lab), "--role", "camera-pc", "--list"],
                            capture_output=True, text=True, cwd=ROOT, timeout=60)
    sessions = [line for line in listed.stdout.splitlines() if "--namespace" in line]
    assert sessions and all("--mode client" in line for line in sessions), listed.stdout
    assert "router-lab.json5" in listed.stdout
    forced = subprocess.run([PY, "-m", "venus", "launch", str(lab), "--role", "laptop", "--list", "--mode", "peer"],
                            capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert "--mode peer" in forced.stdout
    assert launch.bus_defaults(ROOT / "compose" / "sim.yaml") == {}


def test_a_silent_process_is_hung_only_while_the_others_still_beat():
    watch = launch.HangWatch(bus.SessionOptions(), hang_s=5.0)
    a, b = object(), object()
    children = {1: a, 2: b}
    watch.last = {1: 100.0, 2: 100.0}
    assert watch.hung(children, 110.0) == []          # nobody heard (a network cut): nobody judged
    watch.last = {1: 100.0, 2: 109.0}
    assert watch.hung(children, 110.0) == [(a, 10.0)]  # 1 silent while 2 beats
    assert watch.hung(children, 110.5) == []          # judged once (it is being restarted)
    watch.last = {1: 100.0, 2: 104.0}
    assert watch.hung(children, 110.0) == []          # 2 went quiet soon after: a cut, not a hang
    watch.last = {1: 100.0, 3: 109.0}
    assert watch.hung({1: a}, 110.0) == []            # beats of processes not ours do not count
    assert 3 not in watch.last
