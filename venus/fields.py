"""The potential fields of the specification's section 3.4.2, in closed form, over arrays of points.

Every field takes `p`, pitch points of shape (..., 2) [m], and returns `(potential, force)`:
the potential (...,) and the force (..., 2) = minus its gradient, both in closed form, so a
decision needs the field at one point (the robot), never a grid; a map (venus/fieldmap, for
services/fieldmap and `venus map`) passes a whole grid at once. Shared by services/strategy and
services/fieldmap: it depends on numpy only.

The laws, as the specification gives them (r in metres):
- walls: `amp / r^3` on the pitch side of each wall (r: perpendicular distance), `-amp / r^3`
  outside it, so a robot off the pitch is pulled back in;
- the penalty (defence) box: one-sided, it pushes towards its front edge only: `amp / r^3` in
  front of the box (r: distance to the front edge, or to the nearest front corner off the
  perpendicular, beside the box included), `-amp / r^3` inside (r: distance to the front edge),
  so a robot inside leaves by the front and is never pulled back over a side;
- radial: `amp / r^n` with r measured from a disc's edge: a robot `+amp / r^2` from its edge,
  the ball `-amp / r^2` (attractive, larger amplitude);
- axial: a finite segment of uniform `1/r` potential (its force is the integral of a `1/r^2`
  force along the segment), the section's closed formula: in the segment's frame, with d the
  perpendicular distance and a, b the parallel distances to its two ends, the force of a unit
  segment is (1/sqrt(b^2+d^2) - 1/sqrt(a^2+d^2), b/(d sqrt(b^2+d^2)) + a/(d sqrt(a^2+d^2))) and
  its potential asinh(a/d) + asinh(b/d); a negative amplitude attracts (blocking a pass or the
  goal), a positive one repels (a shadow);
- shadow: the axial field from a blocker out to `length` (three pitch lengths) along the ray
  from a source (the passer, or the goal) through the blocker.

Singular distances are softened: a distance r enters as sqrt(r^2 + soft^2) (`soft` in metres),
and the force stays exactly minus the gradient of the softened potential. Far from the
singularity (r >> soft) the laws are the specification's.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Array = np.ndarray


@dataclass(frozen=True)
class FieldParams:
    """Amplitudes [potential units, with distances in metres] and softenings [m] of every field.

    The defaults put the specification's satisfactory potentials where they mean something on
    a 2.7 x 2.1 m pitch: the ball alone reaches -4 (grab) 0.30 m from its centre; a blocking
    segment about a metre long reaches -12 (pass) within ~5 cm of its line, -14 (goal) within
    ~3 cm; two shadows a metre or so away sum to about 6 (ready to receive).
    """

    wall_amp: float = 0.0004
    wall_soft: float = 0.02
    box_amp: float = 0.0004
    box_soft: float = 0.02
    robot_amp: float = 0.02  # + (repulsive), from the robot's edge
    robot_soft: float = 0.02
    robot_radius: float = 0.11  # the disc around a 20 cm robot [m]
    ball_amp: float = -0.36  # - (attractive)
    ball_soft: float = 0.02
    pass_block_amp: float = -2.0
    goal_block_amp: float = -2.2
    block_soft: float = 0.02
    shadow_amp: float = 1.0
    shadow_soft: float = 0.05
    shadow_lengths: float = 3.0  # a shadow reaches this many pitch lengths past its blocker
    anchor_amp: float = -1.0  # a broad well where a receiver should wait (not in the spec)
    anchor_soft: float = 0.6


def points(p: object) -> Array:
    """Anything (2,), (N, 2), (H, W, 2) -> a float array (..., 2)."""
    arr = np.asarray(p, dtype=np.float64)
    if arr.shape[-1] != 2:
        raise ValueError(f"points must have shape (..., 2), not {arr.shape}")
    return arr


def _zeros(p: Array) -> tuple[Array, Array]:
    return np.zeros(p.shape[:-1]), np.zeros(p.shape)


def walls(p: object, half_length: float, half_width: float, amp: float, soft: float) -> tuple[Array, Array]:
    """The four walls of a pitch centred on the origin: `+amp/r^3` inside, `-amp/r^3` outside.

    r: perpendicular distance to each wall's line [m]. The force always points into the pitch.
    """
    p = points(p)
    x, y = p[..., 0], p[..., 1]
    # signed distances, positive on the pitch side: to the right, left, top and bottom walls
    d = np.empty(p.shape[:-1] + (4,))
    np.subtract(half_length, x, out=d[..., 0])
    np.add(half_length, x, out=d[..., 1])
    np.subtract(half_width, y, out=d[..., 2])
    np.add(half_width, y, out=d[..., 3])
    r = np.abs(d)
    rs2 = r * r + soft * soft
    rs3 = rs2 * np.sqrt(rs2)
    u = np.copysign(amp / rs3, d).sum(axis=-1)
    push = 3.0 * amp * r / (rs2 * rs3)  # -dU/dd: along the inward normal, both sides
    f = np.empty(p.shape)
    np.subtract(push[..., 1], push[..., 0], out=f[..., 0])
    np.subtract(push[..., 3], push[..., 2], out=f[..., 1])
    return u, f


def penalty_box(p: object, front_x: float, half_width: float, side: float, amp: float,
                soft: float) -> tuple[Array, Array]:
    """One defence box, one-sided: it pushes towards its front edge only.

    The box spans y in [-half_width, half_width] from its front edge at x = front_x to the end
    wall on `side` (-1: the left box, x < front_x; +1: the right one, x > front_x).
    - in front of the box, within its width: `+amp/r^3`, r the distance to the front edge;
    - off the perpendicular (|y| > half_width, in front or beside): `+amp/r^3`, r the distance
      to the nearest front corner;
    - inside: `-amp/r^3`, r the distance to the front edge, so the force is towards the front.
    """
    p = points(p)
    x, y = p[..., 0], p[..., 1]
    u_depth = side * (x - front_x)  # > 0: behind the front edge (towards the end wall)
    off = np.abs(y) - half_width  # > 0: beside the box's width
    corner = off > 0.0
    inside = ~corner & (u_depth > 0.0)
    r_perp = np.abs(u_depth)
    r = np.where(corner, np.hypot(u_depth, np.maximum(off, 0.0)), r_perp)
    rs2 = r * r + soft * soft
    rs = np.sqrt(rs2)
    sign = np.where(inside, -1.0, 1.0)
    u = sign * amp / (rs2 * rs)
    k = 3.0 * amp / (rs2 * rs2 * rs)  # |force| = k * r
    # perpendicular regions: force along -side in x, magnitude k * r (front: away, inside: to front)
    fx_perp = -side * k * r_perp
    cy = np.sign(y) * half_width
    fx = np.where(corner, k * (x - front_x), fx_perp)
    fy = np.where(corner, k * (y - cy), 0.0)
    return u, np.stack((fx, fy), axis=-1)


def radial(p: object, centres: object, amp: object, soft: float, radius: float = 0.0,
           power: float = 2.0) -> tuple[Array, Array]:
    """`amp / r^power` with r the distance from the edge of a disc of `radius` around each centre.

    centres: (2,) or (K, 2); amp: a number or (K,), summed over the K sources. Inside a disc
    r = 0 (the potential is flat there). Positive amp repels (a robot), negative attracts (the
    ball).
    """
    p = points(p)
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    # the sources along a leading axis, (K, ...): over a grid of points about 4x faster than
    # with the sources last (contiguous per source, summed elementwise), and no slower at a point
    lead = (-1,) + (1,) * (p.ndim - 1)
    amp = np.asarray(amp, dtype=np.float64)
    if amp.ndim:
        amp = amp.reshape(lead)
    dx = p[..., 0] - c[:, 0].reshape(lead)
    dy = p[..., 1] - c[:, 1].reshape(lead)
    dist = np.sqrt(dx * dx + dy * dy)
    r = np.maximum(dist - radius, 0.0)
    rs2 = r * r + soft * soft
    if power == 2.0:  # the specification's laws: no general power needed
        u = amp / rs2
        mag = 2.0 * u * r / (rs2 * np.where(dist > 1e-12, dist, 1.0))
    else:
        u = amp / rs2 ** (power / 2.0)
        # -dU/dr = power * amp * r / rs^(power + 2), along the unit vector away from the centre
        mag = power * u * r / (rs2 * np.where(dist > 1e-12, dist, 1.0))
    f = np.empty(p.shape)
    f[..., 0] = (dx * mag).sum(axis=0)
    f[..., 1] = (dy * mag).sum(axis=0)
    return u.sum(axis=0), f


def axial(p: object, a: object, b: object, amp: object, soft: float) -> tuple[Array, Array]:
    """Finite segments from a to b: potential `amp * (asinh(s/d) + asinh(t/d))`, where s and t
    are the parallel distances to the two ends and d the (softened) perpendicular distance; the
    force is the section's closed formula times amp (module docstring). amp < 0 attracts towards
    the segment (and along it, to its middle); amp > 0 repels.

    a, b: (2,) or (K, 2); amp: a number or (K,); summed over the K segments. A segment of zero
    length contributes nothing.
    """
    p = points(p)
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    seg = b - a
    length = np.sqrt(np.einsum("ki,ki->k", seg, seg))  # (K,)
    live = length > 1e-9
    amp = np.asarray(amp, dtype=np.float64) * live
    e = seg / np.where(live, length, 1.0)[:, None]  # (K, 2) unit along each segment
    ex, ey = e[:, 0], e[:, 1]
    rx = p[..., None, 0] - a[:, 0]  # (..., K)
    ry = p[..., None, 1] - a[:, 1]
    s = rx * ex + ry * ey  # parallel distance to end a (towards b)
    t = length - s  # parallel distance to end b
    d = ry * ex - rx * ey  # signed perpendicular distance (along n = (-e_y, e_x))
    ds2 = d * d + soft * soft
    ds = np.sqrt(ds2)
    qa = np.sqrt(s * s + ds2)
    qb = np.sqrt(t * t + ds2)
    u = amp * (np.arcsinh(s / ds) + np.arcsinh(t / ds))
    f_par = amp * (1.0 / qb - 1.0 / qa)  # along e
    f_perp = amp * (s / qa + t / qb) * d / ds2  # along n, away from the line
    f = np.empty(p.shape)
    f[..., 0] = (f_par * ex - f_perp * ey).sum(axis=-1)
    f[..., 1] = (f_par * ey + f_perp * ex).sum(axis=-1)
    return u.sum(axis=-1), f


def shadow(p: object, sources: object, blockers: object, length: float, amp: object,
           soft: float) -> tuple[Array, Array]:
    """The shadows blockers cast from sources: the axial field from each blocker out to `length`
    along the ray source -> blocker (repulsive for amp > 0). sources, blockers: (2,) or (K, 2)."""
    blk = np.asarray(blockers, dtype=np.float64).reshape(-1, 2)
    src = np.broadcast_to(np.asarray(sources, dtype=np.float64).reshape(-1, 2), blk.shape)
    ray = blk - src
    norm = np.sqrt((ray * ray).sum(axis=-1))
    far = blk + ray * (length / np.where(norm > 1e-9, norm, np.inf))[:, None]  # zero length if coincident
    return axial(p, blk, far, amp, soft)
