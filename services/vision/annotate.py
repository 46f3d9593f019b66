"""The annotated feed: spots circled in their colour, robots numbered, ghosts in blue, the ball."""
from __future__ import annotations

import math

import cv2
import numpy as np

from services.vision.pipeline import FrameResult
from services.vision.spots import COLOURS
from venus.pitch import rescale_px

DRAW_BGR = {"red": (0, 0, 255), "yellow": (0, 230, 255), "blue": (255, 120, 0),
            "green": (0, 220, 0), "pink": (200, 80, 255)}
ORDER = ("yellow-green", "yellow-pink", "blue-green", "blue-pink")  # numbered 0..3


def annotate(frame: np.ndarray, result: FrameResult, our_robot: str = "yellow-green", scale: float = 1.0) -> np.ndarray:
    """The feed: `frame` at the camera's size; `scale`: how much smaller the frame the result
    came from was (its spots are drawn scaled up; the world's pixels are the camera's)."""
    img = frame.copy()
    s = result.spots
    for i in range(len(s)):
        r = max(3, int(scale * math.sqrt(s.area[i] / math.pi)) + 2)
        centre = (int(round(rescale_px(s.x[i], scale))), int(round(rescale_px(s.y[i], scale))))
        cv2.circle(img, centre, r, DRAW_BGR[COLOURS[s.colour[i]]], 1, cv2.LINE_AA)
    order = [our_robot] + [o for o in ORDER if o != our_robot]
    for r in result.world.robots:
        n = order.index(f"{r.team}-{r.marker}")
        colour = (255, 0, 0) if r.ghost else (255, 255, 255)
        p = (int(r.px), int(r.py))
        if r.visible or r.ghost:
            cv2.putText(img, str(n), (p[0] + 12, p[1] - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1, cv2.LINE_AA)
            cv2.circle(img, p, 16, colour, 1, cv2.LINE_AA)
            cv2.line(img, p, (int(p[0] + 20 * math.cos(r.heading)), int(p[1] - 20 * math.sin(r.heading))), colour, 1)
    b = result.world.ball
    if b.visible or b.imaginary:
        cv2.circle(img, (int(b.px), int(b.py)), 8, (0, 0, 255) if b.visible else (0, 165, 255), 2, cv2.LINE_AA)
    return img


def jpeg(img: np.ndarray, quality: int = 80) -> bytes:
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return buf.tobytes() if ok else b""
