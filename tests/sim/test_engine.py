"""The headless step API: the referee's goals and kick-offs, the match clock, lifting in the frame."""
from __future__ import annotations

import math

import numpy as np

from services.sim.engine import ROBOT_IDS, SimConfig, Simulation
from services.sim.motors import MotorParams
from services.sim.render import RenderOptions, render
from venus.pitch import load_pitch


def test_a_goal_is_scored_and_play_restarts_from_a_kickoff():
    sim = Simulation(SimConfig(motors=MotorParams.ideal_motors()))
    sim.start_match("yellow")
    events = sim.run(1.5)
    assert [e for _, e in events] == ["play"] and sim.referee.phase == "play"
    # a shot into the right goal, which blue defends: a goal for yellow
    f = sim.world.field
    sim.place_ball(f.half_length - 0.3, 0.05, 3.0, 0.0)
    for rid in ROBOT_IDS:
        sim.place_robot(rid, -1.0 + 0.3 * ROBOT_IDS.index(rid), -0.8)
    events = sim.run(1.0)
    assert ("goal" in [e for _, e in events])
    assert (sim.referee.score_yellow, sim.referee.score_blue) == (1, 0)
    assert sim.referee.last_goal_team == "yellow" and sim.referee.kickoff_team == "blue"
    assert sim.world.ball.x > f.half_length  # in the net during the pause
    events = sim.run(2.5)
    assert "kickoff" in [e for _, e in events]
    b = sim.world.ball
    assert math.hypot(b.x, b.y) < 1e-6 or sim.referee.phase == "play"
    poses = sim.kickoff_poses("blue")
    for rid, (x, y, h) in poses.items():
        r = sim.robot(rid)
        assert math.hypot(r.x - x, r.y - y) < 0.05
        side = 1 if rid.startswith("blue") else -1
        assert x * side > 0  # every robot in its own half
    assert min(math.hypot(x, y) for x, y, _ in poses.values()) == abs(poses["blue-green"][0])
    msg = sim.referee.message()
    assert msg.score_yellow == 1 and msg.match_time_s > 2.0 and msg.remaining_s < 600


def test_own_goal_counts_for_the_other_team_and_the_clock_ends_the_match():
    sim = Simulation(SimConfig(motors=MotorParams.ideal_motors(), match_s=5.0))
    sim.start_match()
    f = sim.world.field
    sim.run(1.2)
    sim.place_ball(-f.half_length + 0.2, 0.0, -2.0, 0.0)  # into the left goal, yellow's own
    for rid in ROBOT_IDS:
        sim.place_robot(rid, 0.5 + 0.25 * ROBOT_IDS.index(rid), 0.8)
    sim.run(0.5)
    assert (sim.referee.score_yellow, sim.referee.score_blue) == (0, 1)
    events = sim.run(6.0)
    assert events[-1][1] == "ended" and sim.referee.phase == "ended" and sim.referee.remaining_s == 0


def test_a_lifted_robot_disappears_from_the_frame():
    pitch = load_pitch(0)
    sim = Simulation(SimConfig(), pitch=pitch)
    rid = "blue-pink"
    opts = RenderOptions(noise_sigma=0.0, blur=False)
    before = render(sim.truth(), pitch, np.random.default_rng(0), opts)
    assert len([s for s in before.spots if s.robot_id == rid]) == 5
    r = sim.robot(rid)
    seen = next(t for t in sim.truth().robots if t.robot_id == rid)
    u, v = int(round(seen.px)), int(round(seen.py))
    sim.lift(rid)
    sim.run(0.1)
    after = render(sim.truth(), pitch, np.random.default_rng(0), opts)
    assert not [s for s in after.spots if s.robot_id == rid]
    patch_before = before.image[v - 12:v + 13, u - 12:u + 13].astype(int)
    patch_after = after.image[v - 12:v + 13, u - 12:u + 13].astype(int)
    assert patch_before.max(axis=2).max() > 200  # bright spots on the plate
    assert patch_after.max(axis=2).max() < 200 and patch_after.mean() > patch_before.mean()  # carpet only
    sim.put_back(rid)
    back = render(sim.truth(), pitch, np.random.default_rng(0), opts)
    assert len([s for s in back.spots if s.robot_id == rid]) == 5 and not r.lifted


def test_headless_run_is_deterministic_for_a_seed():
    def play(seed: int) -> tuple:
        sim = Simulation(SimConfig(seed=seed))
        sim.start_match()
        rng = np.random.default_rng(seed)

        def ctl(s: Simulation) -> None:
            for rid in ROBOT_IDS:
                s.drive(rid, rng.uniform(-3, 3), 80, rng.uniform(-20, 20))

        sim.run(3.0, ctl, control_hz=10)
        t = sim.truth()
        return tuple((r.x, r.y, r.heading) for r in t.robots) + ((t.ball.x, t.ball.y),)

    assert play(4) == play(4)
    assert play(4) != play(5)


