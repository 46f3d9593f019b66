"""venus/fields.py: every force is minus the numerical gradient of its potential; the axial
formula is the integral of 1/r^2 along the segment; each law has the sign and shape of 3.4.2."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from venus import fields as F

HL, HW = 1.3705, 1.035
RNG = np.random.default_rng(7)


def numerical_gradient(fn, p, h=1e-6):
    """Central differences of a potential fn((N, 2)) -> (N,) at each point of p (N, 2)."""
    g = np.zeros_like(p)
    for k in range(2):
        dp = np.zeros(2)
        dp[k] = h
        g[:, k] = (fn(p + dp) - fn(p - dp)) / (2 * h)
    return g


def assert_force_is_minus_gradient(field, p, rtol=1e-5, atol=1e-7):
    u, f = field(p)
    assert u.shape == p.shape[:-1] and f.shape == p.shape
    g = numerical_gradient(lambda q: field(q)[0], p)
    np.testing.assert_allclose(f, -g, rtol=rtol, atol=atol * max(1.0, float(np.abs(f).max())))


def spread(n, half_x=HL + 0.3, half_y=HW + 0.3):
    return np.column_stack((RNG.uniform(-half_x, half_x, n), RNG.uniform(-half_y, half_y, n)))


# --------------------------------------------------------------------------- gradients


def test_walls_force_is_minus_gradient_inside_and_outside():
    p = spread(400)
    p = p[(np.abs(np.abs(p[:, 0]) - HL) > 1e-3) & (np.abs(np.abs(p[:, 1]) - HW) > 1e-3)]
    assert_force_is_minus_gradient(lambda q: F.walls(q, HL, HW, 0.0004, 0.02), p)


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_penalty_box_force_is_minus_gradient_in_each_region(side):
    front, half = side * (HL - 0.786), 0.604
    p = spread(600)
    x_rel = side * (p[:, 0] - front)
    clear = (np.abs(x_rel) > 1e-3) & (np.abs(np.abs(p[:, 1]) - half) > 1e-3)  # off the region seams
    assert_force_is_minus_gradient(lambda q: F.penalty_box(q, front, half, side, 0.0004, 0.02), p[clear])


@pytest.mark.parametrize("radius,amp", [(0.0, -0.36), (0.11, 0.02)])
def test_radial_force_is_minus_gradient(radius, amp):
    centres = np.array([[0.2, -0.1], [-0.5, 0.4], [0.9, 0.6]])
    p = spread(300)
    dist = np.min(np.linalg.norm(p[:, None, :] - centres, axis=-1), axis=1)
    p = p[np.abs(dist - radius) > 1e-3]
    assert_force_is_minus_gradient(lambda q: F.radial(q, centres, amp, 0.02, radius), p)


def test_axial_and_shadow_forces_are_minus_gradients():
    a = np.array([[-0.6, -0.3], [0.4, 0.5]])
    b = np.array([[0.5, 0.2], [0.4, -0.5]])
    p = spread(300)
    assert_force_is_minus_gradient(lambda q: F.axial(q, a, b, np.array([-2.0, 1.5]), 0.02), p)
    assert_force_is_minus_gradient(lambda q: F.shadow(q, [[-1.3, 0.0], [0.0, 0.9]], [[0.0, 0.1], [0.3, 0.2]],
                                                      8.2, 1.0, 0.05), p)


# --------------------------------------------------------------------------- the axial formula


def test_axial_is_the_integral_of_inverse_square_along_the_segment():
    """Potential: the integral of 1/r over the segment; force: the integral of the 1/r^2 force
    (along the unit vector from each source point), both by scipy's quad, no softening."""
    a, b = np.array([-0.4, 0.3]), np.array([0.7, -0.2])
    length = float(np.linalg.norm(b - a))
    for p in ([0.1, 0.6], [1.2, -0.5], [-0.9, 0.3], [0.2, 0.04], [0.0, -1.0]):
        p = np.asarray(p, dtype=float)

        def source(s):
            return a + (b - a) * (s / length)

        u_num = integrate.quad(lambda s: 1.0 / np.linalg.norm(p - source(s)), 0, length, limit=200)[0]
        f_num = [integrate.quad(lambda s, k=k: (p - source(s))[k] / np.linalg.norm(p - source(s)) ** 3,
                                0, length, limit=200)[0] for k in range(2)]
        u, f = F.axial(p, a, b, 1.0, 0.0)
        assert u == pytest.approx(u_num, rel=1e-7)
        np.testing.assert_allclose(f, f_num, rtol=1e-6, atol=1e-9)


