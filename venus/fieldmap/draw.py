"""Drawing a field map with OpenCV, as the original's `map STATE_NAME` plotted it: the heat map
of the potential with the quiver plot of the force on top, the pitch outline, the robots and the
ball, and a colour bar with the potential's scale.

    view = View(geometry)                                   # 250 px per metre
    img = render(u, f, grid, view, world=world, robot="yellow-green", title="FREE_BALL_YOURS")
    cv2.imwrite("map.png", img)

Pixels: x to the right, y down, (0, 0) the top-left pixel's centre; the pitch frame's +y is up
the image. The heat map gives every pixel the colour of the grid cell nearest to its centre, so
the pixel over a cell's centre has exactly that cell's colour (`Scale.colour`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from schemas.messages import WorldState
from venus.fieldmap.grid import Grid
from venus.pitch import BALL_RADIUS_M, PLATE_SIZE_M
from venus.strategy.geometry import Geometry

BGR = tuple[int, int, int]
TEAM_BGR: dict[str, BGR] = {"yellow": (0, 215, 255), "blue": (230, 120, 20)}
MARKER_BGR: dict[str, BGR] = {"green": (60, 200, 40), "pink": (180, 90, 255)}
BALL_BGR: BGR = (30, 30, 230)  # the red ball
GHOST_BGR: BGR = (150, 150, 150)
LINE_BGR: BGR = (255, 255, 255)
ARROW_BGR: BGR = (255, 255, 255)
TARGET_BGR: BGR = (255, 0, 255)
BACKGROUND_BGR: BGR = (40, 40, 40)
TEXT_BGR: BGR = (235, 235, 235)
COLORMAPS = {"viridis": cv2.COLORMAP_VIRIDIS, "turbo": cv2.COLORMAP_TURBO, "jet": cv2.COLORMAP_JET,
             "inferno": cv2.COLORMAP_INFERNO, "plasma": cv2.COLORMAP_PLASMA}
QUIVER_STEP_M = 0.16  # one arrow every 16 cm
ARROW_FRACTION = 0.7  # the longest arrow, as a fraction of the spacing between arrows
AUTO_PERCENTILES = (2.0, 90.0)  # the colour bar's default range


@lru_cache(maxsize=None)
def lut(colormap: str = "viridis") -> np.ndarray:
    """The colour map as 256 BGR colours (low potential first)."""
    if colormap not in COLORMAPS:
        raise ValueError(f"colour map must be one of {', '.join(COLORMAPS)}, not {colormap!r}")
    ramp = np.arange(256, dtype=np.uint8).reshape(-1, 1)
    out = cv2.applyColorMap(ramp, COLORMAPS[colormap]).reshape(256, 3)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class Scale:
    """The potential's range on the colour bar: values below lo get lo's colour, above hi hi's."""

    lo: float
    hi: float
    colormap: str = "viridis"

    @classmethod
    def auto(cls, potential: np.ndarray, colormap: str = "viridis") -> "Scale":
        """The 2nd to the 90th percentile: the well at the ball, the robots' discs and the walls'
        edges would squash every other value into one colour (they cover up to a tenth of the
        pitch, the obstacles more of it than the wells)."""
        finite = potential[np.isfinite(potential)]
        if finite.size == 0:
            return cls(-1.0, 1.0, colormap)
        lo, hi = (float(v) for v in np.percentile(finite, AUTO_PERCENTILES))
        if hi - lo < 1e-9:
            lo, hi = lo - 1.0, hi + 1.0
        return cls(lo, hi, colormap)

    def index(self, values: np.ndarray) -> np.ndarray:
        """Each value's entry in the colour map, 0..255."""
        t = (np.nan_to_num(np.asarray(values, dtype=np.float64), nan=self.lo) - self.lo) / (self.hi - self.lo)
        return np.clip(np.rint(t * 255.0), 0, 255).astype(np.uint8)

    def colour(self, value: float) -> BGR:
        return tuple(int(c) for c in lut(self.colormap)[int(self.index(np.array([value]))[0])])

    def ticks(self, n: int = 5) -> list[float]:
        """Round values inside [lo, hi] for the colour bar's labels."""
        span = self.hi - self.lo
        raw = span / max(1, n - 1)
        mag = 10 ** math.floor(math.log10(raw))
        step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw)
        first = math.ceil(self.lo / step) * step
        return [round(first + k * step, 10) for k in range(int((self.hi - first) / step + 1e-9) + 1)]


