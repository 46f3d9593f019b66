"""Vision against ground truth: recorded frames replayed the way the service takes them, scored.

    worlds, ms = replay([shot.jpeg for shot in shots], [shot.stamp_s for shot in shots], pitch)
    s = score(worlds, [shot.truth for shot in shots])
    s.all_four_pct, s.swaps, s.heading_err_deg_p95, s.ball_found_pct, s.false_ball_pct

`replay` is the service's per-frame path from JPEG bytes (decode at 1/decode_scale, the
pipeline, the colour adaptation, the world state encoded as it goes on the bus), from
automatic calibration only unless thresholds are given; a search, when one is due, is run on
the frame decoded whole and is not timed (the service runs it in a child process). `ms` is
each frame's wall time, milliseconds.

What `score` counts (the names are bench/vision.py's):
- a robot is *found* in a frame when what vision says of it (seen this frame, or kept from
  earlier frames) is within FOUND_M of where it is, with its own identity, and not a ghost;
  `all_four_pct`: frames where all four are found;
- it is *misnamed* when vision says it is seen here but it is more than MISNAMED_M from its
  true place and within MISNAMED_M of another robot's; `swaps` counts the times a robot
  becomes misnamed;
- `heading_err_deg_p95`: over the robots found;
- `ball_found_pct`: of the frames where the ball is in the camera's sight, those where vision
  sees it within BALL_M; `false_ball_pct`: of all frames, those where vision says it sees the
  ball more than FALSE_BALL_M from it (a plate's corner, say).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import cv2
import msgspec
import numpy as np

from schemas.messages import GroundTruth, WorldState
from services.vision import autocal
from services.vision.pipeline import Vision, VisionConfig
from services.vision.sources import REDUCED
from venus.pitch import Pitch

FOUND_M = 0.02
MISNAMED_M = 0.05
BALL_M = 0.03
FALSE_BALL_M = 0.05


@dataclass
class Score:
    frames: int
    all_four_pct: float
    swaps: int
    misnamed_frames: int
    heading_err_deg_p95: float
    ball_found_pct: float
    false_ball_pct: float
    visible_pct: float  # robot-frames vision marked seen, of all robot-frames
    found_pct: dict[str, float] = field(default_factory=dict)  # per robot


def replay(jpegs: list[bytes], stamps_s: list[float], pitch: Pitch, decode_scale: int = 2,
           thresholds: dict | None = None, vision: Vision | None = None) -> tuple[list[WorldState], list[float]]:
    """Each frame through the service's path; (world states, wall ms per frame)."""
    vision = vision or Vision(VisionConfig.from_pitch(pitch, thresholds=thresholds or {}))
    auto = autocal.AutoCalibration() if not thresholds else None
    if auto is not None:  # the adaptation learns from every spot of the frame: no tracking windows
        vision.track_windows = False
    enc = msgspec.msgpack.Encoder()
    worlds, ms = [], []
    for data, t in zip(jpegs, stamps_s):
        buf = np.frombuffer(data, np.uint8)
        if auto is not None and auto.wanted():  # (in the service: the child process, off the frame loop)
            whole = cv2.imdecode(buf, cv2.IMREAD_COLOR)
            auto.apply(vision, auto.search(whole, vision.config.pitch.for_resolution(whole.shape[1], whole.shape[0])))
        t0 = time.perf_counter()
        frame = cv2.imdecode(buf, REDUCED[decode_scale])
        world = vision.process(frame, int(round(t * 1e9)), decode_scale)
        if auto is not None:
            auto.after(vision, frame)
        enc.encode(world)
        ms.append((time.perf_counter() - t0) * 1e3)
        worlds.append(world)
    return worlds, ms


def _angle(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def score(worlds: list[WorldState], truths: list[GroundTruth]) -> Score:
    n = len(worlds)
    all_four = misnamed = swaps = visible = ball_seen = ball_found = false_ball = 0
    heading: list[float] = []
    found: dict[str, int] = {}
    was_misnamed: dict[str, bool] = {}
    for w, t in zip(worlds, truths):
        mine = {r.robot_id: r for r in w.robots}
        ok = 0
        for g in t.robots:
            if g.ghost:
                continue
            r = mine[g.robot_id]
            d = math.hypot(r.x - g.x, r.y - g.y)
            good = d < FOUND_M and not r.ghost
            found[g.robot_id] = found.get(g.robot_id, 0) + good
            ok += good
            visible += r.visible
            if good:
                heading.append(abs(math.degrees(_angle(r.heading - g.heading))))
            near_other = any(math.hypot(r.x - o.x, r.y - o.y) < MISNAMED_M
                             for o in t.robots if o.robot_id != g.robot_id and not o.ghost)
            wrong = r.visible and d > MISNAMED_M and near_other
            misnamed += wrong
            swaps += wrong and not was_misnamed.get(g.robot_id, False)
            was_misnamed[g.robot_id] = wrong
        all_four += ok == sum(not g.ghost for g in t.robots)
        b, tb = w.ball, t.ball
        db = math.hypot(b.x - tb.x, b.y - tb.y)
        seen = b.visible and not b.imaginary
        if tb.visible:
            ball_seen += 1
            ball_found += seen and db < BALL_M
        false_ball += seen and db > FALSE_BALL_M
    robots = max(1, sum(sum(not g.ghost for g in t.robots) for t in truths))
    return Score(frames=n, all_four_pct=100.0 * all_four / max(1, n), swaps=swaps, misnamed_frames=misnamed,
                 heading_err_deg_p95=float(np.percentile(heading, 95)) if heading else float("nan"),
                 ball_found_pct=100.0 * ball_found / max(1, ball_seen), false_ball_pct=100.0 * false_ball / max(1, n),
                 visible_pct=100.0 * visible / robots, found_pct={k: 100.0 * v / max(1, n) for k, v in found.items()})