def test_axial_matches_the_sections_formula_in_the_segment_frame():
    """Rotate so the segment lies on the x axis: with d the perpendicular distance and a, b the
    parallel distances to the ends, F = (1/sqrt(b^2+d^2) - 1/sqrt(a^2+d^2),
    b/(d sqrt(b^2+d^2)) + a/(d sqrt(a^2+d^2)))."""
    theta = 0.7
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    x1, x2 = -0.3, 0.9
    for x, d in ((0.2, 0.3), (1.5, 0.1), (-1.0, 0.8), (0.5, 0.02)):
        a_, b_ = x - x1, x2 - x
        expected = np.array([1 / math.hypot(b_, d) - 1 / math.hypot(a_, d),
                             b_ / (d * math.hypot(b_, d)) + a_ / (d * math.hypot(a_, d))])
        u, f = F.axial(rot @ [x, d], rot @ [x1, 0.0], rot @ [x2, 0.0], 1.0, 0.0)
        np.testing.assert_allclose(rot.T @ f, expected, rtol=1e-9)
        assert u == pytest.approx(math.asinh(a_ / d) + math.asinh(b_ / d))


# --------------------------------------------------------------------------- shapes and signs


def test_walls_push_into_the_pitch_from_both_sides():
    inside = np.array([[HL - 0.15, 0.0], [0.0, -HW + 0.12], [-HL + 0.2, HW - 0.2]])
    outside = np.array([[HL + 0.1, 0.0], [0.0, -HW - 0.05]])
    u_in, f_in = F.walls(inside, HL, HW, 0.0004, 0.02)
    u_out, f_out = F.walls(outside, HL, HW, 0.0004, 0.02)
    assert (u_in > 0).all() and (u_out < 0).all()
    for p, f in zip(np.vstack((inside, outside)), np.vstack((f_in, f_out))):
        assert np.dot(f, -p) > 0  # towards the middle
    # 1/r^3: a tenth of the distance, a thousand times the potential (far from the softening)
    # (on a pitch so large that the other three walls add nothing to speak of)
    u1 = F.walls([[0.0, 50.0 - 0.4]], 50.0, 50.0, 1.0, 0.0)[0]
    u2 = F.walls([[0.0, 50.0 - 0.04]], 50.0, 50.0, 1.0, 0.0)[0]
    assert u2 / u1 == pytest.approx(1000.0, rel=1e-3)


def test_penalty_box_pushes_to_the_front_only():
    front, half = HL - 0.786, 0.604  # the right-hand box
    kw = dict(front_x=front, half_width=half, side=1.0, amp=0.0004, soft=0.02)
    u_in, f_in = F.penalty_box([[front + 0.1, 0.3], [front + 0.5, -0.5]], **kw)
    assert (u_in < 0).all() and (f_in[:, 0] < 0).all() and (f_in[:, 1] == 0).all()  # never out of a side
    u_front, f_front = F.penalty_box([[front - 0.1, 0.2]], **kw)
    assert u_front[0] > 0 and f_front[0, 0] < 0 and f_front[0, 1] == 0
    # off the perpendicular: r is the distance to the nearest front corner, the force radial from it
    p = np.array([front - 0.1, half + 0.2])
    u, f = F.penalty_box(p, **kw)
    r = math.hypot(0.1, 0.2)
    assert u == pytest.approx(0.0004 / (r * r + 0.02 ** 2) ** 1.5)
    out = p - [front, half]
    assert f[0] * out[1] - f[1] * out[0] == pytest.approx(0.0, abs=1e-12) and np.dot(f, out) > 0
    beside = np.array([front + 0.3, -half - 0.1])  # behind the front line, beside the box
    assert np.dot(F.penalty_box(beside, **kw)[1], beside - [front, -half]) > 0