@dataclass(frozen=True)
class View:
    """Where the pitch goes in the image: `px_per_m` pixels a metre, a margin round it (the
    goals sit behind the end walls), the colour bar to the right, a title line above."""

    geometry: Geometry
    px_per_m: float = 250.0
    margin_px: int = 24
    title_px: int = 30
    bar_px: int = 110

    @property
    def pitch_px(self) -> tuple[int, int]:
        g = self.geometry
        return int(round(g.length * self.px_per_m)), int(round(2 * g.half_width * self.px_per_m))

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the whole image."""
        w, h = self.pitch_px
        return w + 2 * self.margin_px + self.bar_px, h + 2 * self.margin_px + self.title_px

    @property
    def origin(self) -> tuple[float, float]:
        """The pixel of the pitch's top-left corner (x = -half_length, y = +half_width)."""
        return self.margin_px - 0.5, self.margin_px + self.title_px - 0.5

    def to_px(self, x: float | np.ndarray, y: float | np.ndarray) -> tuple:
        ox, oy = self.origin
        return ox + (np.asarray(x) + self.geometry.half_length) * self.px_per_m, \
            oy + (self.geometry.half_width - np.asarray(y)) * self.px_per_m

    def from_px(self, u: float | np.ndarray, v: float | np.ndarray) -> tuple:
        ox, oy = self.origin
        return (np.asarray(u) - ox) / self.px_per_m - self.geometry.half_length, \
            self.geometry.half_width - (np.asarray(v) - oy) / self.px_per_m

    def ipx(self, x: float, y: float) -> tuple[int, int]:
        u, v = self.to_px(x, y)
        return int(round(float(u))), int(round(float(v)))


@lru_cache(maxsize=8)
def _cells(grid: Grid, view: View) -> tuple[slice, slice, np.ndarray, np.ndarray]:
    """The pixel block the heat map fills, and each of its pixels' nearest cell (row, column)."""
    w, h = view.pitch_px
    u0, v0 = (int(round(c + 0.5)) for c in view.origin)
    us = np.arange(u0, u0 + w)
    vs = np.arange(v0, v0 + h)
    xs, _ = view.from_px(us, 0.0)
    _, ys = view.from_px(0.0, vs)
    jj = np.clip(np.rint((xs - grid.x0) / grid.resolution), 0, grid.cols - 1).astype(np.intp)
    ii = np.clip(np.rint((ys - grid.y0) / grid.resolution), 0, grid.rows - 1).astype(np.intp)
    return slice(v0, v0 + h), slice(u0, u0 + w), ii, jj


def heat(img: np.ndarray, potential: np.ndarray, grid: Grid, view: View, scale: Scale) -> None:
    rows, cols, ii, jj = _cells(grid, view)
    colours = lut(scale.colormap)[scale.index(potential)]  # (rows, cols, 3)
    img[rows, cols] = colours[ii[:, None], jj[None, :]]