def pusher(team_goal_x: dict[str, float]):
    """A crude strategy: get behind the ball on the line to the goal being attacked, then push."""
    def control(sim: Simulation) -> None:
        b = sim.world.ball
        for rid in ROBOT_IDS:
            r = sim.robot(rid)
            gx = team_goal_x[r.team]
            ax, ay = gx - b.x, 0.0 - b.y
            n = math.hypot(ax, ay) or 1.0
            bx, by = b.x - 0.16 * ax / n, b.y - 0.16 * ay / n  # behind the ball
            behind = math.hypot(r.x - bx, r.y - by) < 0.06
            tx, ty = (b.x + 0.3 * ax / n, b.y + 0.3 * ay / n) if behind else (bx, by)
            face = math.atan2(ay, ax) - r.heading
            face = (face + math.pi) % (2 * math.pi) - math.pi
            sim.drive(rid, math.atan2(ty - r.y, tx - r.x) - r.heading, 100, max(-40.0, min(40.0, 60 * face)))
    return control


def test_strategies_can_be_played_for_simulated_minutes():
    sim = Simulation(SimConfig(seed=9))
    sim.start_match()
    f = sim.world.field
    yellow_only = pusher({"yellow": f.half_length + 0.05, "blue": f.half_length + 0.05})
    for rid in ("blue-green", "blue-pink"):
        sim.lift(rid)  # an empty-net exercise: yellow attacks the right goal
    events = sim.run(180.0, yellow_only, control_hz=30)
    goals = [e for _, e in events if e == "goal"]
    assert sim.referee.score_yellow == len(goals) >= 2
    assert sim.referee.score_blue == 0
    assert [e for _, e in events].count("kickoff") >= len(goals) - 1
    assert abs(sim.referee.match_time_s - 180.0 + 2.0 * len(goals)) < 2.0 * len(goals) + 0.1


def _only(sim: Simulation, rid: str) -> None:
    for other in ROBOT_IDS:
        if other != rid:
            sim.lift(other)


def test_the_truth_marks_a_ball_hidden_under_a_robot_and_keeps_its_position():
    pitch = load_pitch(0)
    sim = Simulation(SimConfig(), pitch=pitch)
    rid = ROBOT_IDS[0]
    _only(sim, rid)
    sim.place_robot(rid, 0.5, 0.3, 0.4)
    sim.place_ball(-0.5, -0.3)
    assert sim.truth().ball.visible
    # straight under the plate (as if it had been pushed there): hidden, exact position kept
    sim.place_ball(0.51, 0.29)
    t = sim.truth()
    assert not t.ball.visible and (t.ball.x, t.ball.y) == (0.51, 0.29)
    # touching the robot's side away from the camera, far from the middle: the robot's top hides
    # it; touching the side facing the camera: seen
    cam = pitch.camera.centre_m[:2]
    rx, ry = 1.0, 0.7
    away = np.array([rx, ry]) - cam
    away /= np.linalg.norm(away)
    sim.place_robot(rid, rx, ry, math.atan2(away[1], away[0]))  # a face square to the camera
    for sign, visible in ((1.0, False), (-1.0, True)):
        bx, by = np.array([rx, ry]) + sign * away * (0.10 + 0.026)
        sim.place_ball(float(bx), float(by))
        t = sim.truth()
        assert t.ball.visible is visible and (t.ball.x, t.ball.y) == (float(bx), float(by)), sign
    # a lifted robot hides nothing and is marked a ghost, not visible, in the truth
    sim.place_ball(0.51 + 0.5, 0.7)
    sim.place_robot(rid, 0.51 + 0.5, 0.7, 0.0)
    assert not sim.truth().ball.visible
    sim.lift(rid)
    t = sim.truth()
    me = next(r for r in t.robots if r.robot_id == rid)
    assert t.ball.visible and me.ghost and not me.visible
    assert all(r.ghost and not r.visible for r in t.robots)
    sim.put_back(rid)
    me = next(r for r in sim.truth().robots if r.robot_id == rid)
    assert me.visible and not me.ghost and not sim.truth().ball.visible


