"""The match across machines, and two teams on one lab router (issue #17 items 3 and 5).

Three network namespaces joined by veth pairs stand for the lab's machines (you are root):
the camera PC (vmatch-cam-*: the lab router on compose/zenoh/router-lab.json5, the simulator
with its four boards on the AVR image in simavr, vision, the four gateways; login `camera`),
team yellow's laptop (vmatch-yel-*: our pair's strategies, its fieldmap and dashboard; login
`yellow`) and team blue's (vmatch-blu-*: two chasers, fieldmap, dashboard; login `blue`), each
machine's role of compose/lab-sim.yaml started by its own `venus launch`. A watcher on each
machine (tests/match/lab_watch.py, with that machine's login) prints what it receives; the
gateways' status comes at 50 Hz (VENUS_STATUS_HZ) so the stop is timed to 20 ms.

- the match runs: every robot under its own team's strategy, the world on both laptops;
- each team drives only its own robots and sees only what the config shares: a team's laptop
  receives its own robots' status, strategies and heartbeats and none of the other team's; a
  command sent under yellow's login takes yellow's robot over, and does nothing to blue's;
- cutting yellow's link (its veth down) stops yellow's robots within 300 ms (blue plays on);
  restoring it gives them back to their strategies within 2 s, and no command issued during the
  cut reaches a board;
- a killed service (a strategy, the lab router itself) is restarted by its launcher and the others
  run on; a hung one (SIGSTOP: its heartbeat stops, the process is still there) is restarted too.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

from tests.conftest import PY, ROOT
from venus import child, launch

COMPOSE = "compose/lab-sim.yaml"
NS = "venus/pitch0"
PORT = 7447
USERS = ("camera", "yellow", "blue")
ROBOTS = ("yellow-green", "yellow-pink", "blue-green", "blue-pink")
STOP_MS, RESUME_MS = 300.0, 2000.0
STALE_NS = 100_000_000  # the gateway's freshness bound (100 ms)


def ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], check=check, capture_output=True, text=True, timeout=20)


def in_ns(ns: str, *argv: str) -> list[str]:
    return ["ip", "netns", "exec", ns, *argv]


class Watch:
    """A lab_watch.py process in one namespace; its JSON lines, kept as they come."""

    def __init__(self, ns: str, user: str, endpoint: str, secrets: Path) -> None:
        self.user = user
        self.proc = subprocess.Popen(in_ns(ns, PY, "-m", "tests.match.lab_watch", *login(user, endpoint, secrets)),
                                     cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
        # the watch times what it receives: in the class of the processes it watches (compose's
        # `priority: frame`), or its stamps say how long it waited behind them for a core
        launch.Scheduler.from_env().apply(self.proc.pid, "frame")
        self.events: list[dict] = []
        self.lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            try:
                ev = json.loads(line)
            except ValueError:
                continue
            with self.lock:
                self.events.append(ev)

    def mark(self) -> int:
        with self.lock:
            return len(self.events)

    def since(self, start: int = 0, kind: str | None = None) -> list[dict]:
        with self.lock:
            return [e for e in self.events[start:] if kind is None or e["k"] == kind]

    def wait(self, pred, timeout_s: float, start: int = 0, what: str = "") -> dict:
        deadline = time.monotonic() + timeout_s
        seen = start
        while True:
            with self.lock:
                new = self.events[seen:]
            seen += len(new)
            for ev in new:
                if pred(ev):
                    return ev
            assert self.proc.poll() is None, f"the {self.user} watcher ended"
            assert time.monotonic() < deadline, f"{self.user}'s watcher never saw {what or pred}"
            time.sleep(0.02)

    def send(self, line: str) -> None:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def stop(self) -> None:
        child.end(self.proc, signal.SIGTERM, 10)


def login(user: str, endpoint: str, secrets: Path) -> list[str]:
    return ["--connect", endpoint, "--namespace", NS, "--user", user, "--password-file", str(secrets / user)]


class Lab:
    """The three machines, their launchers and watchers."""

    def __init__(self, tmp: Path) -> None:
        tag = f"{os.getpid() % 100000}"
        self.cam, self.yel, self.blu = (f"vmatch-{m}-{tag}" for m in ("cam", "yel", "blu"))
        self.cut_dev = f"vmy{tag}"  # yellow's end of the camera PC <-> yellow link
        self.tmp = tmp
        self.launchers: dict[str, subprocess.Popen] = {}
        self.watch: dict[str, Watch] = {}
        self.net = os.getpid() % 250

    def net_up(self) -> None:
        for ns in ip("netns", "list").stdout.split():   # what a run killed before its clean-up left
            tag = ns.rsplit("-", 1)[-1]
            if ns.startswith("vmatch-") and tag.isdigit() and (tag == self.cam.rsplit("-", 1)[1]
                                                                 or not Path(f"/proc/{tag}").exists()):
                ip("netns", "del", ns, check=False)
        for ns in (self.cam, self.yel, self.blu):
            ip("netns", "add", ns)
            ip("-n", ns, "link", "set", "lo", "up")
        tag = self.cam.rsplit("-", 1)[1]
        for laptop, subnet, ours, theirs in ((self.yel, 78, f"vmcy{tag}", self.cut_dev),
                                             (self.blu, 79, f"vmcb{tag}", f"vmb{tag}")):
            ip("link", "add", ours, "type", "veth", "peer", "name", theirs)
            ip("link", "set", ours, "netns", self.cam)
            ip("link", "set", theirs, "netns", laptop)
            for ns, dev, host in ((self.cam, ours, 1), (laptop, theirs, 2)):
                ip("-n", ns, "addr", "add", f"10.{subnet}.{self.net}.{host}/24", "dev", dev)
                ip("-n", ns, "link", "set", dev, "up")

    def net_down(self) -> None:
        for ns in (self.cam, self.yel, self.blu):
            ip("netns", "del", ns, check=False)

    def endpoint(self, machine: str) -> str:
        host = {"camera": "127.0.0.1", "yellow": f"10.78.{self.net}.1", "blue": f"10.79.{self.net}.1"}[machine]
        return f"tcp/{host}:{PORT}"

    def launch(self, machine: str, ns: str, role: str) -> None:
        env = dict(os.environ, PYTHONUNBUFFERED="1", VENUS_ROUTER_PORT=str(PORT), VENUS_STATUS_HZ="50",
                   VENUS_DASHBOARD_PORT="8080")
        with open(self.tmp / f"{machine}.log", "w") as out:
            self.launchers[machine] = subprocess.Popen(
                in_ns(ns, PY, "-m", "venus", "launch", COMPOSE, "--role", role,
                      *login(machine, self.endpoint(machine), self.tmp)),
                cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)

    def log(self, machine: str) -> str:
        return (self.tmp / f"{machine}.log").read_text(errors="replace")

    def children(self, machine: str) -> dict[int, str]:
        """pid -> command line of each process the machine's launcher runs."""
        parent = self.launchers[machine].pid
        out = {}
        for d in os.listdir("/proc"):
            if not d.isdigit():
                continue
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
                if int(stat.rsplit(")", 1)[1].split()[1]) == parent and stat.rsplit(")", 1)[1].split()[0] != "Z":
                    out[int(d)] = Path(f"/proc/{d}/cmdline").read_bytes().replace(b"\0", b" ").decode()
            except (OSError, ValueError, IndexError):
                continue
        return out

    def pid_of(self, machine: str, *words: str) -> int:
        found = [p for p, cmd in self.children(machine).items() if all(w in cmd for w in words)]
        assert len(found) == 1, (words, self.children(machine))
        return found[0]

    def stop(self) -> None:
        for w in self.watch.values():
            w.stop()
        for proc in self.launchers.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in self.launchers.values():
            try:
                proc.wait(40)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def wait_router(ns: str, timeout_s: float) -> None:
    probe = in_ns(ns, PY, "-c", f"import socket; socket.create_connection(('127.0.0.1', {PORT}), 1)")
    deadline = time.monotonic() + timeout_s
    while subprocess.run(probe, capture_output=True).returncode:
        assert time.monotonic() < deadline, "the lab router did not listen"
        time.sleep(0.3)


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    if shutil.which("ip") is None or os.geteuid() != 0:
        pytest.fail("this test needs iproute2's `ip` and root (network namespaces)")
    tmp = tmp_path_factory.mktemp("lab")
    for user in USERS:
        (tmp / user).write_text(f"{user}-secret\n")
    lab = Lab(tmp)
    try:
        lab.net_up()
        lab.launch("camera", lab.cam, "camera-pc")
        wait_router(lab.cam, 30)
        lab.launch("yellow", lab.yel, "yellow")
        lab.launch("blue", lab.blu, "blue")
        for machine, ns in (("camera", lab.cam), ("yellow", lab.yel), ("blue", lab.blu)):
            lab.watch[machine] = Watch(ns, machine, lab.endpoint(machine), tmp)
        for w in lab.watch.values():
            w.wait(lambda e: e["k"] == "ready", 30, what="its session")
        cam = lab.watch["camera"]
        try:  # the match runs: every robot under its own strategy (the boards, vision, the link up)
            for robot in ROBOTS:
                cam.wait(lambda e, r=robot: e["k"] == "status" and e["robot"] == r and e["src"] == f"strategy-{r}",
                         180, what=f"{robot} under its strategy")
        except AssertionError:
            raise AssertionError("\n".join(f"--- {m}\n{lab.log(m)[-3000:]}" for m in lab.launchers))
        yield lab
    finally:
        lab.stop()
        lab.net_down()


