"""The simulator as a service: the pure core (engine, render, referee, boards) wired to the bus.

Publishes, from schemas.keys: CAMERA_FRAME (JPEG every 1/--fps simulated seconds: --speed N times
as many a wall second), TRUTH (with every frame), REFEREE
(10 Hz), SIM_BOARD per robot (1 Hz and on change: the pty path for that robot's gateway).
Listens to SIM_CONTROL (lift / put back / place / reset / kick-off).

The camera runs beside the physics, not in its loop: when a frame is due the loop takes the
truth (the capture, stamped then), hands it to the camera thread and publishes it; the thread
renders, encodes and publishes the frame at once (`CameraThread`); the physics steps on meanwhile
and its boards are fed on time. A frame still being made when the next is due makes that one
a dropped frame (counted: `sim.frames_dropped`), never a queue.
"""
from __future__ import annotations

import logging
import queue
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from schemas import keys
from schemas.messages import CameraFrame, Hops, SimBoard, SimControl, now_ns
from services.sim.boards import Boards, BoardSpec
from services.sim.camera_profile import ProfiledCamera
from services.sim.engine import SimConfig, Simulation
from services.sim.field import Field
from services.sim.matchstate import MatchStore, default_dir
from services.sim.motors import MotorParams
from services.sim.render import RenderOptions, Renderer
from services.sim.runner import Runner
from venus.latest import LatestWorker
from venus.logs import RateLimitedLog
from venus.owner import Owned, claim_folder
from venus.pitch import load_pitch

log = logging.getLogger("venus.sim")


@dataclass
class ServiceOptions:
    pitch: int = 0
    fps: float = 30.0
    camera_id: str = "cam0"
    width: int = 640
    height: int = 480
    speed: float = 1.0
    firmware: str = "simavr"  # simavr, host or none
    elf: str | None = None
    link_dir: str | None = None
    seed: int = 0
    match_s: float = 600.0
    left_team: str = "yellow"
    render: bool = True
    jpeg_quality: int = 80
    start: bool = False  # start the match (kick-off) at once
    ideal_motors: bool = False
    battery_drain_per_s: float = 0.0
    camera_profile: str = "clean"  # or "recording" (services/sim/camera_profile.py)
    state_dir: str | None = None  # where the match is kept across restarts (default /tmp/venus-sim/<ns>)
    new_match: bool = False  # do not take up a match a simulator before this one left


