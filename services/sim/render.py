"""The simulator's overhead camera: a GroundTruth in, a raw BGR frame like the real ones out.

    from venus.pitch import load_pitch
    pitch = load_pitch(0)                         # or pitch.for_resolution(1280, 720)
    frame = render(truth, pitch, np.random.default_rng(1))
    frame.image                                   # (h, w, 3) uint8 BGR, barrel distortion included
    frame.spots                                   # every spot centre (and the ball), exact pixels

Pure: no I/O, no Zenoh. The API (`render`, `Renderer`, `RenderOptions`, `Spot`, `Frame`,
`PLATE_SPOTS`) is kept stable for the vision tests that use it.

What is drawn, all through the shared camera model (venus.pitch, lens distortion included):
- the background, computed once per pitch: carpet tiles, the white lines, the walls, the goal
  boxes, the room's floor outside, and a lighting gradient (darker towards the corners and to
  one side, as in data/pitch0.png);
- the ball (red, at its centre's height) and then the robots over it, so a ball behind a robot
  (`hidden_from`: the ray to the camera crosses a chassis top or a plate) is hidden; each robot is a dark chassis, its grabber arms, and a plate at PLATE_HEIGHT_M with
  the five spots of PLATE_SPOTS; lifted robots (truth `ghost`) are not drawn;
- motion blur along each moving object's image velocity over the exposure time, then sensor
  noise (a bank of Gaussian noise frames, a random window of one per frame).

Plate layout (robot frame, metres, +x the robot's front, +y its left): the centre spot is the
team colour; of the four corner spots, the front-left one is the lone spot of the other marker
colour and the other three are the robot's marker colour. So the heading is the direction from
the centre spot to the lone spot turned by -45 degrees.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import cv2
import numpy as np

from schemas.messages import GroundTruth
from services.sim.field import Field
from venus.pitch import BALL_CENTRE_HEIGHT_M, BALL_RADIUS_M, PLATE_HEIGHT_M, Pitch

SPOT_OFFSET_M = 0.045  # corner spots' offset from the plate centre, along x and y [m] (vision's PlateLayout uses it)
SPOT_RADIUS_M = 0.017  # spot radius [m]
PLATE_HALF_M = 0.07  # the dark top plate carrying the spots (half side) [m]
CHASSIS_HALF_M = 0.10  # the chassis under it (half side) [m]
ARM_LENGTH_M = 0.07
# (x, y) in the robot frame, and which colour: "team", "marker" or "lone"
PLATE_SPOTS: tuple[tuple[str, float, float], ...] = (
    ("team", 0.0, 0.0),
    ("lone", SPOT_OFFSET_M, SPOT_OFFSET_M),
    ("marker", SPOT_OFFSET_M, -SPOT_OFFSET_M),
    ("marker", -SPOT_OFFSET_M, -SPOT_OFFSET_M),
    ("marker", -SPOT_OFFSET_M, SPOT_OFFSET_M),
)
OTHER_MARKER = {"green": "pink", "pink": "green"}

# BGR chosen inside the original HSV thresholds (color0.txt) with margin for light and noise
COLOURS_BGR: dict[str, tuple[int, int, int]] = {
    "red": (16, 28, 200),
    "yellow": (35, 225, 212),
    "blue": (205, 225, 31),
    "green": (34, 215, 76),
    "pink": (131, 78, 235),
}
BALL_SHINE_BGR = (40, 50, 235)
CHASSIS_BGR = (58, 54, 52)  # dark, close to the carpet: the real robots hardly show
PLATE_BGR = (34, 32, 31)
ARM_BGR = (72, 70, 70)


@dataclass(frozen=True)
class RenderOptions:
    noise_sigma: float = 4.0  # sensor noise, grey levels (standard deviation)
    gradient: float = 0.22  # lighting falls off by this fraction towards the far corner
    exposure_s: float = 1.0 / 60.0  # motion blur: the distance moved over this time
    blur: bool = True
    seed: int = 7  # the carpet's texture and the noise bank


class Spot(NamedTuple):
    robot_id: str  # "" for the ball
    colour: str  # red, yellow, blue, green, pink
    role: str  # team, marker, lone, ball
    x_m: float  # pitch frame
    y_m: float
    height_m: float
    px: float  # raw (distorted) image, pixels
    py: float
    visible: bool  # inside the frame and not under a robot


class Frame(NamedTuple):
    image: np.ndarray  # (h, w, 3) uint8, BGR
    spots: list[Spot]


def plate_spots_m(x: float, y: float, heading: float, team: str, marker: str) -> list[tuple[str, str, float, float]]:
    """(role, colour, x, y) of the five spots of a plate at pose (x, y, heading), pitch metres."""
    c, s = math.cos(heading), math.sin(heading)
    colour = {"team": team, "marker": marker, "lone": OTHER_MARKER.get(marker, "pink")}
    return [(role, colour[role], x + c * lx - s * ly, y + s * lx + c * ly) for role, lx, ly in PLATE_SPOTS]


@dataclass
class _Background:
    image: np.ndarray
    gain: np.ndarray  # lighting gain per pixel (h, w) float32
    noise_pos: np.ndarray
    noise_neg: np.ndarray


class Renderer:
    """Renders frames for one pitch and frame size; the background is computed once."""

    def __init__(self, pitch: Pitch, field_m: Field | None = None, options: RenderOptions | None = None) -> None:
        self.pitch = pitch
        self.field = field_m or Field.from_pitch(pitch)
        self.options = options or RenderOptions()
        self.size = tuple(pitch.camera.size)
        self._bg = _background(pitch, self.field, self.options)
        self._camera_m = pitch.camera.centre_m
        self._live: np.ndarray | None = None  # `render(reuse=True)`'s frame buffer
        self._ready: tuple[int, int] | None | bool = None  # its noise window once `prepare`d (False: no noise)

    # ------------------------------------------------------------------ the frame

    def prepare(self, rng: np.random.Generator) -> None:
        """The next `render(..., reuse=True)` made ready ahead of its capture: its noise drawn
        from `rng` (the draws `render` would make) and laid over the background in the
        renderer's own frame buffer, so the capture itself only draws what moves. The
        simulator's camera thread calls it once it has published a frame, off the next one's
        latency."""
        if self._live is None:
            self._live = np.empty_like(self._bg.image)
        self._ready = self._noise_window(rng)
        self._noisy_background(self._live, self._ready)

    def render(self, truth: GroundTruth, rng: np.random.Generator, reuse: bool = False) -> Frame:
        """The frame of `truth`: every point it needs built at once from the robots' poses and
        put through the camera model in one call, the radii, lighting and fixed-point
        coordinates of every shape computed together, then only the drawing calls per shape,
        in the order the faces cover each other.

        The frame is the background with its noise everywhere (`_noisy_background`: made once
        per frame in one pass) except in the rectangles the shapes and their blur reach, which
        are set back to the background, drawn, blurred and given their noise: to the bit the
        frame drawn whole over the background and then noised (tests/sim/test_frame_path.py).
        `reuse`: into the renderer's own frame buffer, made ready by `prepare` (or here), not a
        new array: the image is valid until the next `prepare` or `render(reuse=True)`."""
        if reuse:
            if self._ready is None:
                self.prepare(rng)
            img, window, self._ready = self._live, self._ready, None
        else:
            window = self._noise_window(rng)
            img = self._noisy_background(None, window)
        w, h = self.size
        robots = [r for r in truth.robots if not r.ghost]
        b = truth.ball
        geo = _Geometry(robots, b, self.options)
        px = self.pitch.pitch_to_pixel(geo.xy, geo.heights)
        fx = np.rint(px * _ONE)  # every point in the drawing calls' fixed point (1/16 px)
        n = len(robots)

        # radii of the discs (ball, then each robot's five spots) and of the robots' blur regions,
        # in one call (as deployed, between frames, each small numpy call costs ten times what it
        # does back to back: the fewer the better)
        radii = _radii(px[geo.discs])
        ball_rad = float(radii[0])
        spot_rad = radii[1:1 + 5 * n].reshape(n, 5)
        size_rad = radii[1 + 5 * n:].tolist() if geo.sizes is not None else None
        spot_at = px[geo.spot_centres]  # (5n, 2)
        # lighting: the gain at the ball, at each robot's centre and at each spot
        lit_at = np.concatenate((px[0:1], px[geo.centres], spot_at))
        xi = np.clip(np.trunc(lit_at[:, 0]), 0, w - 1).astype(np.intp)
        yi = np.clip(np.trunc(lit_at[:, 1]), 0, h - 1).astype(np.intp)
        gains = self._bg.gain[yi, xi].astype(np.float64).tolist()

        hidden = hidden_from(self._camera_m, b.x, b.y, BALL_CENTRE_HEIGHT_M,
                             [(r.x, r.y, r.heading) for r in robots])
        bx, by = float(px[0, 0]), float(px[0, 1])
        spots = [Spot("", "red", "ball", b.x, b.y, BALL_CENTRE_HEIGHT_M, bx, by,
                      bool(0 <= bx < w and 0 <= by < h and not hidden))]
        blurs = []  # (the rectangle it reads and writes, kernel) of each motion blur, in order
        if geo.ball_blur is not None:
            q = px[geo.ball_blur]
            blurs.append(_blur_plan(img.shape, q[0], q[1] - q[0], ball_rad + 2))
        polys = np.round(px[geo.polys] * _ONE).astype(np.int32).reshape(n, 4, 4, 1, 2)
        spot_fx = fx[geo.spot_centres].reshape(n, 5, 2)
        spot_px = spot_at.reshape(n, 5, 2).tolist()
        spot_m = np.stack((geo.spot_x, geo.spot_y), -1).tolist()  # (n, 5, 2)
        for i in range(n):
            at = geo.robot_blur[i]
            if at is not None:
                q = px[at:at + 2]
                blurs.append(_blur_plan(img.shape, q[0], q[1] - q[0], size_rad[i] + 3))
        blurs = [job for job in blurs if job is not None]
        # what the shapes and the blurs reach: back to the background there, drawn over, noised last
        lo = [px[0] - ball_rad]
        hi = [px[0] + ball_rad]
        if n:
            corners = polys.reshape(n, 16, 2) / _ONE
            lo.extend(np.minimum(corners.min(axis=1), (spot_fx / _ONE - spot_rad[..., None]).min(axis=1)))
            hi.extend(np.maximum(corners.max(axis=1), (spot_fx / _ONE + spot_rad[..., None]).max(axis=1)))
        dirty = _dirty(np.array(lo), np.array(hi), [rect for rect, _ in blurs], w, h)
        bg = self._bg.image
        for x0, y0, x1, y1 in dirty:
            img[y0:y1, x0:x1] = bg[y0:y1, x0:x1]

        g = gains[0]
        _disc_fx(img, fx[0], ball_rad, _lit(COLOURS_BGR["red"], g))
        # the shine on top of the ball, as in the real frames
        _circle(img, px[0] + (-0.25 * ball_rad, -0.25 * ball_rad), 0.45 * ball_rad, _lit(BALL_SHINE_BGR, g))
        for i, r in enumerate(robots):
            gc = gains[1 + i]
            for k, colour in enumerate((CHASSIS_BGR, ARM_BGR, ARM_BGR, PLATE_BGR)):  # chassis, arms, plate
                cv2.fillConvexPoly(img, polys[i, k], _lit(colour, gc), cv2.LINE_AA, _SHIFT)
            names = {"team": r.team, "marker": r.marker, "lone": OTHER_MARKER.get(r.marker, "pink")}
            for k, (role, _lx, _ly) in enumerate(PLATE_SPOTS):
                colour = names[role]
                _disc_fx(img, spot_fx[i, k], spot_rad[i, k], _lit(COLOURS_BGR[colour], gains[1 + n + 5 * i + k]))
                qx, qy = spot_px[i][k]
                spots.append(Spot(r.robot_id, colour, role, spot_m[i][k][0], spot_m[i][k][1], PLATE_HEIGHT_M, qx, qy,
                                  bool(0 <= qx < w and 0 <= qy < h)))
        for (x0, y0, x1, y1), kernel in blurs:
            roi = img[y0:y1, x0:x1]
            roi[:] = cv2.filter2D(roi, -1, kernel, borderType=cv2.BORDER_REPLICATE)
        if window:
            k, off = window
            pos, neg = self._bg.noise_pos[k, off:off + h], self._bg.noise_neg[k, off:off + h]
            for x0, y0, x1, y1 in dirty:
                roi = img[y0:y1, x0:x1]
                cv2.add(roi, pos[y0:y1, x0:x1], dst=roi)
                cv2.subtract(roi, neg[y0:y1, x0:x1], dst=roi)
        return Frame(img, spots)

    def _noise_window(self, rng: np.random.Generator) -> tuple[int, int] | bool:
        """The frame's sensor noise: which frame of the noise bank and the row its window starts
        at (the frame's only draws from `rng`), or False: no noise."""
        if self.options.noise_sigma <= 0:
            return False
        k = int(rng.integers(len(self._bg.noise_pos)))
        off = int(rng.integers(self._bg.noise_pos.shape[1] - self.size[1] + 1))
        return k, off

    def _noisy_background(self, out: np.ndarray | None, window: tuple[int, int] | bool) -> np.ndarray:
        """The background with the noise of `window` over it, into `out` (None: a new array)."""
        bg = self._bg.image
        if not window:
            if out is None:
                return bg.copy()
            np.copyto(out, bg)
            return out
        k, off = window
        h = self.size[1]
        out = cv2.add(bg, self._bg.noise_pos[k, off:off + h], dst=out)
        return cv2.subtract(out, self._bg.noise_neg[k, off:off + h], dst=out)


CHASSIS_TOP_M = PLATE_HEIGHT_M * 0.8  # the chassis's top face, as drawn (the plate sits above it)
ARM_TOP_M = PLATE_HEIGHT_M * 0.5
ARM_Y_OUT_M, ARM_Y_IN_M = 0.062, 0.047  # the arms' outer and inner edges, robot frame
# what hides things below it, as drawn: (height, x0, x1, y0, y1) of each face, robot frame [m]
OCCLUDERS: tuple[tuple[float, float, float, float, float], ...] = (
    (CHASSIS_TOP_M, -CHASSIS_HALF_M, CHASSIS_HALF_M, -CHASSIS_HALF_M, CHASSIS_HALF_M),
    (PLATE_HEIGHT_M, -PLATE_HALF_M, PLATE_HALF_M, -PLATE_HALF_M, PLATE_HALF_M),
    (ARM_TOP_M, CHASSIS_HALF_M, CHASSIS_HALF_M + ARM_LENGTH_M, ARM_Y_IN_M, ARM_Y_OUT_M),
    (ARM_TOP_M, CHASSIS_HALF_M, CHASSIS_HALF_M + ARM_LENGTH_M, -ARM_Y_OUT_M, -ARM_Y_IN_M),
)


_ONE = float(1 << 4)  # (_SHIFT below: sub-pixel drawing in 1/16 px)


def _lit(bgr: tuple[int, int, int], gain: float) -> tuple[float, float, float]:
    """A colour under the lighting's gain at a point (the background's, so faces darken with it)."""
    return tuple(min(255.0, c * gain) for c in bgr)


def _radii(p: np.ndarray) -> np.ndarray:
    """The pixel radii of discs from their projected points, three a disc (centre, rim along x,
    rim along y: `_Geometry`): the mean of the two rim distances."""
    d = p.reshape(-1, 3, 2)
    return (np.hypot(d[:, 1, 0] - d[:, 0, 0], d[:, 1, 1] - d[:, 0, 1])
            + np.hypot(d[:, 2, 0] - d[:, 0, 0], d[:, 2, 1] - d[:, 0, 1])) / 2.0


def _disc_fx(img: np.ndarray, centre_fx: np.ndarray, radius: float, colour) -> None:
    """A filled disc at a centre already in fixed point (1/16 px)."""
    cv2.circle(img, (int(centre_fx[0]), int(centre_fx[1])), max(1, int(round(radius * _ONE))), colour, -1,
               cv2.LINE_AA, _SHIFT)


# a robot's faces in its own frame (+x front, +y left) [m]: chassis, the grabber's two arms along
# the sides of the mouth in front of it, the plate; each a convex quadrilateral, in drawing order
_FACES = np.array([
    [(CHASSIS_HALF_M, CHASSIS_HALF_M), (CHASSIS_HALF_M, -CHASSIS_HALF_M), (-CHASSIS_HALF_M, -CHASSIS_HALF_M),
     (-CHASSIS_HALF_M, CHASSIS_HALF_M)],
    *[[(CHASSIS_HALF_M, side * ARM_Y_OUT_M), (CHASSIS_HALF_M + ARM_LENGTH_M, side * ARM_Y_OUT_M),
       (CHASSIS_HALF_M + ARM_LENGTH_M, side * ARM_Y_IN_M), (CHASSIS_HALF_M, side * ARM_Y_IN_M)] for side in (1.0, -1.0)],
    [(PLATE_HALF_M, PLATE_HALF_M), (PLATE_HALF_M, -PLATE_HALF_M), (-PLATE_HALF_M, -PLATE_HALF_M),
     (-PLATE_HALF_M, PLATE_HALF_M)],
], np.float64).reshape(16, 2)
_FACE_HEIGHTS = np.repeat([CHASSIS_TOP_M, ARM_TOP_M, ARM_TOP_M, PLATE_HEIGHT_M], 4)
_SPOTS_LOCAL = np.array([(lx, ly) for _role, lx, ly in PLATE_SPOTS], np.float64)
_SIZE_M = CHASSIS_HALF_M * 1.45  # the region a robot's motion blur smears (a disc this wide)
# every point of a robot's drawing as (its own frame's offset, the pitch frame's offset after the
# turn, height): its faces (0-15), its spots' discs (16-30: centre, rim along x, rim along y),
# its centre (31), its blur region's disc (32-34)
_K_FACES, _K_SPOTS, _K_CENTRE, _K_SIZE, _K = 0, 16, 31, 32, 35
_T_LOCAL = np.concatenate((_FACES, np.repeat(_SPOTS_LOCAL, 3, axis=0), np.zeros((4, 2))))
_T_PITCH = np.zeros((_K, 2))
_T_PITCH[_K_SPOTS + 1:_K_CENTRE:3, 0] = SPOT_RADIUS_M
_T_PITCH[_K_SPOTS + 2:_K_CENTRE:3, 1] = SPOT_RADIUS_M
_T_PITCH[_K_SIZE + 1, 0] = _T_PITCH[_K_SIZE + 2, 1] = _SIZE_M
_T_HEIGHT = np.concatenate((_FACE_HEIGHTS, np.full(_K - 16, PLATE_HEIGHT_M)))


class _Geometry:
    """Every pitch point a frame's drawing needs, with its height, built at once from the poses:
    the ball's disc (rows 0-2: centre, rim along x, rim along y) and blur, and per robot (one
    template for all, `_T_LOCAL`) its four faces (`polys`), its five spots' discs (`spots`,
    three rows each), its centre (`centres`), its blur region's disc (`sizes`) and the two
    points of its blur (`robot_blur[i]`: first row, or None when it is too slow to smear)."""

    def __init__(self, robots, ball, options: RenderOptions) -> None:
        n = len(robots)
        self.exposure_s = options.exposure_s
        pose = np.array([(r.x, r.y, math.cos(r.heading), math.sin(r.heading)) for r in robots], np.float64).reshape(n, 4)
        rx, ry, c, s = (pose[:, k:k + 1] for k in range(4))
        lx, ly = _T_LOCAL[:, 0], _T_LOCAL[:, 1]
        x = rx + c * lx - s * ly + _T_PITCH[:, 0]  # (n, K): (x + c lx) - s ly, then the rim's offset
        y = ry + s * lx + c * ly + _T_PITCH[:, 1]
        self.spot_x, self.spot_y = x[:, _K_SPOTS:_K_CENTRE:3], y[:, _K_SPOTS:_K_CENTRE:3]  # the spot centres
        R = BALL_RADIUS_M
        pts = [[ball.x, ball.y], [ball.x + R, ball.y], [ball.x, ball.y + R]]
        heights = [BALL_CENTRE_HEIGHT_M] * 3
        self.ball_blur = (self._blur(pts, heights, ball.x, ball.y, ball.vx, ball.vy, BALL_CENTRE_HEIGHT_M)
                          if options.blur else None)
        off = len(pts)
        (self.polys, self.spots, self.spot_centres, self.centres, self.sizes, self.discs,
         robot_heights) = _indices(n, off, options.blur)
        self.robot_blur: list[int | None] = [None] * n
        tail: list = []
        tail_h: list = []
        if options.blur:
            for i, rb in enumerate(robots):
                at = self._blur(tail, tail_h, rb.x, rb.y, rb.vx, rb.vy, PLATE_HEIGHT_M,
                                extra=abs(rb.omega) * CHASSIS_HALF_M)
                self.robot_blur[i] = None if at is None else off + _K * n + at.start
        self.xy = np.concatenate((np.array(pts, np.float64), np.stack((x, y), -1).reshape(-1, 2),
                                  np.array(tail, np.float64).reshape(-1, 2)))
        self.heights = np.concatenate((heights, robot_heights, tail_h))

    def _blur(self, pts: list, heights: list, x: float, y: float, vx: float, vy: float, height: float,
              extra: float = 0.0) -> slice | None:
        """The two points of a motion blur (where the object is, and where it is at the end of the
        exposure: their images' difference is the smear), or None: too slow to see. (Projecting
        the point a whole second ahead put a fast ball metres outside the lens model's field,
        where its distortion folds back: smears hundreds of pixels long, the wrong way, and an
        index past the blur kernel.)"""
        t = self.exposure_s
        speed = math.hypot(vx, vy) + extra
        if not speed * t >= 0.004:  # under a pixel or so (or not a number): nothing to see
            return None
        if math.hypot(vx, vy) < 1e-6:
            vx, vy = extra, 0.0
        pts += [[x, y], [x + vx * t, y + vy * t]]
        heights += [height, height]
        return slice(len(pts) - 2, len(pts))


_INDICES: dict[tuple[int, int, bool], tuple] = {}


def _indices(n: int, off: int, blur: bool) -> tuple:
    """For n robots whose points start at row `off`: the rows of their faces, spots' discs, spot
    centres, centres, blur regions' discs (None without blur), of every disc whose radius is
    wanted (the ball's, then the spots', then the blur regions'), and the robots' points'
    heights. The same for every frame with as many robots: made once."""
    key = (n, off, blur)
    got = _INDICES.get(key)
    if got is None:
        base = off + _K * np.arange(n)[:, None]
        spots = (base + np.arange(_K_SPOTS, _K_CENTRE)).ravel()
        sizes = (base + np.arange(_K_SIZE, _K)).ravel() if blur else None
        discs = np.concatenate([np.arange(0, 3), spots] + ([sizes] if blur else []))
        got = ((base + np.arange(_K_FACES, _K_SPOTS)).ravel(), spots, spots[0::3], (base + _K_CENTRE).ravel(),
               sizes, discs, np.tile(_T_HEIGHT, n))
        for a in got:
            if a is not None:
                a.setflags(write=False)  # (shared by every frame)
        _INDICES[key] = got
    return got


def hidden_from(camera_m, x: float, y: float, height_m: float, poses) -> bool:
    """Whether a point at (x, y, height_m) is out of the camera's sight behind a robot.

    `camera_m` is the camera's optical centre (x, y, z) in the pitch frame (Camera.centre_m);
    `poses` the (x, y, heading) of the robots on the pitch. The point is hidden when the ray
    from it to the camera passes through a robot's chassis top, plate or grabber arm
    (OCCLUDERS), the faces the renderer draws over the ball; lens distortion moves pixels, not what covers what, so
    this agrees with the rendered image. Pure geometry, no camera model needed."""
    cx, cy, cz = (float(v) for v in camera_m)
    for rx, ry, heading in poses:
        c, s = math.cos(heading), math.sin(heading)
        for face_z, x0, x1, y0, y1 in OCCLUDERS:
            if face_z <= height_m or cz <= face_z:
                continue
            t = (face_z - height_m) / (cz - height_m)  # where the ray crosses the face's plane
            dx, dy = x + t * (cx - x) - rx, y + t * (cy - y) - ry
            if x0 < c * dx + s * dy < x1 and y0 < -s * dx + c * dy < y1:
                return True
    return False


_SHIFT = 4  # sub-pixel drawing: coordinates in 1/16 px


def _circle(img: np.ndarray, centre, radius: float, colour) -> None:
    k = 1 << _SHIFT
    cv2.circle(img, (int(round(centre[0] * k)), int(round(centre[1] * k))), max(1, int(round(radius * k))),
               colour, -1, cv2.LINE_AA, _SHIFT)


def _fill(img: np.ndarray, pts_px: np.ndarray, colour) -> None:
    k = 1 << _SHIFT
    cv2.fillConvexPoly(img, np.round(pts_px * k).astype(np.int32), colour, cv2.LINE_AA, _SHIFT)


MAX_SMEAR_PX = 61  # a longer smear is drawn this long (a ball at 6 m/s smears ~18 px at 640x480)


def _motion_blur(img: np.ndarray, centre, smear_px, radius: float) -> None:
    """Smear the pixels around `centre` along `smear_px` (the image distance moved over the
    exposure): `_blur_plan`'s rectangle filtered with its kernel."""
    job = _blur_plan(img.shape, centre, smear_px, radius)
    if job is not None:
        (x0, y0, x1, y1), kernel = job
        roi = img[y0:y1, x0:x1]
        roi[:] = cv2.filter2D(roi, -1, kernel, borderType=cv2.BORDER_REPLICATE)


def _blur_plan(shape, centre, smear_px, radius: float) -> tuple[tuple[int, int, int, int], np.ndarray] | None:
    """A motion blur's rectangle (x0, y0, x1, y1: all it reads and writes) and kernel, or None
    (too short to see, or out of the frame). The kernel is sized from the smear's length, so
    every tap falls inside it."""
    dx, dy = float(smear_px[0]), float(smear_px[1])
    length = math.hypot(dx, dy)
    if not 2.0 <= length < math.inf or not (math.isfinite(centre[0]) and math.isfinite(centre[1])):
        return None
    if length > MAX_SMEAR_PX:
        dx, dy, length = dx * MAX_SMEAR_PX / length, dy * MAX_SMEAR_PX / length, float(MAX_SMEAR_PX)
    n = int(math.ceil(length / 2))  # the kernel's half size: the smear runs from -length/2 to +length/2
    size = 2 * n + 1
    # the path's points (numpy's linspace from -0.5 to 0.5, to the bit), rounded to the kernel's
    # cells (half to even, as numpy's rint), counted a cell; in plain Python: as deployed,
    # between frames, each small numpy call costs ten times what it does back to back
    m = 2 * int(math.ceil(length)) + 1
    step = 1.0 / (m - 1)
    counts = [0] * (size * size)
    for i in range(m):
        t = 0.5 if i == m - 1 else i * step + -0.5
        counts[round(n + t * dy) * size + round(n + t * dx)] += 1
    kernel = np.array(counts, np.float32).reshape(size, size)
    kernel /= np.float32(m)  # (the points' count: what the cells' sum is, exactly)
    h, w = shape[:2]
    r = int(radius + n + 2)
    x0, x1 = max(0, int(centre[0]) - r), min(w, int(centre[0]) + r + 1)
    y0, y1 = max(0, int(centre[1]) - r), min(h, int(centre[1]) + r + 1)
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    return (x0, y0, x1, y1), kernel


_REACH_PX = 3  # what an anti-aliased shape may touch beyond its outline's bounding box, and more


def _dirty(lo: np.ndarray, hi: np.ndarray, rects: list[tuple[int, int, int, int]], w: int,
           h: int) -> list[tuple[int, int, int, int]]:
    """The rectangles (x0, y0, x1, y1) a frame's drawing touches, none overlapping another:
    each shape's box (corners `lo`, `hi`: (N, 2) pixels) and _REACH_PX round it, and `rects`
    as they are, within the frame; overlapping ones merged into the box of both. The whole
    frame when a shape's box is not finite (a drawing call then says what is wrong)."""
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        return [(0, 0, w, h)]
    a = np.clip(np.floor(lo) - _REACH_PX, 0, (w, h)).astype(int).tolist()
    b = np.clip(np.ceil(hi) + _REACH_PX + 1, 0, (w, h)).astype(int).tolist()
    out: list[list[int]] = []
    for x0, y0, x1, y1 in [(*p, *q) for p, q in zip(a, b)] + list(rects):
        if x1 <= x0 or y1 <= y0:
            continue
        r = [x0, y0, x1, y1]
        merged = True
        while merged:  # (a box grown by a merge may now overlap one merged before)
            merged = False
            for k, o in enumerate(out):
                if r[0] < o[2] and o[0] < r[2] and r[1] < o[3] and o[1] < r[3]:
                    r = [min(r[0], o[0]), min(r[1], o[1]), max(r[2], o[2]), max(r[3], o[3])]
                    del out[k]
                    merged = True
                    break
        out.append(r)
    return [tuple(r) for r in out]


# ---------------------------------------------------------------------- the background

_BACKGROUNDS: dict[tuple, _Background] = {}


def _background(pitch: Pitch, f: Field, opt: RenderOptions) -> _Background:
    cam = pitch.camera
    key = (pitch.number, tuple(cam.size), tuple(np.round(cam.matrix.ravel(), 6)), f, opt.gradient,
           opt.noise_sigma, opt.seed)
    if key not in _BACKGROUNDS:
        _BACKGROUNDS[key] = _make_background(pitch, f, opt)
    return _BACKGROUNDS[key]


_BAND_ROWS = 32  # the background is built this many rows at a time, so its temporaries stay small


def _make_background(pitch: Pitch, f: Field, opt: RenderOptions) -> _Background:
    """The static scene, its lighting gain and the noise bank, built in bands of rows.

    Whole-frame float64 temporaries (pixel grids, pitch coordinates, the noise bank before it
    is clipped to uint8) once took ~130 MB at 640x480 for a moment, and the allocator kept most
    of it; in bands they stay under a few MB. The random draws come in the same order as whole-
    frame draws would, so the result does not depend on the band height."""
    w, h = pitch.camera.size
    rng = np.random.default_rng(opt.seed)
    hl, hw = f.half_length, f.half_width
    wall = 0.05
    tile = rng.uniform(64, 94, size=(64, 64))  # carpet tiles of 0.25 m in a few greys
    image = np.empty((h, w, 3), np.uint8)
    gain = np.empty((h, w), np.float32)
    u = np.arange(w, dtype=np.float64)
    for r0 in range(0, h, _BAND_ROWS):
        r1 = min(h, r0 + _BAND_ROWS)
        n = r1 - r0
        uu, vv = np.meshgrid(u, np.arange(r0, r1, dtype=np.float64))
        xy = pitch.pixel_to_pitch(np.column_stack((uu.ravel(), vv.ravel())), 0.0)
        x, y = xy[:, 0].reshape(n, w), xy[:, 1].reshape(n, w)
        img = np.empty((n, w, 3), np.float32)
        img[:] = (62, 70, 78)  # the room's floor
        border = (np.abs(x) <= hl + wall) & (np.abs(y) <= hw + wall)
        img[border] = (120, 168, 196)  # the wooden wall
        goal = (np.abs(y) <= f.goal_half) & (np.abs(x) <= hl + f.goal_depth) & (np.abs(x) > hl)
        img[goal] = (150, 185, 205)
        inside = (np.abs(x) <= hl) & (np.abs(y) <= hw)
        # the tiles, with a fine grain
        ti = (np.floor(x / 0.25).astype(np.int64) % 64, np.floor(y / 0.25).astype(np.int64) % 64)
        grey = tile[ti[0], ti[1]] + rng.normal(0, 5.0, size=(n, w))
        carpet = np.stack((grey + 14, grey + 4, grey - 3), axis=-1)  # the carpet's blue-grey
        img[inside] = carpet[inside]
        img[f.line_mask(x, y) & inside] = (240, 236, 232)
        # lighting: brightest a little left of the centre, falling off towards the corners
        r2 = ((x + 0.3) / (hl + 0.3)) ** 2 + (y / (hw + 0.3)) ** 2
        g = (1.08 - opt.gradient * np.clip(r2, 0, 2) / 1.5 - 0.05 * (x / hl)).astype(np.float32)
        img *= g[..., None]
        gain[r0:r1] = g
        image[r0:r1] = np.clip(img, 0, 255).astype(np.uint8)
    # the noise bank: 4 frames, taller than the image so each frame takes a random window
    rows = h + 48
    frames = 4 if opt.noise_sigma > 0 else 1
    pos = np.zeros((frames, rows, w, 3), np.uint8)
    neg = np.zeros((frames, rows, w, 3), np.uint8)
    if opt.noise_sigma > 0:
        for k in range(frames):
            for r0 in range(0, rows, _BAND_ROWS):
                r1 = min(rows, r0 + _BAND_ROWS)
                band = rng.normal(0.0, opt.noise_sigma, size=(r1 - r0, w, 3))
                pos[k, r0:r1] = np.clip(band, 0, 255).astype(np.uint8)
                np.negative(band, out=band)
                neg[k, r0:r1] = np.clip(band, 0, 255).astype(np.uint8)
    return _Background(image, gain, pos, neg)


# ---------------------------------------------------------------------- the function

_RENDERERS: dict[tuple, Renderer] = {}


def render(truth: GroundTruth, camera: Pitch, rng: np.random.Generator,
           options: RenderOptions | None = None, field_m: Field | None = None) -> Frame:
    """One frame of `truth` seen by `camera` (a venus.pitch.Pitch, any resolution).

    Returns Frame(image, spots): the BGR image and the exact raw-pixel position of every spot
    centre (five per robot on the pitch, plus the ball as colour "red", role "ball")."""
    key = (id(camera), options, field_m)
    r = _RENDERERS.get(key)
    if r is None or r.pitch is not camera:
        r = _RENDERERS[key] = Renderer(camera, field_m, options)
    return r.render(truth, rng)
