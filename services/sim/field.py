"""The pitch in metres, as the physics, the referee and the renderer see it.

Pitch frame (architecture.md): origin at the centre spot, x towards the goal on the camera's
right, y towards the top of the image. The walls are the pitch outline; each goal is an opening
in the left or right wall with a box behind it.

`Field.from_pitch(pitch)` converts the calibration of one real pitch (venus.pitch, the shared
camera model) into this geometry; `Field()` is a stand-in of the same size for tests that need
no camera.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from schemas.messages import Pitch

LINE_WIDTH_M = 0.045  # white tape on the real pitch, about 9 px wide at 2 px/cm [m]


@dataclass(frozen=True)
class Field:
    """Pitch geometry in metres. Defaults: pitch 0 through venus.pitch's camera model."""

    length: float = 2.741  # wall to wall along x [m]
    width: float = 2.07  # wall to wall along y [m]
    goal_width: float = 0.54  # opening in each end wall [m]
    goal_depth: float = 0.10  # box behind the opening [m]
    defend_depth: float = 0.786  # defence area, from the end wall inwards [m]
    defend_width: float = 1.208  # defence area, along the end wall [m]
    line_width: float = LINE_WIDTH_M
    # the painted lines (each a polyline in metres), filled in by __post_init__ unless given
    lines: tuple[tuple[tuple[float, float], ...], ...] = field(default=())

    def __post_init__(self) -> None:
        if not self.lines:
            object.__setattr__(self, "lines", self.default_lines())

    @property
    def half_length(self) -> float:
        return self.length / 2

    @property
    def half_width(self) -> float:
        return self.width / 2

    @property
    def goal_half(self) -> float:
        return self.goal_width / 2

    def default_lines(self) -> tuple[tuple[tuple[float, float], ...], ...]:
        """Outline, halfway line, centre line along x and both defence boxes, as on the real pitch."""
        hl, hw = self.half_length - self.line_width / 2, self.half_width - self.line_width / 2
        dx, dy = self.half_length - self.defend_depth, self.defend_width / 2
        return (
            ((-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw), (-hl, -hw)),
            ((0.0, -hw), (0.0, hw)),
            ((-hl, 0.0), (hl, 0.0)),
            ((-hl, dy), (-dx, dy), (-dx, -dy), (-hl, -dy)),
            ((hl, dy), (dx, dy), (dx, -dy), (hl, -dy)),
        )

    def walls(self) -> list[tuple[float, float, float, float]]:
        """Wall segments (x0, y0, x1, y1): the outline with both goal openings and goal boxes."""
        hl, hw, g, d = self.half_length, self.half_width, self.goal_half, self.goal_depth
        segs = [(-hl, -hw, hl, -hw), (-hl, hw, hl, hw)]
        for s in (-1.0, 1.0):
            x, xb = s * hl, s * (hl + d)
            segs += [(x, hw, x, g), (x, -g, x, -hw),  # the end wall either side of the goal
                     (x, g, xb, g), (x, -g, xb, -g), (xb, g, xb, -g)]  # the goal box
        return segs

    def on_line(self, x: float, y: float) -> bool:
        """True if (x, y) lies on a painted white line."""
        hw2 = self.line_width / 2
        for poly in self.lines:
            for (x0, y0), (x1, y1) in zip(poly[:-1], poly[1:]):
                if _dist_to_segment(x, y, x0, y0, x1, y1) <= hw2:
                    return True
        return False

    def line_mask(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Vectorised `on_line` over arrays of points [m] (used for the renderer's background)."""
        out = np.zeros(np.broadcast(xs, ys).shape, dtype=bool)
        for poly in self.lines:
            for (x0, y0), (x1, y1) in zip(poly[:-1], poly[1:]):
                out |= _dist_to_segment_np(xs, ys, x0, y0, x1, y1) <= self.line_width / 2
        return out

    def message(self) -> Pitch:
        """This geometry as the schema's Pitch (what the Referee message carries)."""
        return Pitch(length_m=self.length, width_m=self.width, goal_width_m=self.goal_width,
                     goal_depth_m=self.goal_depth, defence_depth_m=self.defend_depth,
                     defence_width_m=self.defend_width)

    def with_size(self, **kw: float) -> "Field":
        return replace(self, lines=(), **kw)

    @classmethod
    def from_pitch(cls, pitch) -> "Field":
        """The geometry of one calibrated pitch (a venus.pitch.Pitch), in metres.

        The outline gives length and width; the goal posts (first and last goal point) the goal
        width; the defence polygons their depth and width (each averaged over both ends)."""
        goals = [np.asarray(g) for g in (pitch.left_goal_m, pitch.right_goal_m)]
        goal_width = float(np.mean([abs(g[0, 1] - g[-1, 1]) for g in goals]))
        depth, width = [], []
        for poly, sign in ((np.asarray(pitch.left_defence_m), -1), (np.asarray(pitch.right_defence_m), 1)):
            inner = poly[:, 0].min() if sign > 0 else poly[:, 0].max()
            depth.append(pitch.length_m / 2 - abs(inner))
            width.append(poly[:, 1].max() - poly[:, 1].min())
        return cls(length=float(pitch.length_m), width=float(pitch.width_m), goal_width=round(goal_width, 3),
                   defend_depth=round(float(np.mean(depth)), 3), defend_width=round(float(np.mean(width)), 3))


def _dist_to_segment(px: float, py: float, x0: float, y0: float, x1: float, y1: float) -> float:
    dx, dy = x1 - x0, y1 - y0
    den = dx * dx + dy * dy
    t = 0.0 if den == 0 else max(0.0, min(1.0, ((px - x0) * dx + (py - y0) * dy) / den))
    ex, ey = px - (x0 + t * dx), py - (y0 + t * dy)
    return (ex * ex + ey * ey) ** 0.5


def _dist_to_segment_np(px, py, x0, y0, x1, y1):
    dx, dy = x1 - x0, y1 - y0
    den = dx * dx + dy * dy
    t = np.zeros_like(px) if den == 0 else np.clip(((px - x0) * dx + (py - y0) * dy) / den, 0.0, 1.0)
    return np.hypot(px - (x0 + t * dx), py - (y0 + t * dy))
