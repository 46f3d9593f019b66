"""Physics invariants over seeded random scenes, and the mechanisms: drive, encoders, grabber,
light sensor, lifting, goals."""
from __future__ import annotations

import math

import numpy as np
import pytest

from services.sim.engine import ROBOT_IDS, SimConfig, Simulation
from services.sim.motors import COUNTS_PER_M, MotorParams, body_twist, spec_powers, wheel_speeds_for
from services.sim.physics import ARM_LENGTH, BALL_RADIUS, MOUTH_HALF, ROBOT_HALF, ROBOT_RADIUS

SEEDS = range(8)


def random_scene(seed: int, motors: MotorParams | None = None) -> Simulation:
    sim = Simulation(SimConfig(seed=seed, motors=motors or MotorParams()))
    rng = np.random.default_rng(seed)
    f = sim.world.field
    placed: list[tuple[float, float]] = []
    for rid in ROBOT_IDS:
        while True:
            x, y = rng.uniform(-f.half_length + 0.15, f.half_length - 0.15), rng.uniform(-f.half_width + 0.15, f.half_width - 0.15)
            if all(math.hypot(x - a, y - b) > 2 * ROBOT_RADIUS + 0.02 for a, b in placed):
                break
        placed.append((x, y))
        sim.place_robot(rid, x, y, rng.uniform(-math.pi, math.pi))
    while True:
        bx, by = rng.uniform(-f.half_length + 0.05, f.half_length - 0.05), rng.uniform(-f.half_width + 0.05, f.half_width - 0.05)
        if all(math.hypot(bx - a, by - b) > 0.2 for a, b in placed):
            break
    speed, ang = rng.uniform(0.5, 4.0), rng.uniform(-math.pi, math.pi)
    sim.place_ball(bx, by, speed * math.cos(ang), speed * math.sin(ang))
    return sim


def on_pitch(sim: Simulation, x: float, y: float, margin: float = 1e-6) -> bool:
    f = sim.world.field
    if abs(x) <= f.half_length - BALL_RADIUS + margin and abs(y) <= f.half_width - BALL_RADIUS + margin:
        return True
    return abs(x) <= f.half_length + f.goal_depth - BALL_RADIUS + margin and abs(y) <= f.goal_half - BALL_RADIUS + margin


def angle_diff(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


@pytest.mark.parametrize("seed", SEEDS)
def test_ball_and_robots_stay_on_the_pitch_under_random_play(seed):
    sim = random_scene(seed)
    rng = np.random.default_rng(100 + seed)
    f = sim.world.field

    def controller(s: Simulation) -> None:
        for rid in ROBOT_IDS:
            if rng.random() < 0.2:
                s.drive(rid, rng.uniform(-math.pi, math.pi), 100, rng.uniform(-40, 40))
            if rng.random() < 0.05:
                s.grabber(rid, bool(rng.random() < 0.5))
        if rng.random() < 0.05 and s.world.ball.held_by is None:
            b = s.world.ball
            b.vx, b.vy = rng.uniform(-4, 4), rng.uniform(-4, 4)

    for _ in range(40):
        sim.run(0.25, controller, control_hz=10)
        b = sim.world.ball
        assert on_pitch(sim, b.x, b.y), (b, sim.time_s)
        active = [r for r in sim.world.robots if not r.lifted]
        for r in active:
            assert abs(r.x) < f.half_length and abs(r.y) < f.half_width
        for i, a in enumerate(active):
            for c in active[i + 1:]:
                assert math.hypot(a.x - c.x, a.y - c.y) > 2 * ROBOT_RADIUS - 0.03


@pytest.mark.parametrize("seed", SEEDS)
def test_ball_energy_never_grows_among_resting_robots(seed):
    sim = random_scene(seed)
    for rid in ROBOT_IDS:
        sim.robot(rid).drive.grabber = 1.0  # open: nothing holds the ball
    energy = sim.world.energy()
    assert energy > 0
    for _ in range(2000):
        sim.step()
        e = sim.world.energy()
        assert e <= energy + 1e-12, (sim.time_s, e, energy)
        assert on_pitch(sim, sim.world.ball.x, sim.world.ball.y)
        energy = e
    assert energy < 1e-9 or sim.world.ball.speed < 4.0  # friction has been at work


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("motors", ["real", "ideal"])
def test_spec_matrix_powers_move_the_robot_in_that_direction(seed, motors):
    rng = np.random.default_rng(seed)
    params = MotorParams() if motors == "real" else MotorParams.ideal_motors()
    for k in range(6):
        sim = Simulation(SimConfig(seed=seed * 10 + k, motors=params))
        for rid in ROBOT_IDS[1:]:
            sim.lift(rid)
        sim.place_ball(1.3, 1.0)
        rid = ROBOT_IDS[0]
        heading, direction = rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi)
        sim.place_robot(rid, 0.0, 0.0, heading)
        sim.set_powers(rid, spec_powers(direction))
        sim.run(0.6)
        r = sim.robot(rid)
        moved = math.atan2(r.y, r.x)
        assert math.hypot(r.x, r.y) > 0.2
        # real motors: a dead band and a 2 % spread between motors cost a few degrees
        tolerance = 5.0 if motors == "real" else 0.5
        assert angle_diff(moved, heading + direction) < math.radians(tolerance), (motors, direction, moved)


