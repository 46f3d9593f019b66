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


# ---------------------------------------------------------------- scheduling classes, first heartbeat

SLEEPER = """\
import os, sys, threading, time
threading.Thread(target=time.sleep, args=(3600,), daemon=True).start()  # a thread started after the class
with open(sys.argv[1], "a") as f:
    f.write(f"{os.getpid()} {threading.get_native_id()} {max(t.native_id for t in threading.enumerate())}\\n")
time.sleep(3600)
"""


def _pids(path: Path) -> list[list[int]]:
    return [[int(x) for x in line.split()] for line in path.read_text().splitlines()] if path.exists() else []


def _sched(tid: int) -> tuple[int, int, int]:
    """(policy, rt priority, nice) of a thread, from /proc/<tid>/stat (as `ps -o cls,rtprio,ni`)."""
    f = Path(f"/proc/{tid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(f[38]), int(f[37]), int(f[16])


def _classes_compose(tmp_path: Path) -> Path:
    script = tmp_path / "sleeper.py"
    script.write_text(SLEEPER)
    compose = tmp_path / "classes.yaml"
    compose.write_text("roles:\n  laptop:\n" + "".join(
        f"    - {{name: {name}, script: {script}, args: [{tmp_path / name}], priority: {name}}}\n"
        for name in ("frame", "normal", "background")) + f"    - {{name: frame2, script: {script}, "
        f"args: [{tmp_path / 'frame2'}], priority: frame}}\n")
    return compose


def _rt_permitted() -> bool:
    """Whether this user may give a process SCHED_RR (root, CAP_SYS_NICE or an RLIMIT_RTPRIO)."""
    probe = subprocess.run([PY, "-c", "import os; os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(10))"],
                           capture_output=True)
    return probe.returncode == 0


def _start_classes(procs, tmp_path: Path, prefix: list[str], mode: str = "on"):
    """The launcher (behind `prefix`) on _classes_compose; (launcher, {name: [pid, main tid,
    later thread's tid]}, its log's path) once every child has started its thread."""
    compose = _classes_compose(tmp_path)
    log_path = tmp_path / "launch.log"
    launcher = procs.start([*prefix, PY, "-m", "venus", "launch", str(compose), "--hang-s", "0"], cwd=ROOT,
                           stdout=open(log_path, "w"), stderr=subprocess.STDOUT,
                           env=dict(os.environ, VENUS_PRIORITIES=mode))
    names = ("frame", "normal", "background", "frame2")
    wait_for(lambda: all(_pids(tmp_path / n) for n in names), timeout_s=60)
    return launcher, {n: _pids(tmp_path / n)[0] for n in names}, log_path


def _stop(launcher) -> None:
    launcher.send_signal(signal.SIGINT)
    launcher.wait(20)


@pytest.mark.parametrize("mode", ["on", "nice"])
def test_the_launcher_gives_each_process_its_scheduling_class(procs, tmp_path, mode):
    """`priority: frame` runs the process, and the threads it starts, at SCHED_RR 10 where that is
    permitted (else, or with VENUS_PRIORITIES=nice, at nice -10), `background` at nice 5 with its
    autogroup, `normal` as it was."""
    launcher, got, log_path = _start_classes(procs, tmp_path, [], mode)
    try:
        rt = mode == "on" and _rt_permitted()
        for name in ("frame", "frame2"):
            for tid in got[name][1:]:  # the main thread and the one it started after the class was set
                assert _sched(tid) == ((os.SCHED_RR, launch.RT_PRIORITY, 0) if rt else (0, 0, launch.FRAME_NICE))
        for tid in got["background"][1:]:
            assert _sched(tid) == (0, 0, launch.BACKGROUND_NICE)
        assert Path(f"/proc/{got['background'][0]}/autogroup").read_text().split()[-1] == str(launch.BACKGROUND_NICE)
        for tid in got["normal"][1:]:
            assert _sched(tid) == (0, 0, os.getpriority(os.PRIO_PROCESS, 0))
    finally:
        _stop(launcher)
    log = log_path.read_text()
    assert ("SCHED_RR 10" in log) == rt, log


def test_a_refused_scheduling_class_falls_back_and_says_so_once(procs, tmp_path):
    """Without CAP_SYS_NICE (setpriv drops it from the launcher: as an ordinary user runs it),
    SCHED_RR and a negative nice are refused: the frame processes run as they are, the launcher
    says so once, and the background class (only raising nice) still applies."""
    # root: CAP_SYS_NICE dropped; another user: no real-time or lower nice by its limits either
    refuse = ["setpriv", "--bounding-set", "-sys_nice"] if os.geteuid() == 0 else ["prlimit", "--rtprio=0", "--nice=0"]
    launcher, got, log_path = _start_classes(procs, tmp_path, refuse)
    try:
        base = os.getpriority(os.PRIO_PROCESS, 0)
        for name in ("frame", "frame2", "normal"):
            for tid in got[name][1:]:
                assert _sched(tid) == (0, 0, base), name
        for tid in got["background"][1:]:
            assert _sched(tid) == (0, 0, launch.BACKGROUND_NICE)
    finally:
        _stop(launcher)
    log = log_path.read_text()
    said = [line for line in log.splitlines() if "priority frame:" in line]
    assert len(said) == 1, log
    assert "SCHED_RR 10 refused" in said[0] and "nice -10 refused" in said[0] and "left as it is" in said[0]


def test_a_process_that_never_sends_a_heartbeat_is_restarted(procs, tmp_path):
    """A session process stuck before its first heartbeat (here: one that never joins the bus)
    is hung like one whose heartbeat stopped, once the others' heartbeats show the bus works:
    killed `--first-beat-s` after its start and started again."""
    port = free_port()
    ns = f"venus/launch{port}"
    script = tmp_path / "silent.py"
    script.write_text(SLEEPER)
    compose = tmp_path / "silent.yaml"
    compose.write_text(f"""
roles:
  laptop:
    - {{name: router, module: services.router, args: [--listen, "tcp/127.0.0.1:{port}", --namespace, {ns}],
       delay_s: 0.5}}
    - {{name: echo, module: tests.foundation.echo_node, session: true}}
    - {{name: silent, script: {script}, args: [{tmp_path / 'silent.pids'}], session: true}}
""")
    log_path = tmp_path / "launch.log"
    launcher = procs.python("-m", "venus", "launch", str(compose), "--connect", f"tcp/127.0.0.1:{port}",
                            "--namespace", ns, "--first-beat-s", "3", cwd=ROOT, stdout=open(log_path, "w"),
                            stderr=subprocess.STDOUT)
    try:
        wait_for(lambda: len(_pids(tmp_path / "silent.pids")) >= 2, timeout_s=60, period_s=0.2)
    except TimeoutError:
        raise AssertionError("the silent process was not restarted:\n" + log_path.read_text()[-3000:])
    first = _pids(tmp_path / "silent.pids")[0][0]
    wait_for(lambda: not _exists(first), timeout_s=10)
    _stop(launcher)
    log = log_path.read_text()
    assert f"silent (pid {first}) sent no heartbeat in the" in log, log
    assert not any("echo (pid" in line and "hung" in line for line in log.splitlines()), log  # the beating one left alone


def test_no_first_heartbeat_is_judged_until_the_bus_is_heard():
    watch = launch.HangWatch(bus.SessionOptions(), hang_s=5.0, first_beat_s=10.0)

    class Child:
        def __init__(self, started, session=True):
            self.started, self.spec = started, launch.ProcessSpec("x", [], session=session)
            self.waited = 0.0  # its runqueue delay

        def running_s(self, now):
            return now - self.started - self.waited

    silent, beating, plain = Child(100.0), Child(100.0), Child(100.0, session=False)
    children = {1: silent, 2: beating, 3: plain}
    assert watch.never_beat(children, 200.0) == []         # not listening yet
    watch.listening_since = 100.0
    assert watch.never_beat(children, 200.0) == []         # listening, but nobody heard: a cut
    watch.last, watch.heard = {2: 199.0}, {2}
    watch.listening_since = 198.0
    assert watch.never_beat(children, 200.0) == []         # started 100 s ago, but listening for 2 s only
    watch.listening_since = 190.0
    assert [c for c, _ in watch.never_beat(children, 200.0)] == [silent]  # not the beating one, nor one with no session
    watch.last = {2: 150.0}
    assert watch.never_beat(children, 200.0) == []         # the others went quiet too: a cut, not a hang
    watch.last, silent.started = {2: 199.0}, 191.0
    assert watch.never_beat(children, 200.0) == []         # a fresh start gets its first_beat_s
    silent.started, silent.waited = 100.0, 95.0
    assert watch.never_beat(children, 200.0) == []         # ... of running: waiting for a core is not hanging
