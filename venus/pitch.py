"""The shared pitch and camera model: the original team's files, pixels <-> pitch metres.

Units and frames
- Pitch frame, metres: origin at the centre spot, +x towards the goal on the camera's right,
  +y towards the top of the image, +z up out of the pitch; headings in radians anticlockwise
  from +x. Heights (`height_m`) are above the pitch surface: 0 for a line on the pitch,
  `BALL_CENTRE_HEIGHT_M` for the ball, `PLATE_HEIGHT_M` for a robot's top plate.
- Pixels: the raw (distorted) image, x to the right, y down, origin at the top-left corner of
  the top-left pixel's centre (OpenCV's convention), for a frame of `Camera.size` (w, h).

The camera is a pinhole with OpenCV's radial/tangential distortion (k1 k2 p1 p2 k3) and a pose
(rvec, tvec: pitch frame -> camera frame). The original files give the intrinsics and the pitch
outline in raw pixels but no scale; the scale comes from the one known figure, "about 300 cm of
pitch span 640 px" (`METRES_ACROSS_IMAGE` across the image's width through the principal point),
which implies the camera height. The pose is then fitted so that the outline's four corners land
exactly on a rectangle (`cv2.solvePnP`, IPPE), which absorbs a slight tilt of the camera.

The importer reads the original files as they are (Python literals through `ast.literal_eval`,
`numpy.loadtxt` for the intrinsics) and writes them back in the same format.

    pitch = load_pitch(0)                      # the bundled copies in venus/pitches/
    px = pitch.pitch_to_pixel([[0.0, 0.0]], PLATE_HEIGHT_M)
    m = pitch.pixel_to_pitch(px, PLATE_HEIGHT_M)
"""
from __future__ import annotations

import ast
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

BUNDLED = Path(__file__).resolve().parent / "pitches"
ORIGINAL_SIZE = (640, 480)  # the original cameras' frame size, pixels (w, h)
METRES_ACROSS_IMAGE = 3.0  # "about 300 cm of pitch span 640 px", at the principal point's row
PLATE_HEIGHT_M = 0.10  # top of a robot's plate above the pitch (not in the original files)
BALL_RADIUS_M = 0.025  # the ball is about 5 cm across
BALL_CENTRE_HEIGHT_M = BALL_RADIUS_M
PLATE_SIZE_M = 0.20  # a plate is about 20 cm across
CAPTURE_NAMES = ("brightness", "contrast", "hue", "saturation")  # roomN.txt, in the spec's order
_TERM = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-9)  # iterate to convergence


def undistort_normalised(points_px: np.ndarray, matrix: np.ndarray, distortion: np.ndarray) -> np.ndarray:
    """Raw pixels (N, 2) -> undistorted normalised coordinates (N, 2), iterated to convergence.

    cv2.undistortPoints alone runs 5 fixed iterations, which leaves errors of a pixel or more in
    the corners of these lenses; the criteria make it converge.
    """
    pts = np.ascontiguousarray(points_px, dtype=np.float64).reshape(-1, 1, 2)
    return cv2.undistortPoints(pts, matrix, distortion, criteria=_TERM).reshape(-1, 2)

Point = tuple[int, int]
HsvTriple = tuple[int, int, int]


# --------------------------------------------------------------------------- the original files


@dataclass
class OriginalFiles:
    """One pitch's calibration exactly as the original team stored it.

    colors: name -> list of (low HSV, high HSV) in OpenCV ranges (H 0..180); red has two.
    geometry: 'pitch', 'leftgoal', 'rightgoal', 'leftdefend', 'rightdefend' -> raw pixel points.
    room: the four capture settings, one a line (order taken as `CAPTURE_NAMES`).
    camera_matrix: 3x3 intrinsics (pixels); distortion: (k1, k2, p1, p2, k3).
    """

    number: int
    colors: dict[str, list[tuple[HsvTriple, HsvTriple]]]
    geometry: dict[str, list[Point]]
    room: list[int]
    camera_matrix: np.ndarray
    distortion: np.ndarray

    @property
    def capture(self) -> dict[str, int]:
        return dict(zip(CAPTURE_NAMES, self.room))


def _literal(path: Path) -> object:
    return ast.literal_eval(path.read_text())