def moving(e: dict) -> bool:
    return any(p != 0 for p in e["powers"])


@pytest.mark.timeout(400)
def test_the_match_runs_and_each_team_drives_and_sees_only_its_own(lab):
    cam, yel, blu = lab.watch["camera"], lab.watch["yellow"], lab.watch["blue"]
    for team in ("yellow", "blue"):   # every robot of the team moves under its strategy
        for robot in (r for r in ROBOTS if r.startswith(team)):
            cam.wait(lambda e, r=robot: e["k"] == "status" and e["robot"] == r and e["src"] == f"strategy-{r}"
                     and moving(e), 60, what=f"{robot} driven")
    for w in (yel, blu):   # the shared world and referee reach both laptops
        w.wait(lambda e: e["k"] == "world" and e["seq"] > 0, 30, what="the world")
        w.wait(lambda e: e["k"] == "referee" and e["phase"] in ("play", "kickoff", "goal"), 30, what="the referee")
    for w, own in ((yel, "yellow"), (blu, "blue")):   # its own team's keys, and none of the other's
        w.wait(lambda e: e["k"] == "strategy" and f"/team/{own}/" in e["key"], 30, what="its strategies")
        w.wait(lambda e: e["k"] == "status" and f"/team/{own}/" in e["key"], 30, what="its robots")
        w.wait(lambda e: e["k"] == "heartbeat" and f"/team/{own}/" in e["key"], 30, what="its heartbeats")
        other = "blue" if own == "yellow" else "yellow"
        leaked = [e["key"] for e in w.since() if f"/team/{other}/" in e["key"] or "/team/camera/" in e["key"]]
        assert not leaked, f"{own}'s laptop received {sorted(set(leaked))[:5]}"
        assert not [e for e in w.since(kind="status") if not e["robot"].startswith(own)]
    # a command under yellow's login takes yellow's robot over (so the next part can fail) ...
    mark = cam.mark()
    yel.send("spoof yellow-green 1.5")
    cam.wait(lambda e: e["k"] == "status" and e["robot"] == "yellow-green" and e["src"] == "spoof", 20, mark,
             what="yellow's command on yellow-green")
    yel.wait(lambda e: e["k"] == "spoofed", 20)
    # ... and sent to blue's robot under yellow's login, never reaches its gateway: at priority 50
    # it would take over from blue's strategy (10) at once, as it did yellow's
    mark, spoofs = cam.mark(), yel.mark()
    yel.send("spoof blue-green 1.5")
    yel.wait(lambda e: e["k"] == "spoofed", 20, spoofs, what="the spoof's end")
    end = time.monotonic() + 0.3  # the last command's lease (200 ms) would still hold it
    cam.wait(lambda e: e["k"] == "status" and e["robot"] == "blue-green" and e["t"] > end, 10, mark)
    during = [e for e in cam.since(mark, "status") if e["robot"] == "blue-green"]
    assert len(during) > 50 and not [e for e in during if e["src"] == "spoof"], {e["src"] for e in during}