def test_wheel_kinematics_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(50):
        twist = rng.uniform(-1, 1, 3)
        assert np.allclose(body_twist(wheel_speeds_for(*twist)), twist)
    # the spec's powers for straight ahead: all four wheels at equal speed, no turn
    assert spec_powers(0.0) == [100, -100, -100, 100]
    fx, fy, w = body_twist([1, -1, -1, 1])
    assert fx > 0 and abs(fy) < 1e-12 and abs(w) < 1e-12


def test_encoders_count_wheel_travel():
    sim = Simulation(SimConfig(motors=MotorParams.ideal_motors()))
    rid = ROBOT_IDS[0]
    sim.place_robot(rid, -0.5, 0.0, 0.0)
    sim.take_encoder_counts(rid)
    sim.set_powers(rid, spec_powers(0.0, 50))
    total = np.zeros(5)
    for _ in range(100):
        sim.step()
        total += sim.take_encoder_counts(rid)
    dist = sim.robot(rid).x + 0.5
    expected = dist * math.cos(math.pi / 4) * COUNTS_PER_M  # each wheel rolls at 45 degrees
    assert np.allclose(np.abs(total[:4]), expected, atol=2)
    assert list(np.sign(total[:4])) == [1, -1, -1, 1] and total[4] == 0


def test_motor_spread_acceleration_and_dead_band():
    sim = Simulation(SimConfig(seed=5))
    drive = sim.robot(ROBOT_IDS[0]).drive
    assert len(set(drive.gain)) == 4  # no two motors alike
    drive.set_powers([100, 100, 100, 100])
    drive.step(0.01)
    assert 0 < drive.speed[0] <= 0.05  # acceleration-limited
    drive.stop_all()
    for _ in range(100):
        drive.step(0.01)
    assert drive.speed == [0.0] * 4
    drive.set_powers([5, 5, 5, 5])
    drive.step(0.1)
    assert drive.speed == [0.0] * 4  # inside the dead band


def grab_scene() -> tuple[Simulation, str]:
    sim = Simulation(SimConfig(motors=MotorParams.ideal_motors()))
    rid = ROBOT_IDS[0]
    for other in ROBOT_IDS[1:]:
        sim.lift(other)
    sim.place_robot(rid, -0.4, 0.3, 0.0)
    sim.place_ball(-0.2, 0.3)
    return sim, rid


def test_grab_hold_and_spin_kick():
    sim, rid = grab_scene()
    sim.grabber(rid, opening=True)
    sim.run(0.5)
    sim.drive(rid, 0.0, 30)
    sim.run(0.5)
    assert sim.world.ball_in_grabber(sim.robot(rid))
    sim.grabber(rid, opening=False)  # close while still pushing, as the original's grab did
    sim.run(0.5)
    sim.set_powers(rid, [0, 0, 0, 0])
    assert sim.truth().grabbing == [rid]
    assert sim.light_reading(rid) > 150
    sim.drive(rid, 0.0, 60)  # carries the ball along
    sim.run(0.5)
    r, b = sim.robot(rid), sim.world.ball
    assert math.hypot(b.x - r.x, b.y - r.y) < 0.2
    sim.spin(rid, 100)
    sim.run(0.3)
    sim.grabber(rid, opening=True)
    sim.run(0.3)
    assert sim.truth().grabbing == []
    assert sim.world.ball.speed > 0.8  # the spin kick


def test_closed_grabber_blocks_the_ball_and_open_lets_it_in():
    sim, rid = grab_scene()
    sim.place_ball(-0.1, 0.3, -1.0, 0.0)
    sim.run(0.6)
    assert sim.world.ball.x > -0.4 + 0.1 + 0.07 + 0.02  # bounced off the closed arms
    sim, rid = grab_scene()
    sim.robot(rid).drive.grabber = 1.0
    sim.place_ball(-0.1, 0.3, -0.6, 0.0)
    sim.run(0.6)
    assert sim.world.ball_in_grabber(sim.robot(rid))