def test_the_truth_and_the_frame_agree_on_whether_the_ball_is_seen():
    """Random balls around random robots: the ball's colour is at its pixel exactly when the
    truth says the camera sees it (cases within a few millimetres of an edge left out)."""
    pitch = load_pitch(0)
    opts = RenderOptions(noise_sigma=0.0, blur=False)
    rng = np.random.default_rng(5)
    sim = Simulation(SimConfig(), pitch=pitch)
    f = sim.world.field
    seen = hidden = 0
    for _ in range(150):
        for rid in ROBOT_IDS:
            sim.place_robot(rid, rng.uniform(-f.half_length + 0.12, f.half_length - 0.12),
                            rng.uniform(-f.half_width + 0.12, f.half_width - 0.12), rng.uniform(-math.pi, math.pi))
        r = sim.robot(ROBOT_IDS[int(rng.integers(4))])
        d, a = rng.uniform(0.0, 0.2), rng.uniform(-math.pi, math.pi)
        bx, by = r.x + d * math.cos(a), r.y + d * math.sin(a)
        if not sim.world.on_pitch(bx, by):
            continue
        verdicts = set()
        for ox, oy in ((0, 0), (0.004, 0), (-0.004, 0), (0, 0.004), (0, -0.004)):
            sim.place_ball(bx + ox, by + oy)
            verdicts.add(sim.truth().ball.visible)
        if len(verdicts) > 1:
            continue  # on an edge
        sim.place_ball(bx, by)
        t = sim.truth()
        img = render(t, pitch, np.random.default_rng(0), opts).image
        b, g, rr = (int(v) for v in img[int(round(t.ball.py)), int(round(t.ball.px))])
        red = rr > 120 and rr > 2 * g and rr > 2 * b
        assert red is t.ball.visible, (bx, by, (b, g, rr))
        seen += t.ball.visible
        hidden += not t.ball.visible
    assert seen > 20 and hidden > 20


def test_lack_of_progress_moves_a_ball_the_camera_cannot_see_to_the_nearest_free_neutral_spot():
    """bench/match.py played 0-0 for ten minutes: the ball came to rest against the top wall
    near the centre line, just outside the camera's view, and no strategy could find it. A
    lab's referee calls lack of progress there; the simulator's does too, after NO_PROGRESS_S."""
    from services.sim.referee import NO_PROGRESS_S, PROGRESS_M

    pitch = load_pitch(0)
    sim = Simulation(SimConfig(motors=MotorParams.ideal_motors()), pitch=pitch)
    sim.start_match("yellow")
    sim.run(1.5)  # the kick-off over: play
    f = sim.world.field
    for i, rid in enumerate(ROBOT_IDS):  # the robots stand still, off every neutral spot
        sim.place_robot(rid, -1.0 + 0.65 * i, -0.85)
    stuck = (-0.13, f.half_width - 0.025)  # where the match's ball sat, 2.5 cm from the wall
    sim.place_ball(*stuck)
    truth = sim.truth(1)
    assert not render(truth, pitch, np.random.default_rng(0)).spots[0].visible  # out of the camera's view
    events = [e for _, e in sim.run(NO_PROGRESS_S - 0.5)]
    assert "no_progress" not in events and math.hypot(sim.world.ball.x - stuck[0], sim.world.ball.y - stuck[1]) < PROGRESS_M
    events = [(t, e) for t, e in sim.run(1.0)]
    assert [e for _, e in events] == ["no_progress"] and sim.referee.no_progress_calls == 1
    spot = (sim.world.ball.x, sim.world.ball.y)
    spots = sim.neutral_spots()
    assert spot in spots and spot == min(spots, key=lambda p: math.hypot(p[0] - stuck[0], p[1] - stuck[1]))
    assert sim.referee.phase == "play" and (sim.referee.score_yellow, sim.referee.score_blue) == (0, 0)
    # a robot standing on the nearest spot: the next nearest free one instead
    sim.place_robot("blue-pink", *spot)
    sim.place_ball(*stuck)
    sim.run(NO_PROGRESS_S + 0.5)
    now = (sim.world.ball.x, sim.world.ball.y)
    assert now in spots and now != spot and sim.referee.no_progress_calls == 2


def test_a_ball_in_play_moving_about_is_never_called_for_lack_of_progress():
    from services.sim.referee import NO_PROGRESS_S, Referee

    ref = Referee()
    ref.start()
    ref.update(1.5, None, (0.0, 0.0))  # kick-off -> play
    events = [ref.update(0.005, None, (0.5 * math.sin(i * 0.005), 0.0)) for i in range(int(3 * NO_PROGRESS_S / 0.005))]
    assert "no_progress" not in events and ref.phase == "play"
    events = [ref.update(0.005, None, (0.3, 0.2)) for _ in range(int(NO_PROGRESS_S / 0.005) + 2)]
    assert events.count("no_progress") == 1
    ref.pause()  # a paused match is never called
    assert all(ref.update(0.005, None, (0.3, 0.2)) is None for _ in range(int(2 * NO_PROGRESS_S / 0.005)))
