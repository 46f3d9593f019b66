"""The pitch as strategy needs it, in metres (pitch frame: origin at the centre spot, x towards
the right-hand goal): walls, goals and defence boxes, and which end a team defends."""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from venus.pitch import Pitch  # OpenCV's: imported by load() only, so a viewer needs no OpenCV


@dataclass(frozen=True)
class Geometry:
    half_length: float = 1.3705  # centre to an end wall [m]
    half_width: float = 1.035  # centre to a side wall [m]
    goal_half: float = 0.27  # half the goal mouth [m]
    box_depth: float = 0.786  # defence box, from the end wall inwards [m]
    box_half_width: float = 0.604  # half the defence box along the end wall [m]

    @classmethod
    def from_pitch(cls, pitch: Pitch) -> "Geometry":
        """One calibrated pitch (venus.pitch): the outline, the goal posts (first and last goal
        point), the defence polygons' depth and width, each averaged over both ends."""
        import numpy as np  # here: a viewer of the pitch's size needs neither numpy nor OpenCV
        posts = [abs(float(g[0][1] - g[-1][1])) / 2 for g in (pitch.left_goal_m, pitch.right_goal_m)]
        depth, half = [], []
        for poly, side in ((np.asarray(pitch.left_defence_m), -1.0), (np.asarray(pitch.right_defence_m), 1.0)):
            inner = float(poly[:, 0].max() if side < 0 else poly[:, 0].min())
            depth.append(pitch.length_m / 2 - abs(inner))
            half.append(float(poly[:, 1].max() - poly[:, 1].min()) / 2)
        return cls(half_length=pitch.length_m / 2, half_width=pitch.width_m / 2,
                   goal_half=round(float(np.mean(posts)), 3), box_depth=round(float(np.mean(depth)), 3),
                   box_half_width=round(float(np.mean(half)), 3))

    @classmethod
    def from_message(cls, pitch, fallback: "Geometry | None" = None) -> "Geometry":
        """The geometry a Referee message carries (schemas Pitch, metres); a zero field keeps
        `fallback`'s value."""
        fb = fallback or cls()

        def pick(value: float, default: float) -> float:
            return value if value > 0 else default

        return cls(half_length=pick(pitch.length_m / 2, fb.half_length), half_width=pick(pitch.width_m / 2, fb.half_width),
                   goal_half=pick(pitch.goal_width_m / 2, fb.goal_half), box_depth=pick(pitch.defence_depth_m, fb.box_depth),
                   box_half_width=pick(pitch.defence_width_m / 2, fb.box_half_width))

    @classmethod
    def load(cls, number: int) -> "Geometry":
        from venus.pitch import load_pitch
        return cls.from_pitch(load_pitch(number))

    @property
    def length(self) -> float:
        return 2 * self.half_length

    def goal(self, side: float) -> tuple[float, float]:
        """The centre of the goal on `side` (-1 left, +1 right)."""
        return (side * self.half_length, 0.0)

    def box_front(self, side: float) -> float:
        """x of the front edge of the defence box on `side`."""
        return side * (self.half_length - self.box_depth)

    def inside(self, x: float, y: float, margin: float = 0.0) -> bool:
        return abs(x) <= self.half_length - margin and abs(y) <= self.half_width - margin

    def clamp(self, x: float, y: float, margin: float) -> tuple[float, float]:
        """The nearest point at least `margin` inside the walls."""
        hx, hy = self.half_length - margin, self.half_width - margin
        return max(-hx, min(hx, x)), max(-hy, min(hy, y))


def defended_side(attacks: str) -> float:
    """The end a team defends (-1 left, +1 right) when it attacks `attacks` (the Referee's
    `yellow_attacks` / `blue_attacks`: left or right)."""
    return 1.0 if attacks == "left" else -1.0
