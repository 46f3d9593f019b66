"""Issue #18, 1: the simulator crashed mid-match. A ball squeezed between two robots at full
power shot out at about 3.3 m/s, the renderer raised IndexError in render._motion_blur, the
launcher restarted the simulator and the score went back to 0-0.

Here: seeded scenes squeezing the ball between two robots at full power, stepped with rendering
on (the smear: tests/sim/test_render.py; the service's frame path and the restart:
tests/sim/test_restart.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from services.sim.engine import SimConfig, Simulation
from services.sim.motors import MotorParams, body_twist
from services.sim.physics import BALL_ROBOT_E, ROBOT_CORNER, ARM_LENGTH
from services.sim.render import RenderOptions, Renderer
from venus.pitch import load_pitch

SURFACE_REACH = ROBOT_CORNER + ARM_LENGTH  # no point of a robot is farther from its centre [m]


def squeeze(seed: int, pitch, steps: int = 600, frame_every: int = 7):
    """Two robots on either side of the ball, slightly off line, each driving at the ball at full
    power and turning at random; a frame drawn every `frame_every` steps. Returns the ball's top
    speed, the robots' fastest surface speed, and the world."""
    rng = np.random.default_rng(seed)
    sim = Simulation(SimConfig(motors=MotorParams(), seed=seed), pitch=pitch)
    renderer = Renderer(pitch, sim.world.field, RenderOptions(seed=7))
    a, b, *others = sim.robot_ids
    for rid in others:
        sim.lift(rid)
    x0, y0 = rng.uniform(-0.8, 0.8), rng.uniform(-0.5, 0.5)
    ang, off, gap = rng.uniform(-math.pi, math.pi), rng.uniform(-0.06, 0.06), 0.275
    sim.place_ball(x0, y0)
    sim.place_robot(a, x0 - gap * math.cos(ang) - off * math.sin(ang), y0 - gap * math.sin(ang) + off * math.cos(ang),
                    ang + rng.uniform(-0.3, 0.3))
    sim.place_robot(b, x0 + gap * math.cos(ang), y0 + gap * math.sin(ang), ang + math.pi + rng.uniform(-0.3, 0.3))
    for rid in (a, b):
        sim.robot(rid).drive.grabber = float(rng.uniform(0, 1))
    ball_top = surface_top = 0.0
    for i in range(steps):
        for rid in (a, b):
            me, ball = sim.robot(rid), sim.world.ball
            towards = math.remainder(math.atan2(ball.y - me.y, ball.x - me.x) - me.heading, math.tau)
            sim.drive(rid, towards, 100, turn=float(rng.uniform(-30, 30)))
        sim.step()
        ball_top = max(ball_top, sim.world.ball.speed)
        for rid in (a, b):  # what the wheels drive the surface at, whatever the contacts let through
            vx, vy, w = body_twist(sim.robot(rid).drive.speed)
            surface_top = max(surface_top, math.hypot(vx, vy) + abs(w) * SURFACE_REACH)
        if i % frame_every == 0:
            frame = renderer.render(sim.truth(), rng)
            assert frame.image.shape == (480, 640, 3)
    return ball_top, surface_top, sim.world


@pytest.fixture(scope="module")
def pitch():
    return load_pitch(0)


@pytest.mark.parametrize("seed", range(6))
def test_a_ball_squeezed_between_two_robots_at_full_power_leaves_at_a_bounded_speed(seed, pitch):
    """It used to leave at 3.2-3.9 m/s in these scenes (bouncing elastically between two closing
    robots 5 ms apart, gaining ~0.1 m/s a step). Now it is bounded as a ball between paddles
    no faster than u is: impacts with restitution e give at most (1 + e) / (1 - e) u (the fixed
    point of v -> e v + (1 + e) u), u the fastest surface the wheels drive; and under 2 m/s."""
    ball_top, surface_top, world = squeeze(seed, pitch)
    assert world.squeezed_steps > 0  # the scene does squeeze the ball
    assert ball_top <= (1 + BALL_ROBOT_E) / (1 - BALL_ROBOT_E) * surface_top, (ball_top, surface_top)
    assert ball_top < 2.0
    for r in world.robots:  # and the contact invariants hold at the end of it
        if not r.lifted:
            assert world.ball_overlap(r, world.ball.x, world.ball.y)[0] < 1e-3