def read_original(folder: str | Path, number: int) -> OriginalFiles:
    """Read colorN.txt, pitchN.txt, roomN.txt, camera_matrixN.txt, distortionN.txt from `folder`
    (the intrinsics may be the original team's mtxN.txt and distN.txt instead)."""
    folder = Path(folder)
    colors_raw = _literal(folder / f"color{number}.txt")
    geometry_raw = _literal(folder / f"pitch{number}.txt")
    if not isinstance(colors_raw, dict) or not isinstance(geometry_raw, dict):
        raise ValueError(f"color{number}.txt and pitch{number}.txt must each hold a dict")
    colors = {str(name): [(tuple(int(v) for v in lo), tuple(int(v) for v in hi)) for lo, hi in ranges]
              for name, ranges in colors_raw.items()}
    geometry = {str(name): [(int(x), int(y)) for x, y in pts] for name, pts in geometry_raw.items()}
    room = [int(float(tok)) for tok in (folder / f"room{number}.txt").read_text().split()]
    # the intrinsics under this repo's names, or the original team's (mtxN.txt, distN.txt)
    matrix_path, dist_path = folder / f"camera_matrix{number}.txt", folder / f"distortion{number}.txt"
    if not matrix_path.exists() and (folder / f"mtx{number}.txt").exists():
        matrix_path, dist_path = folder / f"mtx{number}.txt", folder / f"dist{number}.txt"
    camera_matrix = np.loadtxt(matrix_path).reshape(3, 3)
    distortion = np.loadtxt(dist_path).reshape(-1)
    return OriginalFiles(number, colors, geometry, room, camera_matrix, distortion)


def write_original(folder: str | Path, files: OriginalFiles) -> None:
    """Write the five files back in the original format (what `read_original` reads)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    n = files.number
    colors = {k: [(tuple(lo), tuple(hi)) for lo, hi in v] for k, v in files.colors.items()}
    (folder / f"color{n}.txt").write_text(repr(colors))
    geometry = {k: [tuple(p) for p in v] for k, v in files.geometry.items()}
    (folder / f"pitch{n}.txt").write_text(repr(geometry))
    (folder / f"room{n}.txt").write_text("".join(f"{int(v)}\n" for v in files.room))
    np.savetxt(folder / f"camera_matrix{n}.txt", files.camera_matrix)
    np.savetxt(folder / f"distortion{n}.txt", files.distortion.reshape(1, -1))


# --------------------------------------------------------------------------- the camera


def _as_points(points: object, width: int) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64)
    return arr.reshape(-1, width)


@dataclass(frozen=True)
class Camera:
    """Intrinsics (pixels), distortion and pose (pitch frame -> camera frame, metres)."""

    matrix: np.ndarray  # 3x3
    distortion: np.ndarray  # (5,)
    rvec: np.ndarray  # (3,) Rodrigues rotation, pitch -> camera
    tvec: np.ndarray  # (3,) metres
    size: tuple[int, int] = ORIGINAL_SIZE  # (width, height) pixels

    @property
    def rotation(self) -> np.ndarray:
        """The rotation matrix of `rvec` (read-only; kept while the pose is the same)."""
        return self._pose()[2]

    @property
    def centre_m(self) -> np.ndarray:
        """The camera's optical centre in the pitch frame (x, y, z), metres (read-only)."""
        return self._pose()[3]

    def _pose(self) -> tuple:
        """(rvec bytes, tvec bytes, rotation, centre), computed once per pose: every frame's
        pixel_to_pitch needs them, and a Rodrigues and a product each call cost vision a few
        hundred microseconds a frame as deployed (code out of the caches between frames)."""
        key = (self.rvec.tobytes(), self.tvec.tobytes())
        got = self.__dict__.get("_pose_cache")
        if got is None or got[0] != key[0] or got[1] != key[1]:
            r = cv2.Rodrigues(self.rvec)[0]
            c = -r.T @ self.tvec
            r.setflags(write=False)
            c.setflags(write=False)
            got = (*key, r, c)
            object.__setattr__(self, "_pose_cache", got)  # (not a field: equality and replace() ignore it)
        return got

    @property
    def height_m(self) -> float:
        return float(self.centre_m[2])

    def pitch_to_pixel(self, points_m: object, height_m: float | np.ndarray = 0.0,
                       distort: bool = True) -> np.ndarray:
        """Pitch points (N, 2) metres at `height_m` above the pitch -> raw pixels (N, 2).

        `distort=False` gives the ideal pinhole pixels (no lens distortion).
        """
        xy = _as_points(points_m, 2)
        obj = np.empty((len(xy), 3))
        obj[:, :2] = xy
        obj[:, 2] = height_m
        if len(obj) == 0:
            return np.empty((0, 2))
        dist = self.distortion if distort else np.zeros(5)
        px, _ = cv2.projectPoints(obj, self.rvec, self.tvec, self.matrix, dist)
        return px.reshape(-1, 2)

    def normalised(self, points_px: object, undistort: bool = True) -> np.ndarray:
        """Raw pixels (N, 2) -> normalised image coordinates (x/z, y/z) of the camera frame."""
        px = _as_points(points_px, 2)
        if len(px) == 0:
            return np.empty((0, 2))
        if undistort:
            return undistort_normalised(px, self.matrix, self.distortion)
        k = self.matrix
        return np.column_stack(((px[:, 0] - k[0, 2]) / k[0, 0], (px[:, 1] - k[1, 2]) / k[1, 1]))

    def pixel_to_pitch(self, points_px: object, height_m: float | np.ndarray = 0.0,
                       undistort: bool = True) -> np.ndarray:
        """Raw pixels (N, 2) of points at `height_m` above the pitch -> pitch metres (N, 2).

        The ray through each (undistorted) pixel is cut with the plane z = height_m, which
        corrects the parallax of a robot's plate or the ball's top.
        """
        n = self.normalised(points_px, undistort)
        rays = np.column_stack((n, np.ones(len(n)))) @ self.rotation  # = (R.T @ d.T).T
        c = self.centre_m
        lam = (np.asarray(height_m, dtype=np.float64) - c[2]) / rays[:, 2]
        return c[:2] + rays[:, :2] * np.asarray(lam).reshape(-1, 1)

    def metres_per_pixel(self, height_m: float = 0.0) -> float:
        """Ground sampling at the image centre for things at `height_m`, metres per pixel."""
        return (self.height_m - height_m) / float(self.matrix[0, 0])

    def for_resolution(self, width: int, height: int) -> "Camera":
        """The same lens and pose for a frame of another size: scaled to fit, then centred.

        E.g. 1280x720 from 640x480: scale 1.5, 160 px of margin left and right. Pixel centres
        are at whole coordinates (OpenCV's convention), so a point moves as `rescale_px` says:
        the principal point of a frame decoded at half size is (c + 0.5) / 2 - 0.5, a quarter
        of its pixel off c / 2 (what a plain scaling of the matrix gives).
        """
        w0, h0 = self.size
        s = min(width / w0, height / h0)
        k = self.matrix.copy()
        k[:2, :] *= s
        k[0, 2] += 0.5 * s - 0.5 + (width - w0 * s) / 2.0
        k[1, 2] += 0.5 * s - 0.5 + (height - h0 * s) / 2.0
        return replace(self, matrix=k, size=(int(width), int(height)))