def test_light_sensor_sometimes_sees_a_white_line_as_the_ball():
    sim, rid = grab_scene()
    sim.place_ball(1.0, -0.8)
    sim.place_robot(rid, -0.12, 0.3, 0.0)  # the sensor over the halfway line
    assert sim.world.sensor_on_line(sim.robot(rid))
    on_line = [sim.light_reading(rid) for _ in range(300)]
    sim.place_robot(rid, -0.4, 0.3, 0.0)
    carpet = [sim.light_reading(rid) for _ in range(300)]
    threshold = 150
    assert 0.02 < np.mean(np.array(on_line) > threshold) < 0.6
    assert max(carpet) < threshold


def test_a_lifted_robot_touches_nothing_and_comes_back():
    sim, rid = grab_scene()
    sim.robot(rid).drive.grabber = 1.0
    sim.lift(rid)
    sim.place_ball(-0.1, 0.3, -1.5, 0.0)
    sim.run(0.5)
    assert sim.world.ball.x < -0.5  # rolled straight through where the robot was
    truth = sim.truth()
    ghost = next(r for r in truth.robots if r.robot_id == rid)
    assert ghost.ghost and not ghost.visible
    sim.put_back(rid, 0.5, -0.3, 1.0)
    r = sim.robot(rid)
    assert not r.lifted and (r.x, r.y, r.heading) == (0.5, -0.3, 1.0)


def ball_depth(r, b) -> float:
    """How far the ball reaches into a robot's solid parts [m] (the chassis, and the closed
    grabber); positive: inside."""
    lx, ly = r.to_local(b.x, b.y)
    boxes = [(-ROBOT_HALF, ROBOT_HALF, -ROBOT_HALF, ROBOT_HALF)]
    if r.grabber_closed:
        boxes.append((ROBOT_HALF, ROBOT_HALF + ARM_LENGTH, -MOUTH_HALF - 0.015, MOUTH_HALF + 0.015))
    worst = -1.0
    for x0, x1, y0, y1 in boxes:
        d = math.hypot(lx - max(x0, min(x1, lx)), ly - max(y0, min(y1, ly)))
        if x0 < lx < x1 and y0 < ly < y1:
            d = -min(lx - x0, x1 - lx, ly - y0, y1 - ly)
        worst = max(worst, BALL_RADIUS - d)
    return worst


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("play", ["chase", "ram"])
def test_robots_never_overlap_and_the_ball_is_never_inside_a_robot_at_full_speed(seed, play):
    """Every robot at full power after the ball (or half of them ramming the others), spinning
    now and then, grabbers working, the ball kicked up to 6 m/s: checked after every step."""
    sim = random_scene(seed)
    rng = np.random.default_rng(500 + seed)
    worst_rr = worst_ball = 0.0
    for i in range(3000):
        if i % 6 == 0:
            b = sim.world.ball
            for k, rid in enumerate(ROBOT_IDS):
                r = sim.robot(rid)
                target = b if play == "chase" or k % 2 else sim.robot(ROBOT_IDS[(k + 1) % 4])
                d = math.atan2(target.y - r.y, target.x - r.x) - r.heading + rng.normal(0, 0.3)
                sim.drive(rid, d, 100, rng.uniform(-60, 60) if rng.random() < 0.3 else 0)
                if rng.random() < 0.02:
                    sim.grabber(rid, bool(rng.random() < 0.5))
            if rng.random() < 0.01 and b.held_by is None:
                a, sp = rng.uniform(-math.pi, math.pi), rng.uniform(1, 6)
                b.vx, b.vy = sp * math.cos(a), sp * math.sin(a)
        sim.step()
        robots, b = sim.world.robots, sim.world.ball
        for j, a in enumerate(robots):
            for c in robots[j + 1:]:
                worst_rr = max(worst_rr, 2 * ROBOT_RADIUS - math.hypot(a.x - c.x, a.y - c.y))
        for r in robots:
            if b.held_by != r.robot_id:
                worst_ball = max(worst_ball, ball_depth(r, b))
        assert sim.world.on_pitch(b.x, b.y) and sim.world._ball_wall_overlap()[0] < 1e-3
    assert worst_rr < 0.001, worst_rr
    assert worst_ball < 0.001, worst_ball


