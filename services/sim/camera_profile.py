"""Camera profiles: what the simulator's camera does to a rendered scene before vision sees it.

    cam = ProfiledCamera(pitch, "recording", seed=3)     # or "clean": today's renderer, JPEG 80
    shot = cam.shoot(truth, t_s)                        # t_s: seconds since the camera started
    shot.jpeg                                           # the bytes a camera_frame carries
    shot.image()                                        # decoded BGR (what vision decodes)
    shot.spots                                          # render.Spot list: ground truth at t_s

The **recording** profile is what the lab's recordings look like (640x480 JPEGs of an analogue
interlaced camera), built from the rendered scene (services/sim/render.py, drawn without its
own noise) in the order a camera does it:
1. **Interlacing.** The even rows are one field and the odd rows another, captured `field_dt_s`
   apart (the scene at t - dt/2 and t + dt/2, moved by the truth's velocities): moving plates
   comb by half their motion each way, spinning ones by half their turn. Each field has its own
   exposure (motion blur over `field_exposure_s`); mains flicker beats against the field rate,
   so the two fields differ slightly in brightness.
2. **Exposure in linear light**, varying across the pitch and over time: a global gain hunting
   slowly (auto exposure), a dim region (a corner far from the lights, static), and over-exposed
   hot spots that drift over the other half of the pitch with a flare (veiling glare: light
   added to every channel) that waxes and wanes; clipped at the sensor's full well.
3. **Colour**: far less saturation than the scene; highlight compression (the chroma falls off
   above a luma knee, so the brightest colours, a plate's yellow centre first, wash out in a
   hot spot while darker ones keep some colour); and a white balance and hue that drift
   between calibration and play: nothing changes for `calibration_s`, then over `drift_s`
   the channel gains, the hue (a rotation of the chroma plane) and the saturation move to
   their end values, where they stay.
4. **Sensor noise** (Gaussian, per channel) and the analogue chroma's narrow band (colour
   smeared along the rows).
5. **JPEG** at a low quality, chroma subsampled 4:2:0 (and quantised by the standard chroma
   table, coarser than luma's): the 16x16 colour blocks of the recordings.

The profile's spatial maps are in pitch metres (so a scene can put a plate in a hot spot or the
dim corner: `hot_spots_m(t)`, `dim_centre_m`), evaluated on a coarse grid and interpolated.
Ground truth is the scene at t_s exactly as `Renderer.render` gives it (the mean of the two
fields' spots, which are symmetric about t_s). Pure: no I/O, no Zenoh.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import cv2
import numpy as np
from msgspec import structs

from schemas.messages import GroundTruth
from services.sim.field import Field
from services.sim.render import RenderOptions, Renderer, Spot
from venus.pitch import Pitch

PROFILES = ("clean", "recording")
CLEAN_JPEG_QUALITY = 80  # what the simulator has always published


@dataclass(frozen=True)
class RecordingProfile:
    """The lab recordings' camera. Gains are in linear light; times in seconds."""

    field_dt_s: float = 1.0 / 60.0  # the odd field is captured this long after the even one
    field_exposure_s: float = 1.0 / 120.0  # each field's shutter (its motion blur)
    exposure: float = 1.35  # brighter than the scene overall
    auto_exposure: float = 0.12  # the global gain hunts by this fraction ...
    auto_exposure_period_s: float = 6.5  # ... this slowly
    flicker: float = 0.03  # mains flicker: the fields' gains differ by up to this fraction
    flicker_beat_hz: float = 10.0
    dim_depth: float = 0.75  # a dim region: the gain falls by this fraction at its centre
    dim_sigma_m: float = 0.6
    hot_spots: int = 2  # over-exposed regions drifting across the pitch
    hot_sigma_m: float = 0.3
    hot_gain: float = 0.7  # extra gain at a hot spot's centre
    hot_flare: float = 0.2  # glare added at its centre (fraction of full scale), waxing and waning
    hot_speed_mps: float = 0.08
    saturation: float = 0.5  # chroma gain from the scene to the recording
    highlight_knee: float = 0.8  # above this luma (0..1) the chroma is compressed ...
    highlight_chroma: float = 0.2  # ... down to this fraction at white (the brightest colours go first)
    calibration_s: float = 1.5  # colours as at calibration for this long ...
    drift_s: float = 6.0  # ... then drifting to the values below over this long
    drift_hue_deg: float = 14.0  # chroma rotation at the end of the drift (OpenCV hue: half)
    drift_saturation: float = 0.8  # saturation multiplied by this at the end
    drift_wb: tuple[float, float, float] = (0.9, 1.0, 1.1)  # B, G, R linear gains at the end
    noise_sigma: float = 4.5  # grey levels, per channel
    chroma_smear_px: int = 5  # the analogue chroma's bandwidth, along the rows
    jpeg_quality: int = 40  # 4:2:0
    seed: int = 0  # hot spots' paths, the dim corner, the phases of the slow changes


