"""Vision on recording-like frames (the simulator's recording camera profile: interlaced,
washed out, colours drifting, JPEG 40), from automatic calibration only, through the service's
path (JPEG bytes decoded at half size), against ground truth over 300-frame sequences: a robot
parked in the dim corner, the ball at rest against a parked plate, fast spinning plates that
comb; a plate kept under a hot spot (washed out), robots chasing the ball."""
from __future__ import annotations

import math

import numpy as np
import pytest

from services.sim import scenes
from services.sim.camera_profile import ProfiledCamera
from services.vision.evaluate import replay, score
from services.vision.track import BALL_MAX_SPEED, ROBOT_MAX_SPEED
from venus.pitch import load_pitch

SECONDS = 10.0  # 300 frames at 30 fps


def _angle(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


@pytest.fixture(scope="module")
def pitch():
    return load_pitch(0)


@pytest.fixture(scope="module")
def camera(pitch):
    return ProfiledCamera(pitch, "recording", seed=3)


def run(pitch, camera, truths):
    shots = [camera.shoot(t, t.sim_time_s) for t in truths]
    worlds, _ = replay([s.jpeg for s in shots], [s.stamp_s for s in shots], pitch)
    return shots, worlds


@pytest.fixture(scope="module")
def parked(pitch, camera):
    truths = scenes.parked_scene(7, SECONDS, camera.dim_centre_m)
    return run(pitch, camera, truths)


@pytest.fixture(scope="module")
def washed(pitch, camera):
    # (seed 8: with the squeezed ball's physics of issue #18, the chase pins the ball in a corner,
    # hidden under two robots for five seconds, while the wall at the image's right edge, turned
    # orange by the drifting white balance, passes the adapted red box: vision took it for the
    # ball in 4 frames of 300 when the ball's centre could be up to 1.5 cm past the outline;
    # tests/vision/test_ball_edge.py is the focused case)
    truths = scenes.washed_scene(8, SECONDS, lambda t: camera.hot_spots_m(t)[0][:2])
    return run(pitch, camera, truths)


def robot(world_or_truth, rid):
    return next(r for r in world_or_truth.robots if r.robot_id == rid)


@pytest.mark.parametrize("scene", ["parked", "washed"])
def test_every_robot_every_frame_from_automatic_calibration(request, scene):
    shots, worlds = request.getfixturevalue(scene)
    s = score(worlds, [sh.truth for sh in shots])
    assert s.frames == 300
    assert s.all_four_pct >= 99.0 and s.swaps == 0 and s.misnamed_frames == 0, s
    assert s.heading_err_deg_p95 <= 8.0, s
    assert s.false_ball_pct <= 1.0, s
    assert s.ball_found_pct >= 95.0, s  # (bench/vision.py: >= 97 % over its longer held-out scenes)
    for w in worlds:  # velocities from the filter, bounded by what the pitch allows
        assert math.hypot(w.ball.vx, w.ball.vy) <= BALL_MAX_SPEED + 1e-9
        assert all(math.hypot(r.vx, r.vy) <= ROBOT_MAX_SPEED + 1e-9 for r in w.robots)


def test_a_robot_parked_in_the_dim_corner_stays_found(parked, camera):
    shots, worlds = parked
    dim = camera.dim_centre_m
    g0 = robot(shots[0].truth, "blue-green")
    assert math.hypot(g0.x - dim[0], g0.y - dim[1]) < 0.25  # it is in the dim corner
    errs = [math.hypot(robot(w, "blue-green").x - g0.x, robot(w, "blue-green").y - g0.y) for w in worlds]
    first = next(i for i, e in enumerate(errs) if e < 0.02)
    assert first <= 5  # found within the first frames (no track yet: the frame's own spots)
    assert max(errs[first:]) < 0.02 and all(not robot(w, "blue-green").ghost for w in worlds[first:])
    seen = np.mean([robot(w, "blue-green").visible for w in worlds])
    assert seen >= 0.95  # and marked seen when its spots are (its own colours looked for where it is)
    headings = [abs(math.degrees(_angle(robot(w, "blue-green").heading - g0.heading))) for w in worlds[first:]]
    assert max(headings) < 8.0  # standing still, its heading does not creep


def test_the_ball_at_rest_beside_a_plate_stays_and_is_never_its_corner(parked):
    shots, worlds = parked
    b0 = shots[0].truth.ball
    plate = robot(shots[0].truth, "yellow-pink")  # its three marker corners are pink
    assert 0.12 < math.hypot(b0.x - plate.x, b0.y - plate.y) < 0.15  # against its side
    at_rest = [(w, sh) for w, sh in zip(worlds, shots) if math.hypot(sh.truth.ball.vx, sh.truth.ball.vy) < 1e-3]
    assert len(at_rest) >= 250
    for k, (w, sh) in enumerate(at_rest):
        assert math.hypot(w.ball.x - b0.x, w.ball.y - b0.y) < 0.02, (w.ball, b0)
        if k >= 10:  # (the filter settled)
            assert math.hypot(w.ball.vx, w.ball.vy) < 0.1, w.ball
    assert sum(w.ball.visible for w, _ in at_rest) >= 0.97 * len(at_rest)


def test_fast_plates_comb_and_keep_their_identity_and_heading(parked):
    shots, worlds = parked
    for rid in ("yellow-green", "blue-pink"):  # roaming at full power, spinning
        speeds = [math.hypot(robot(sh.truth, rid).vx, robot(sh.truth, rid).vy) for sh in shots]
        spins = [abs(robot(sh.truth, rid).omega) for sh in shots]
        assert max(speeds) > 0.8 and max(spins) > 2.5  # fast enough to comb by about +-2 px and +-3 degrees
        fast = [(w, sh) for w, sh in zip(worlds, shots)
                if math.hypot(robot(sh.truth, rid).vx, robot(sh.truth, rid).vy) > 0.5]
        assert len(fast) > 60
        err = [math.hypot(robot(w, rid).x - robot(sh.truth, rid).x, robot(w, rid).y - robot(sh.truth, rid).y)
               for w, sh in fast]
        head = [abs(math.degrees(_angle(robot(w, rid).heading - robot(sh.truth, rid).heading))) for w, sh in fast]
        assert max(err) < 0.02 and np.percentile(head, 95) < 8.0 and max(head) < 20.0


def test_a_washed_out_plate_keeps_its_name_and_never_flips(washed, camera):
    shots, worlds = washed
    rid = "yellow-green"
    # it really is washed out: under the hot spot the whole time
    far = [math.hypot(robot(sh.truth, rid).x - camera.hot_spots_m(sh.stamp_s)[0][0],
                      robot(sh.truth, rid).y - camera.hot_spots_m(sh.stamp_s)[0][1]) for sh in shots]
    assert np.median(far) < 0.1
    errs = [math.hypot(robot(w, rid).x - robot(sh.truth, rid).x, robot(w, rid).y - robot(sh.truth, rid).y)
            for w, sh in zip(worlds, shots)]
    head = [abs(math.degrees(_angle(robot(w, rid).heading - robot(sh.truth, rid).heading)))
            for w, sh in zip(worlds, shots)]
    assert max(errs) < 0.02 and max(head) < 15.0 and np.percentile(head, 95) < 8.0
    turns = [abs(math.degrees(_angle(robot(b, rid).heading - robot(a, rid).heading))) for a, b in zip(worlds, worlds[1:])]
    assert max(turns) < 20.0  # no flip from one frame to the next


def test_the_chased_ball_is_never_a_plate_corner(washed):
    shots, worlds = washed
    near_plates = 0
    for w, sh in zip(worlds, shots):
        t = sh.truth
        b = w.ball
        if not (b.visible and not b.imaginary):
            continue
        near = min(math.hypot(t.ball.x - r.x, t.ball.y - r.y) for r in t.robots)
        near_plates += near < 0.2
        assert math.hypot(b.x - t.ball.x, b.y - t.ball.y) < 0.05, (w.frame_seq, b, t.ball)
    assert near_plates > 30  # the ball was often beside a plate