def test_a_robot_pushing_another_shares_its_momentum_and_a_wall_stops_both():
    sim = Simulation(SimConfig(motors=MotorParams.ideal_motors()))
    a, b = sim.robot(ROBOT_IDS[0]), sim.robot(ROBOT_IDS[1])
    for rid in ROBOT_IDS[2:]:
        sim.lift(rid)
    sim.place_ball(0.0, -0.9)
    sim.place_robot(a.robot_id, -0.9, 0.0, 0.0)
    sim.place_robot(b.robot_id, -0.5, 0.0, 0.0)
    sim.drive(a.robot_id, 0.0, 100)
    free = None
    pushing = 0
    while b.x < 0.6 and sim.time_s < 5:
        sim.step()
        fx, fy, _ = body_twist(a.drive.speed)
        if math.hypot(a.x - b.x, a.y - b.y) < 2 * ROBOT_RADIUS + 1e-3:
            pushing += 1
            # equal and opposite pushes: the pair moves with all of a's drive between them
            assert math.isclose(a.vx + b.vx, fx, rel_tol=1e-6, abs_tol=1e-6)
            assert abs(a.vy + b.vy - fy) < 1e-6
            assert math.hypot(a.x - b.x, a.y - b.y) > 2 * ROBOT_RADIUS - 1e-3
        free = fx
    assert pushing > 100 and math.isclose(b.vx, free / 2, rel_tol=1e-3)  # together at half speed
    # against the far wall both stop, still apart
    sim.run(1.5)
    assert abs(a.vx) < 1e-6 and abs(b.vx) < 1e-6
    assert math.hypot(a.x - b.x, a.y - b.y) > 2 * ROBOT_RADIUS - 1e-3


def test_a_ball_pinned_against_a_wall_stops_the_robot_driving_into_it():
    sim = Simulation(SimConfig(motors=MotorParams.ideal_motors()))
    rid = ROBOT_IDS[0]
    for other in ROBOT_IDS[1:]:
        sim.lift(other)
    f = sim.world.field
    r = sim.robot(rid)
    sim.place_robot(rid, 0.3, f.half_width - 0.35, math.pi / 2 + 0.6)  # its side, not its mouth, leads
    sim.place_ball(0.3, f.half_width - 0.12)
    sim.drive(rid, -0.6, 80)  # straight up the pitch
    for _ in range(400):
        sim.step()
        assert ball_depth(r, sim.world.ball) < 0.001
        assert on_pitch(sim, sim.world.ball.x, sim.world.ball.y, margin=1e-3)
    b = sim.world.ball
    assert b.y > f.half_width - BALL_RADIUS - 0.002  # pushed up to the wall
    assert abs(r.vy) < 0.05 and r.y < f.half_width - 2 * BALL_RADIUS - ROBOT_HALF + 0.01  # and held there


@pytest.mark.parametrize("seed", range(3))
def test_a_ball_crushed_into_a_corner_against_a_grabber_stays_out_of_every_robot(seed):
    """The jam: one robot in a corner with its grabber closed and its side to the pocket where
    the ball is, three more driving at the ball (jittered per seed). The robots cannot all give
    way, so the ball is squeezed out along the robots and walls; it never ends up inside one."""
    sim = Simulation(SimConfig(seed=seed))
    f = sim.world.field
    hl, hw = f.half_length, f.half_width
    rng = np.random.default_rng(700 + seed)

    def jitter() -> float:
        return float(rng.normal(0, 0.004)) if seed else 0.0

    corner, above, behind, beside = ROBOT_IDS[1], ROBOT_IDS[2], ROBOT_IDS[0], ROBOT_IDS[3]
    poses = {corner: (hl - 0.1243, -hw + 0.1243, 0.288), above: (hl - 0.1127, -hw + 0.3453, 0.137),
             behind: (hl - 0.3318, -hw + 0.325, -1.952), beside: (hl - 0.3435, -hw + 0.105, 0.02)}
    for rid, (x, y, h) in poses.items():
        sim.place_robot(rid, x + jitter(), y + jitter(), h + 10 * jitter())
    assert sim.robot(corner).grabber_closed
    sim.place_ball(hl - 0.027 + jitter(), -hw + 0.231 + jitter())
    worst = 0.0
    for i in range(600):
        if i % 6 == 0:
            b = sim.world.ball
            for rid in ROBOT_IDS:
                r = sim.robot(rid)
                sim.drive(rid, math.atan2(b.y - r.y, b.x - r.x) - r.heading + rng.normal(0, 0.2), 100,
                          rng.uniform(-30, 30))
        sim.step()
        b = sim.world.ball
        for r in sim.world.robots:
            if b.held_by != r.robot_id:
                worst = max(worst, ball_depth(r, b))
        assert on_pitch(sim, b.x, b.y, margin=1e-3)
    assert worst < 0.001, worst