class Shot(NamedTuple):
    jpeg: bytes
    spots: list[Spot]
    truth: GroundTruth
    stamp_s: float

    def image(self, flags: int = cv2.IMREAD_COLOR) -> np.ndarray:
        return cv2.imdecode(np.frombuffer(self.jpeg, np.uint8), flags)


_GRID = (80, 60)  # the spatial maps' grid (w, h), interpolated to the frame
_GAMMA = 2.2


def _smoothstep(x: float) -> float:
    x = min(1.0, max(0.0, x))
    return x * x * (3.0 - 2.0 * x)


def at_time(truth: GroundTruth, dt: float) -> GroundTruth:
    """The scene dt seconds later, everything moving on at its velocity (a field's offset)."""
    robots = [structs.replace(r, x=r.x + r.vx * dt, y=r.y + r.vy * dt, heading=r.heading + r.omega * dt)
              for r in truth.robots]
    b = truth.ball
    return structs.replace(truth, robots=robots, ball=structs.replace(b, x=b.x + b.vx * dt, y=b.y + b.vy * dt))


class ProfiledCamera:
    """The simulator's camera under one profile ('clean' or 'recording', or a RecordingProfile)."""

    def __init__(self, pitch: Pitch, profile: str | RecordingProfile = "recording", seed: int = 0,
                 field_m: Field | None = None, render_options: RenderOptions | None = None) -> None:
        if isinstance(profile, str):
            if profile not in PROFILES:
                raise ValueError(f"camera profile must be one of {', '.join(PROFILES)}, not {profile!r}")
            profile = RecordingProfile(seed=seed) if profile == "recording" else None
        self.profile: RecordingProfile | None = profile
        self.pitch = pitch
        self.rng = np.random.default_rng(seed + 1)
        base = render_options or RenderOptions(seed=seed + 7)
        if profile is None:
            self.renderer = Renderer(pitch, field_m, base)
            return
        # the scene without the renderer's own noise (the sensor's comes later), each field's shutter
        self.renderer = Renderer(pitch, field_m, replace(base, noise_sigma=0.0, exposure_s=profile.field_exposure_s))
        self._setup(profile)

    @property
    def name(self) -> str:
        return "clean" if self.profile is None else "recording"

    # ------------------------------------------------------------------ the slow changes

    def _setup(self, p: RecordingProfile) -> None:
        rng = np.random.default_rng(p.seed + 1000)
        w, h = self.pitch.camera.size
        gw, gh = _GRID
        uu, vv = np.meshgrid((np.arange(gw) + 0.5) * w / gw - 0.5, (np.arange(gh) + 0.5) * h / gh - 0.5)
        self._grid_m = self.pitch.pixel_to_pitch(np.column_stack((uu.ravel(), vv.ravel())), 0.0).reshape(gh, gw, 2)
        hl, hw = self.pitch.length_m / 2, self.pitch.width_m / 2
        corner = rng.integers(4)
        self.dim_centre_m = (hl * (0.85 if corner % 2 else -0.85), hw * (0.8 if corner // 2 else -0.8))
        d2 = ((self._grid_m[..., 0] - self.dim_centre_m[0]) ** 2 + (self._grid_m[..., 1] - self.dim_centre_m[1]) ** 2)
        self._dim = (1.0 - p.dim_depth * np.exp(-d2 / (2 * p.dim_sigma_m ** 2))).astype(np.float32)
        # hot spots: slow Lissajous paths over the pitch, each with its own phases
        self._hot = [(rng.uniform(0, 2 * np.pi, 4), rng.uniform(0.7, 1.3, 2)) for _ in range(p.hot_spots)]
        self._phase = rng.uniform(0, 2 * np.pi, 4)
        self._lin = np.repeat(((np.arange(256, dtype=np.float32) / 255.0) ** _GAMMA)[None, :, None], 3, axis=2)
        # the sensor's noise bank, as the renderer's: a random window of one of a few frames
        bank = np.random.default_rng(p.seed + 2000).normal(0.0, p.noise_sigma, size=(3, h + 48, w, 3))
        self._noise = bank.astype(np.float32)

    def hot_spots_m(self, t: float) -> list[tuple[float, float, float]]:
        """(x, y, flare) of each over-exposed spot at time t: pitch metres, flare 0..hot_flare."""
        p = self.profile
        hl, hw = self.pitch.length_m / 2, self.pitch.width_m / 2
        out = []
        # the lights are on the far side from the dim corner: the hot spots roam there
        cx, cy = -0.35 * self.dim_centre_m[0], -0.35 * self.dim_centre_m[1]
        for (ph, k) in self._hot:
            # about hot_speed_mps along a path over half the pitch
            wx = p.hot_speed_mps * k[0] / (0.5 * hl)
            wy = p.hot_speed_mps * k[1] / (0.5 * hw)
            x = cx + 0.55 * hl * math.sin(wx * t + ph[0])
            y = cy + 0.55 * hw * math.sin(wy * t + ph[1])
            flare = p.hot_flare * (0.55 + 0.45 * math.sin(2 * math.pi * t / 4.3 + ph[2]))
            out.append((x, y, flare))
        return out

    def drift(self, t: float) -> float:
        """0 until calibration_s, then up to 1 over drift_s."""
        p = self.profile
        return _smoothstep((t - p.calibration_s) / p.drift_s) if p.drift_s > 0 else float(t >= p.calibration_s)

    def _maps(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Gain and flare over the frame at time t, (h, w) float32 each."""
        p = self.profile
        g = p.exposure * (1.0 + p.auto_exposure * math.sin(2 * math.pi * t / p.auto_exposure_period_s + self._phase[0]))
        gain = self._dim * np.float32(g)
        flare = np.zeros_like(gain)
        gx, gy = self._grid_m[..., 0], self._grid_m[..., 1]
        for x, y, f in self.hot_spots_m(t):
            bump = np.exp(-((gx - x) ** 2 + (gy - y) ** 2) / (2 * p.hot_sigma_m ** 2)).astype(np.float32)
            gain = gain * (1.0 + p.hot_gain * bump)
            flare += f * bump
        w, h = self.pitch.camera.size
        return (cv2.resize(gain, (w, h), interpolation=cv2.INTER_LINEAR),
                cv2.resize(flare, (w, h), interpolation=cv2.INTER_LINEAR))

    # ------------------------------------------------------------------ a frame

    def shoot(self, truth: GroundTruth, t_s: float) -> Shot:
        if self.profile is None:
            frame = self.renderer.render(truth, self.rng)
            ok, buf = cv2.imencode(".jpg", frame.image, [cv2.IMWRITE_JPEG_QUALITY, CLEAN_JPEG_QUALITY])
            return Shot(buf.tobytes(), frame.spots, truth, t_s)
        p = self.profile
        half = p.field_dt_s / 2
        a = self.renderer.render(at_time(truth, -half), self.rng)
        b = self.renderer.render(at_time(truth, half), self.rng)
        img = a.image
        img[1::2] = b.image[1::2]
        out = self._develop(img, t_s)
        # (OpenCV's separate luma and chroma qualities force 4:4:4: one quality, the standard
        # tables, whose chroma steps are the coarser)
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, p.jpeg_quality,
                                             cv2.IMWRITE_JPEG_SAMPLING_FACTOR, cv2.IMWRITE_JPEG_SAMPLING_FACTOR_420])
        spots = [sa._replace(x_m=(sa.x_m + sb.x_m) / 2, y_m=(sa.y_m + sb.y_m) / 2, px=(sa.px + sb.px) / 2,
                             py=(sa.py + sb.py) / 2, visible=sa.visible and sb.visible)
                 for sa, sb in zip(a.spots, b.spots)]
        return Shot(buf.tobytes(), spots, truth, t_s)

    def _develop(self, img: np.ndarray, t: float) -> np.ndarray:
        """Exposure, colour, noise and chroma smear of an interlaced scene (uint8 BGR in and out)."""
        p = self.profile
        h, w = img.shape[:2]
        gain, flare = self._maps(t)
        beat = 1.0 + p.flicker * math.sin(2 * math.pi * p.flicker_beat_hz * t + self._phase[1])
        gain[1::2] *= np.float32(beat)  # the odd field, a mains half-cycle later
        k = self.drift(t)
        wb = [np.float32(1.0 + (e - 1.0) * k) for e in p.drift_wb]
        lin = cv2.LUT(img, self._lin)
        cv2.multiply(lin, cv2.merge([gain * wb[0], gain * wb[1], gain * wb[2]]), dst=lin)
        cv2.add(lin, cv2.merge([flare, flare, flare]), dst=lin)
        cv2.threshold(lin, 1.0, 1.0, cv2.THRESH_TRUNC, dst=lin)  # the sensor's full well
        cv2.pow(lin, 1.0 / _GAMMA, dst=lin)
        sat = p.saturation * (1.0 + (p.drift_saturation - 1.0) * k)
        colour = cv2.transform(lin, _colour_matrix(sat, math.radians(p.drift_hue_deg * k)))
        luma = cv2.transform(lin, _LUMA * 255.0)
        luma3 = cv2.merge([luma, luma, luma])
        cv2.subtract(colour, luma3, dst=colour)  # the chroma alone (as colour differences)
        # highlights: the chroma falls off above the knee (a camera's highlight compression)
        lo = p.highlight_chroma
        k_hi = (255.0 - luma) * np.float32((1.0 - lo) / (255.0 * (1.0 - p.highlight_knee))) + np.float32(lo)
        np.clip(k_hi, lo, 1.0, out=k_hi)
        cv2.multiply(colour, cv2.merge([k_hi, k_hi, k_hi]), dst=colour)
        if p.chroma_smear_px > 1:  # smeared along the rows
            cv2.blur(colour, (p.chroma_smear_px, 1), dst=colour)
        cv2.add(colour, luma3, dst=colour)
        if p.noise_sigma > 0:
            bank = self._noise[int(self.rng.integers(len(self._noise)))]
            off = int(self.rng.integers(bank.shape[0] - h + 1))
            return cv2.add(colour, bank[off:off + h], dtype=cv2.CV_8U)  # saturated to 0..255
        return cv2.add(colour, np.zeros_like(colour), dtype=cv2.CV_8U)


# luma and chroma (BGR order): Y, Cr = 0.713 (R - Y), Cb = 0.564 (B - Y), as OpenCV's YCrCb
_LUMA = np.array([[0.114, 0.587, 0.299]], np.float32)
_YCC = np.vstack([_LUMA[0], 0.713 * (np.array([0, 0, 1.0]) - _LUMA[0]), 0.564 * (np.array([1.0, 0, 0]) - _LUMA[0])])


def _colour_matrix(sat: float, angle: float) -> np.ndarray:
    """BGR (0..1) -> BGR (0..255): chroma scaled by `sat` and turned by `angle` (radians; a
    positive angle moves hues R -> G -> B, as OpenCV's hue grows), luma kept."""
    c, s = sat * math.cos(angle), sat * math.sin(angle)
    turn = np.array([[1.0, 0, 0], [0, c, s], [0, -s, c]])  # on (Y, Cr, Cb)
    return (np.linalg.inv(_YCC) @ turn @ _YCC * 255.0).astype(np.float32)