@pytest.mark.timeout(300)
def test_cutting_the_link_stops_our_robots_and_restoring_it_resumes_with_no_stale_command(lab):
    cam = lab.watch["camera"]
    ours = ("yellow-green", "yellow-pink")
    latest: dict[str, dict] = {}

    def both_driven(e: dict) -> bool:   # the newest status of each of ours: driven by its strategy
        if e["k"] == "status" and e["robot"] in ours:
            latest[e["robot"]] = e
        return all(r in latest and latest[r]["src"] == f"strategy-{r}" and moving(latest[r]) for r in ours)

    cam.wait(both_driven, 90, cam.mark(), what="both our robots driven at once")
    mark = cam.mark()
    asked = time.monotonic()
    ip("-n", lab.yel, "link", "set", lab.cut_dev, "down")
    cut_ns, cut_t = time.time_ns(), time.monotonic()   # the link is down once `ip` returns
    print(f"cut: `ip link set down` took {(cut_t - asked) * 1000:.0f} ms")
    try:
        stops = {}
        for robot in ours:   # the first status with the motors stopped
            ev = cam.wait(lambda e, r=robot: e["k"] == "status" and e["robot"] == r and e["t"] > cut_t
                          and not moving(e), 10, mark, what=f"{robot} stopped")
            stops[robot] = (ev["t"] - cut_t) * 1000
        held = time.monotonic()
        cam.wait(lambda e: e["k"] == "status" and e["t"] > held + 1.0, 10, what="a second of the cut")
        during = cam.since(mark, "status")
        blue_on = {e["src"] for e in during if e["robot"] == "blue-green" and e["t"] > cut_t + 0.5}
    finally:
        restore_ns, restore_t = time.time_ns(), time.monotonic()
        ip("-n", lab.yel, "link", "set", lab.cut_dev, "up")
    print(f"cut: stopped after {stops} ms")
    assert all(ms <= STOP_MS for ms in stops.values()), stops
    assert "strategy-blue-green" in blue_on, blue_on   # the other team played on
    back = {}
    for robot in ours:   # its strategy in control again, on a command issued after the restore
        ev = cam.wait(lambda e, r=robot: e["k"] == "status" and e["robot"] == r and e["t"] > restore_t
                      and e["src"] == f"strategy-{r}" and e["sent"] > restore_ns, 30, mark,
                      what=f"{robot} back under its strategy")
        back[robot] = (ev["t"] - restore_t) * 1000
    print(f"restored: strategies back after {back} ms")
    assert all(ms <= RESUME_MS for ms in back.values()), back
    time.sleep(1.0)
    # no command issued during the cut (older than the freshness bound once the link was back)
    # was written to a board: every write seen after the cut was sent before it or after the restore
    stale = [e for e in cam.since(mark, "status") if e["robot"] in ours and e["written"] > cut_ns
             and cut_ns < e["sent"] < restore_ns - STALE_NS]
    assert not stale, [(e["robot"], e["src"], f"sent {(e['sent'] - cut_ns) / 1e6:.0f} ms after the cut, written "
                        f"{(e['written'] - cut_ns) / 1e6:.0f} ms, the link back at {(restore_ns - cut_ns) / 1e6:.0f} ms")
                       for e in stale[:3]]