def test_radial_laws_from_the_edge():
    u_robot, f_robot = F.radial([[0.41, 0.0]], [0.0, 0.0], 1.0, 0.0, radius=0.11)
    assert u_robot[0] == pytest.approx(1 / 0.3 ** 2) and f_robot[0, 0] > 0
    u_ball, f_ball = F.radial([[0.0, 0.5]], [0.0, 0.0], -0.36, 0.0)
    assert u_ball[0] == pytest.approx(-0.36 / 0.25) and f_ball[0, 1] < 0  # pulled towards the ball
    u_flat, f_flat = F.radial([[0.05, 0.0]], [0.0, 0.0], 1.0, 0.02, radius=0.11)
    assert f_flat[0] == pytest.approx([0.0, 0.0]) and u_flat[0] == pytest.approx(1 / 0.02 ** 2)
    # several sources are the sum of each
    c = np.array([[0.0, 0.0], [1.0, 1.0]])
    p = spread(20)
    both = F.radial(p, c, [0.5, -0.2], 0.02, 0.11)
    each = [F.radial(p, c[k], amp, 0.02, 0.11) for k, amp in enumerate((0.5, -0.2))]
    np.testing.assert_allclose(both[0], each[0][0] + each[1][0])
    np.testing.assert_allclose(both[1], each[0][1] + each[1][1])


def test_blocking_segment_attracts_to_its_line_and_middle():
    a, b = np.array([-HL, 0.0]), np.array([0.0, 0.0])
    u_near, f_near = F.axial([[-0.7, 0.2]], a, b, -2.0, 0.02)
    assert f_near[0, 1] < 0  # towards the line
    u_on = F.axial([[-0.7, 0.0]], a, b, -2.0, 0.02)[0]
    assert u_on[0] < u_near[0] < 0
    assert F.axial([[-1.2, 0.0]], a, b, -2.0, 0.02)[1][0, 0] > 0  # along the line, to the middle
    # the defaults' satisfactory potentials: -14 within ~3 cm of a 1.4 m goal block's middle
    p = F.FieldParams()
    assert F.axial([[-0.68, 0.02]], a, b, p.goal_block_amp, p.block_soft)[0][0] < -14
    assert F.axial([[-0.68, 0.15]], a, b, p.goal_block_amp, p.block_soft)[0][0] > -14


def test_shadow_starts_at_the_blocker_and_runs_three_pitch_lengths_away_from_the_source():
    src, blk = np.array([-1.0, 0.0]), np.array([0.0, 0.5])
    far = blk + (blk - src) / np.linalg.norm(blk - src) * 3 * 2 * HL
    p = spread(50)
    np.testing.assert_allclose(F.shadow(p, src, blk, 6 * HL, 1.0, 0.05)[0], F.axial(p, blk, far, 1.0, 0.05)[0])
    behind = blk + (blk - src) * 0.5 + np.array([0.02, -0.04])
    beside = blk + np.array([0.5, -1.0]) * 0.6
    assert F.shadow(behind, src, blk, 8.2, 1.0, 0.05)[0] > F.shadow(beside, src, blk, 8.2, 1.0, 0.05)[0]


def test_a_grid_in_one_call_equals_point_by_point():
    ys, xs = np.mgrid[-1.0:1.0:7j, -1.3:1.3:9j]
    grid = np.stack((xs, ys), axis=-1)
    u, f = F.axial(grid, [-0.5, 0.2], [0.6, -0.3], -2.0, 0.02)
    assert u.shape == (7, 9) and f.shape == (7, 9, 2)
    for i, j in ((0, 0), (3, 4), (6, 8)):
        ui, fi = F.axial(grid[i, j], [-0.5, 0.2], [0.6, -0.3], -2.0, 0.02)
        assert u[i, j] == pytest.approx(float(ui)) and f[i, j] == pytest.approx(fi)
    with pytest.raises(ValueError):
        F.walls(np.zeros((3, 3)), HL, HW, 1.0, 0.0)