class SimService:
    def __init__(self, node, opts: ServiceOptions) -> None:
        self.node = node
        self.opts = opts
        base = load_pitch(opts.pitch)
        self.pitch = base.for_resolution(opts.width, opts.height) if (opts.width, opts.height) != base.camera.size else base
        motors = MotorParams.ideal_motors() if opts.ideal_motors else MotorParams(battery_drain_per_s=opts.battery_drain_per_s)
        self.sim = Simulation(SimConfig(field=Field.from_pitch(base), motors=motors, seed=opts.seed,
                                        match_s=opts.match_s, left_team=opts.left_team), pitch=self.pitch)
        self.rng = np.random.default_rng(opts.seed + 1)
        self.renderer = Renderer(self.pitch, self.sim.world.field, RenderOptions(seed=opts.seed + 7)) if opts.render else None
        self.camera = (ProfiledCamera(self.pitch, opts.camera_profile, seed=opts.seed, field_m=self.sim.world.field)
                       if opts.render and opts.camera_profile != "clean" else None)
        self.boards: Boards | None = None
        if opts.firmware != "none":
            spec = BoardSpec(kind=opts.firmware, speed=opts.speed if opts.firmware == "host" else 1.0,
                             **({"elf": Path(opts.elf)} if opts.elf else {}))
            if not spec.available():
                raise SystemExit(f"sim: the {opts.firmware} firmware is not built (make -C firmware all)")
            link_dir = opts.link_dir or f"/tmp/venus-sim/{node.namespace.replace('/', '-')}"
            try:  # the ports of one deployment: never shared with (or cleaned up by) another simulator
                self._link_claim = claim_folder(link_dir, "simulator")
            except Owned as exc:
                raise SystemExit(f"sim: {exc}: run this one in another --namespace (or --link-dir)") from None
            self.boards = Boards(self.sim, spec, link_dir=link_dir, ratelog=node.ratelog)
        self.runner = Runner(self.sim, self.boards, speed=opts.speed)
        self.match = MatchStore(opts.state_dir or default_dir(node.namespace))
        self.controls: queue.SimpleQueue[SimControl] = queue.SimpleQueue()
        self.frame_pub = node.publisher(keys.CAMERA_FRAME, camera=opts.camera_id)
        self.truth_pub = node.publisher(keys.TRUTH)
        self.referee_pub = node.publisher(keys.REFEREE)
        self.board_pubs = {rid: node.publisher(keys.SIM_BOARD, robot=rid) for rid in self.sim.robot_ids}
        node.subscribe(keys.SIM_CONTROL, lambda msg, key: self.controls.put(msg))
        self.camera_thread = CameraThread(self._shoot, self.frame_pub, opts.camera_id, self.pitch.camera.size,
                                          node.counters, node.ratelog, prepare=self._prepare) if self.renderer is not None else None
        self._next_frame = 0.0  # simulated time of the next frame [s]
        self._next_ref = self._next_board = 0.0  # wall (monotonic) times
        self._board_state: dict[str, tuple] = {}

    # ------------------------------------------------------------------ the loop

    def run(self) -> None:
        if self.boards is not None:
            self.boards.start()
        if not self.resume_match() and self.opts.start:
            self.sim.start_match()
        self.runner.rebase()
        self._next_frame = self.sim.time_s
        if self.camera_thread is not None:
            self.camera_thread.start()
        try:
            while self.node.running:
                self.runner.tick(idle=self._idle)
        finally:
            if self.camera_thread is not None:
                self.camera_thread.stop()
            if self.boards is not None:
                self.boards.stop()

    def resume_match(self) -> bool:
        """Take up the match a simulator before this one left in this namespace (matchstate.py),
        unless --new-match; says so in the log, the counters and Referee.resumes."""
        state = None if self.opts.new_match else self.match.load()
        ref = self.sim.referee
        if state is None or not ref.take_up(state):
            return False
        self.sim.place_kickoff(ref.kickoff_team)
        self.node.counters.add("sim.match_resumed")
        log.warning("took the match back up from %s: yellow %d - blue %d, %.0f s played, %s (resumed %d time%s; "
                    "--new-match starts afresh)", self.match.path, ref.score_yellow, ref.score_blue, ref.match_time_s,
                    f"kick-off {ref.kickoff_team}" if ref.phase == "kickoff" else ref.phase, ref.resumes,
                    "" if ref.resumes == 1 else "s")
        return True

    def _idle(self, wait_s: float) -> None:
        """Between physics steps: orders, the camera, the referee, board status; then sleep."""
        deadline = time.monotonic() + wait_s
        self._apply_controls()
        now = time.monotonic()
        sim_now = self.sim.time_s
        if sim_now >= self._next_frame - 1e-9:
            # the camera runs on simulated time: a frame every 1/fps simulated seconds, so at
            # --speed N there are N * fps frames a wall second (late frames are dropped, not
            # bunched)
            self._next_frame = max(self._next_frame + 1.0 / self.opts.fps, sim_now)
            self._publish_frame()
        if now >= self._next_ref:
            self._next_ref = now + 1.0 / keys.REFEREE.rate_hz
            self.referee_pub.put(self.sim.referee_message(now_ns()))
            self.match.keep(self.sim.referee.state(), now)
        self._publish_boards(now)
        rest = deadline - time.monotonic()
        if rest > 0:
            time.sleep(rest)

    def _publish_frame(self) -> None:
        """The capture: the truth now, stamped now and published; the frame made from it by the
        camera thread."""
        stamp = now_ns()
        truth = self.sim.truth(stamp)
        if self.camera_thread is not None:  # the frame first: its latency is what vision sees
            self.camera_thread.offer(truth)
        self.truth_pub.put(truth)

    def _shoot(self, truth) -> bytes | None:
        """The frame's JPEG bytes (on the camera thread), None if it could not be encoded."""
        if self.camera is not None:  # a camera profile: its own JPEG
            return self.camera.shoot(truth, truth.sim_time_s).jpeg
        frame = self.renderer.render(truth, self.rng, reuse=True)
        ok, jpeg = cv2.imencode(".jpg", frame.image, [cv2.IMWRITE_JPEG_QUALITY, self.opts.jpeg_quality])
        return jpeg.tobytes() if ok else None

    def _prepare(self) -> None:
        """The next frame's noisy background, made while the camera waits (on its thread)."""
        if self.camera is None:
            self.renderer.prepare(self.rng)

    def _publish_boards(self, now: float) -> None:
        periodic = now >= self._next_board
        if periodic:
            self._next_board = now + 1.0 / keys.SIM_BOARD.rate_hz
        for rid, pub in self.board_pubs.items():
            b = self.boards.boards[rid] if self.boards is not None else None
            if b is None:
                msg = SimBoard(robot=rid, firmware="none")
            else:
                msg = SimBoard(robot=rid, port=b.link or b.pty, pty=b.pty, firmware=b.spec.kind, pid=b.pid,
                               alive=b.alive, client_open=b.client_open, restarts=b.restarts,
                               bad_lines=b.bad_lines, valid=bool(b.pty) and b.alive)
            state = (msg.port, msg.pty, msg.pid, msg.alive, msg.client_open, msg.restarts, msg.bad_lines)
            if periodic or self._board_state.get(rid) != state:
                self._board_state[rid] = state
                msg.stamp_ns = now_ns()
                pub.put(msg)
        if self.boards is not None and periodic:
            for rid, b in self.boards.boards.items():
                self.node.counters.add(f"board.{rid}.bad_lines", b.bad_lines - self.node.counters.get(f"board.{rid}.bad_lines"))
                self.node.counters.add(f"board.{rid}.restarts", b.restarts - self.node.counters.get(f"board.{rid}.restarts"))

    # ------------------------------------------------------------------ orders

    def _apply_controls(self) -> None:
        while True:
            try:
                c = self.controls.get_nowait()
            except queue.Empty:
                return
            try:
                apply_control(self.sim, c)
                self.node.counters.add("sim.controls")
            except (KeyError, ValueError) as exc:
                self.node.counters.add("sim.controls.rejected")
                self.node.ratelog.warning("control", "sim control %s rejected: %r", c.action, exc)