def quiver(force: np.ndarray, grid: Grid, view: View, step_m: float = QUIVER_STEP_M) -> list[tuple]:
    """The arrows: (tail, head) in pixels (floats), one every `step_m` from the cells nearest a
    lattice centred on the pitch, pointing along the force; the longest (the 90th percentile's
    magnitude and above) is ARROW_FRACTION of the spacing, the others in proportion."""
    step = max(1, int(round(step_m / grid.resolution)))
    ci = np.arange((grid.rows - 1) // 2 % step, grid.rows, step)
    cj = np.arange((grid.cols - 1) // 2 % step, grid.cols, step)
    fx = force[np.ix_(ci, cj)][..., 0]
    fy = force[np.ix_(ci, cj)][..., 1]
    mag = np.hypot(fx, fy)
    ref = float(np.percentile(mag, 90.0)) if mag.size else 0.0
    longest = ARROW_FRACTION * step * grid.resolution * view.px_per_m
    out = []
    for a, i in enumerate(ci):
        for b, j in enumerate(cj):
            m = mag[a, b]
            if not np.isfinite(m) or m <= 0 or ref <= 0:
                continue
            length = longest * min(1.0, m / ref)
            if length < 2.0:
                continue
            x, y = grid.xy(int(i), int(j))
            u, v = view.to_px(x, y)
            du, dv = fx[a, b] / m * length, -fy[a, b] / m * length  # +y is up the image
            out.append(((float(u), float(v)), (float(u + du), float(v + dv))))
    return out


def outline(img: np.ndarray, view: View) -> None:
    """Walls, centre line and spot, the goal mouths (thick, behind the end walls) and the
    defence boxes."""
    g = view.geometry
    hl, hw = g.half_length, g.half_width
    cv2.rectangle(img, view.ipx(-hl, hw), view.ipx(hl, -hw), LINE_BGR, 2, cv2.LINE_AA)
    cv2.line(img, view.ipx(0.0, hw), view.ipx(0.0, -hw), LINE_BGR, 1, cv2.LINE_AA)
    cv2.circle(img, view.ipx(0.0, 0.0), 3, LINE_BGR, -1, cv2.LINE_AA)
    depth = 8.0 / view.px_per_m
    for side in (-1.0, 1.0):
        x = side * hl
        cv2.rectangle(img, view.ipx(x, g.goal_half), view.ipx(x + side * depth, -g.goal_half), LINE_BGR, -1)
        front = g.box_front(side)
        cv2.rectangle(img, view.ipx(front, g.box_half_width), view.ipx(x, -g.box_half_width), LINE_BGR, 1,
                      cv2.LINE_AA)


def arrows(img: np.ndarray, shafts: list[tuple]) -> None:
    for (u0, v0), (u1, v1) in shafts:
        tail, head = (int(round(u0)), int(round(v0))), (int(round(u1)), int(round(v1)))
        length = math.hypot(u1 - u0, v1 - v0)
        cv2.arrowedLine(img, tail, head, ARROW_BGR, 1, cv2.LINE_AA, tipLength=min(0.45, 6.0 / max(length, 1.0)))


def world_layer(img: np.ndarray, world: WorldState, view: View, robot: str | None = None) -> None:
    """The robots (team colour, a ring of their marker colour, a line to their front; ghosts
    grey and hollow; `robot`, whose fields these are, ringed in white) and the ball (hollow when
    it is not seen)."""
    ppm = view.px_per_m
    rad = max(3, int(round(PLATE_SIZE_M / 2 * ppm)))
    for r in world.robots:
        c = view.ipx(r.x, r.y)
        tip = view.ipx(r.x + PLATE_SIZE_M / 2 * math.cos(r.heading), r.y + PLATE_SIZE_M / 2 * math.sin(r.heading))
        if r.ghost:
            cv2.circle(img, c, rad, GHOST_BGR, 1, cv2.LINE_AA)
            cv2.line(img, c, tip, GHOST_BGR, 1, cv2.LINE_AA)
            continue
        cv2.circle(img, c, rad, TEAM_BGR.get(r.team, GHOST_BGR), -1, cv2.LINE_AA)
        cv2.circle(img, c, rad, MARKER_BGR.get(r.marker, GHOST_BGR), 3, cv2.LINE_AA)
        cv2.line(img, c, tip, (20, 20, 20), 2, cv2.LINE_AA)
        if r.robot_id == robot:
            cv2.circle(img, c, rad + 4, LINE_BGR, 2, cv2.LINE_AA)
    b = world.ball
    brad = max(2, int(round(BALL_RADIUS_M * ppm)))
    cv2.circle(img, view.ipx(b.x, b.y), brad, BALL_BGR, -1 if b.visible else 2, cv2.LINE_AA)


def target_mark(img: np.ndarray, view: View, x: float, y: float) -> None:
    u, v = view.ipx(x, y)
    cv2.drawMarker(img, (u, v), TARGET_BGR, cv2.MARKER_TILTED_CROSS, 14, 2, cv2.LINE_AA)


def colour_bar(img: np.ndarray, view: View, scale: Scale) -> None:
    """The scale at the right: hi at the top, lo at the bottom, round values marked."""
    w, h = view.pitch_px
    left = view.margin_px * 2 + w
    top = view.margin_px + view.title_px
    width = 18
    idx = np.linspace(255, 0, h).round().astype(np.intp)
    img[top:top + h, left:left + width] = lut(scale.colormap)[idx][:, None, :]
    cv2.rectangle(img, (left - 1, top - 1), (left + width, top + h), LINE_BGR, 1)
    for value in scale.ticks():
        v = top + int(round((scale.hi - value) / (scale.hi - scale.lo) * (h - 1)))
        cv2.line(img, (left + width, v), (left + width + 5, v), LINE_BGR, 1)
        cv2.putText(img, f"{value:g}", (left + width + 8, v + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.42, TEXT_BGR, 1,
                    cv2.LINE_AA)
    cv2.putText(img, "U", (left + 2, top - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, TEXT_BGR, 1, cv2.LINE_AA)


def render(potential: np.ndarray, force: np.ndarray, grid: Grid, view: View, scale: Scale | None = None,
           world: WorldState | None = None, robot: str | None = None, target: tuple[float, float] | None = None,
           title: str = "", step_m: float = QUIVER_STEP_M) -> np.ndarray:
    """The whole figure, BGR (height, width, 3)."""
    scale = scale or Scale.auto(potential)
    w, h = view.size
    img = np.full((h, w, 3), BACKGROUND_BGR, dtype=np.uint8)
    heat(img, potential, grid, view, scale)
    outline(img, view)
    arrows(img, quiver(force, grid, view, step_m))
    if target is not None:
        target_mark(img, view, *target)
    if world is not None:
        world_layer(img, world, view, robot)
    colour_bar(img, view, scale)
    if title:
        cv2.putText(img, title, (view.margin_px, view.title_px - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.55, TEXT_BGR, 1,
                    cv2.LINE_AA)
    return img