def rescale_px(coord, scale: float, offset: float = 0.0):
    """A pixel coordinate (a number or an array) in an image -> in that image scaled by `scale`
    and moved by `offset` pixels: (u + 0.5) * scale - 0.5 + offset, pixel centres at whole
    coordinates (OpenCV's convention; libjpeg's reduced decoding and INTER_AREA average the
    pixels whose centres these are). `Camera.for_resolution` moves the principal point so."""
    return (coord + 0.5) * scale - 0.5 + offset


def fit_camera(matrix: np.ndarray, distortion: np.ndarray, outline_px: object,
               size: tuple[int, int] = ORIGINAL_SIZE,
               metres_across: float = METRES_ACROSS_IMAGE) -> tuple[Camera, float, float]:
    """The camera pose and pitch size (length_m, width_m) from the outline's 4 raw-pixel corners.

    Corners in the file's order: top-left, top-right, bottom-right, bottom-left.
    """
    matrix = np.asarray(matrix, dtype=np.float64).reshape(3, 3)
    distortion = np.asarray(distortion, dtype=np.float64).reshape(-1)
    corners = _as_points(outline_px, 2)
    w, _ = size
    cy = matrix[1, 2]
    edge = undistort_normalised(np.array([[0.0, cy], [w - 1.0, cy]]), matrix, distortion)
    height = metres_across / float(edge[1, 0] - edge[0, 0])
    n = undistort_normalised(corners, matrix, distortion)
    length = height * (np.linalg.norm(n[1] - n[0]) + np.linalg.norm(n[2] - n[3])) / 2.0
    width = height * (np.linalg.norm(n[3] - n[0]) + np.linalg.norm(n[2] - n[1])) / 2.0
    length, width = round(float(length), 3), round(float(width), 3)
    obj = np.array([[-length / 2, width / 2, 0], [length / 2, width / 2, 0],
                    [length / 2, -width / 2, 0], [-length / 2, -width / 2, 0]], dtype=np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, corners.reshape(-1, 1, 2), matrix, distortion,
                                  flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise ValueError("could not fit the camera pose to the pitch outline")
    cam = Camera(matrix, distortion, rvec.reshape(3), tvec.reshape(3), (int(size[0]), int(size[1])))
    return cam, length, width


# --------------------------------------------------------------------------- the pitch


@dataclass(frozen=True)
class Pitch:
    """A pitch in metres (pitch frame) with the camera that sees it.

    outline_m: the four corners of the outline (top-left, top-right, bottom-right, bottom-left),
    a rectangle of length_m x width_m centred on the origin. left_goal_m / right_goal_m: three
    points (top post, middle, bottom post) on the goal lines. left_defence_m / right_defence_m:
    the defence area polygons. `files` keeps what was read, `geometry_px` the raw-pixel polygons.
    """

    number: int
    length_m: float
    width_m: float
    camera: Camera
    outline_m: np.ndarray
    left_goal_m: np.ndarray
    right_goal_m: np.ndarray
    left_defence_m: np.ndarray
    right_defence_m: np.ndarray
    geometry_px: dict[str, list[Point]] = field(default_factory=dict)
    files: OriginalFiles | None = None

    def pitch_to_pixel(self, points_m: object, height_m: float | np.ndarray = 0.0,
                       distort: bool = True) -> np.ndarray:
        """Pitch metres (N, 2) at `height_m` -> raw pixels (N, 2). See `Camera.pitch_to_pixel`."""
        return self.camera.pitch_to_pixel(points_m, height_m, distort)

    def pixel_to_pitch(self, points_px: object, height_m: float | np.ndarray = 0.0,
                       undistort: bool = True) -> np.ndarray:
        """Raw pixels (N, 2) -> pitch metres (N, 2) at `height_m`. See `Camera.pixel_to_pitch`."""
        return self.camera.pixel_to_pitch(points_px, height_m, undistort)

    def for_resolution(self, width: int, height: int) -> "Pitch":
        """The same pitch seen by the same camera giving frames of (width, height) pixels."""
        cam = self.camera.for_resolution(width, height)
        geo = {k: [tuple(int(round(v)) for v in p) for p in cam.pitch_to_pixel(self._metres(k))]
               for k in self.geometry_px}
        return replace(self, camera=cam, geometry_px=geo)

    def _metres(self, name: str) -> np.ndarray:
        return {"pitch": self.outline_m, "leftgoal": self.left_goal_m, "rightgoal": self.right_goal_m,
                "leftdefend": self.left_defence_m, "rightdefend": self.right_defence_m}[name]

    def contains(self, points_m: object, margin_m: float = 0.0) -> np.ndarray:
        """True for points inside the outline grown by `margin_m` (metres), shape (N,)."""
        xy = _as_points(points_m, 2)
        return ((np.abs(xy[:, 0]) <= self.length_m / 2 + margin_m)
                & (np.abs(xy[:, 1]) <= self.width_m / 2 + margin_m))


def pitch_from_files(files: OriginalFiles, size: tuple[int, int] = ORIGINAL_SIZE) -> Pitch:
    """Build the metric pitch and fitted camera from the original files."""
    geo = files.geometry
    cam, length, width = fit_camera(files.camera_matrix, files.distortion, geo["pitch"], size)
    outline = np.array([[-length / 2, width / 2], [length / 2, width / 2],
                        [length / 2, -width / 2], [-length / 2, -width / 2]])

    def metres(name: str) -> np.ndarray:
        return cam.pixel_to_pitch(geo[name], 0.0)

    return Pitch(files.number, length, width, cam, outline, metres("leftgoal"), metres("rightgoal"),
                 metres("leftdefend"), metres("rightdefend"), dict(geo), files)


def load_pitch(number: int = 0, folder: str | Path | None = None) -> Pitch:
    """Pitch `number` from the original files in `folder` (default: the bundled copies)."""
    return pitch_from_files(read_original(folder or BUNDLED, number))


_DEFAULT: Pitch | None = None


def default_pitch() -> Pitch:
    """Pitch 0 from the bundled files, built once."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = load_pitch(0)
    return _DEFAULT


def pitch_to_pixel(points_m: object, height_m: float | np.ndarray = 0.0) -> np.ndarray:
    """Pitch metres (N, 2) at `height_m` -> raw pixels (N, 2) on the default pitch (pitch 0)."""
    return default_pitch().pitch_to_pixel(points_m, height_m)


def pixel_to_pitch(points_px: object, height_m: float | np.ndarray = 0.0) -> np.ndarray:
    """Raw pixels (N, 2) -> pitch metres (N, 2) at `height_m` on the default pitch (pitch 0)."""
    return default_pitch().pixel_to_pitch(points_px, height_m)