def apply_control(sim: Simulation, c: SimControl) -> None:
    """Carry out one SimControl order on the simulation (KeyError: no such robot)."""
    if c.action == "lift":
        sim.lift(c.robot)
    elif c.action == "put_back":
        sim.put_back(c.robot, c.x, c.y, c.heading)
    elif c.action == "place_robot":
        r = sim.robot(c.robot)
        sim.place_robot(c.robot, r.x if c.x is None else c.x, r.y if c.y is None else c.y,
                        r.heading if c.heading is None else c.heading)
    elif c.action == "place_ball":
        sim.place_ball(c.x or 0.0, c.y or 0.0, c.vx, c.vy)
    elif c.action == "reset":
        sim.reset()
    elif c.action == "start":
        sim.start_match(c.team)
    elif c.action == "kickoff":
        sim.referee.kickoff(c.team)
        sim.place_kickoff(c.team)
    elif c.action == "pause":
        sim.referee.pause()
    elif c.action == "resume":
        sim.referee.resume()
    else:
        raise ValueError(f"unknown action {c.action!r}")


class CameraThread:
    """The simulator's camera on a thread of its own (a venus.latest.LatestWorker): each truth
    offered is rendered, encoded (`shoot(truth) -> JPEG bytes`) and published as soon as it is
    ready, with its hops (capture stamp, publication). At most one frame is in the making; a
    truth offered meanwhile is a dropped frame (`sim.frames_dropped`). OpenCV releases the GIL
    while it draws and encodes, so the physics loop keeps its pace beside it. A frame it cannot
    make (the renderer raised) is skipped, logged (rate-limited) and counted
    (`sim.render_errors`): the physics, the truth and the referee go on, and the next frame is
    tried afresh. `prepare()`, if given, readies the next frame (what it can before its capture)
    once each frame is out, off the frames' latency (the first frame readies itself)."""

    def __init__(self, shoot, publisher, camera_id: str, size: tuple[int, int], counters, ratelog=None,
                 prepare=None) -> None:
        self.shoot = shoot
        self.prepare = prepare
        self.publisher = publisher
        self.camera_id = camera_id
        self.size = size
        self.counters = counters
        self.ratelog = ratelog or RateLimitedLog(log)
        self.seq = 0  # frames published
        self._worker = LatestWorker(self._make, "sim-camera", on_error=self._failed)

    def start(self) -> None:
        self._worker.start()

    def offer(self, truth) -> bool:
        """A frame to make of `truth` (its stamp_ns the capture); False if one is still in the making."""
        if self._worker.offer(truth):
            return True
        self.counters.add("sim.frames_dropped")
        return False

    def stop(self) -> None:
        self._worker.stop()

    def _failed(self, truth, exc: Exception) -> None:  # whatever the renderer hit, the match goes on
        self.counters.add("sim.render_errors")
        self.ratelog.warning("render", "sim: frame at %.3f s not made (%d so far): %r", truth.sim_time_s,
                             self.counters.get("sim.render_errors"), exc)
        log.debug("render traceback", exc_info=exc)

    def _make(self, truth) -> None:
        try:
            data = self.shoot(truth)
            if data is None:
                self.counters.add("sim.jpeg_errors")
                return
            w, h = self.size
            self.publisher.put(CameraFrame(stamp_ns=truth.stamp_ns, camera_id=self.camera_id, seq=self.seq, width_px=w,
                                           height_px=h, encoding="jpeg", data=data,
                                           hops=Hops(capture_ns=truth.stamp_ns, frame_published_ns=now_ns())))
            self.seq += 1
        finally:
            if self.prepare is not None:
                self.prepare()