@pytest.mark.timeout(300)
def test_a_killed_and_a_hung_service_are_restarted(lab):
    cam, yel = lab.watch["camera"], lab.watch["yellow"]
    before = {m: lab.children(m) for m in lab.launchers}
    # kill -9 our attacker's strategy: its launcher starts it again, it drives again
    victim = lab.pid_of("yellow", "services.strategy", "yellow-green")
    mark = cam.mark()
    os.kill(victim, signal.SIGKILL)
    cam.wait(lambda e: e["k"] == "heartbeat" and e["service"] == "strategy" and e["instance"] == "yellow-green"
             and e["pid"] != victim, 60, mark, what="the killed strategy back")
    cam.wait(lambda e: e["k"] == "status" and e["robot"] == "yellow-green" and e["src"] == "strategy-yellow-green",
             60, mark, what="yellow-green driven again")
    # the others ran on: every other process of every machine is the one there before
    for machine, pids in before.items():
        gone = [cmd for pid, cmd in pids.items() if pid != victim and pid not in lab.children(machine)]
        assert not gone, (machine, gone)
    # even the lab router: its launcher starts it again, every session logs in again, play resumes
    router = lab.pid_of("camera", "services.router")
    mark = cam.mark()
    kill_ns = time.time_ns()
    os.kill(router, signal.SIGKILL)
    for robot in ROBOTS:   # on a command sent after the router died
        cam.wait(lambda e, r=robot: e["k"] == "status" and e["robot"] == r and e["src"] == f"strategy-{r}"
                 and e["sent"] > kill_ns, 90, mark, what=f"{robot} under its strategy after the router's restart")
    for machine, pids in before.items():
        gone = [cmd for pid, cmd in pids.items() if pid not in (victim, router) and pid not in lab.children(machine)]
        assert not gone, (machine, gone)
    # vision hangs (SIGSTOP): its heartbeat stops, the camera PC's launcher kills and restarts it
    hung = lab.pid_of("camera", "services.vision")
    os.kill(hung, signal.SIGSTOP)
    mark = yel.mark()
    try:
        cam.wait(lambda e: e["k"] == "heartbeat" and e["service"] == "vision" and e["pid"] != hung, 90,
                 cam.mark(), what="vision restarted")
    finally:
        if Path(f"/proc/{hung}").exists():
            os.kill(hung, signal.SIGCONT)
    assert "hung, killing it" in lab.log("camera")
    yel.wait(lambda e: e["k"] == "world", 60, mark, what="the world again on yellow's laptop")
