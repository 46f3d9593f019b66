"""The original team's grouping, for comparison: every thresholded pixel in one mask, K-means.

K is the number of spots expected (five per plate of the robots expected plus the ball); the
colour of a cluster is read at its centre pixel, then the minimum area per colour applies.
Returns the same `Spots` as the SpotFinder, so the rest of the pipeline runs unchanged.
"""
from __future__ import annotations

import cv2
import numpy as np

from services.vision.spots import COLOURS, Spots, Thresholds, threshold


def kmeans_spots(frame: np.ndarray, thresholds: Thresholds, k: int = 21, blur: int = 5) -> Spots:
    hsv = cv2.cvtColor(cv2.GaussianBlur(frame, (blur, blur), 0), cv2.COLOR_BGR2HSV)
    labels = np.zeros(hsv.shape[:2], np.uint8)
    for ci, name in enumerate(COLOURS):
        m = threshold(hsv, thresholds.get(name, []))
        labels[m > 0] = ci + 1
    ys, xs = np.nonzero(labels)
    if len(xs) < k:
        return Spots.empty()
    pts = np.column_stack((xs, ys)).astype(np.float32)
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 10, 0.5)
    _, lab, centres = cv2.kmeans(pts, k, None, crit, 1, cv2.KMEANS_PP_CENTERS)
    lab = lab.ravel()
    counts = np.bincount(lab, minlength=k)
    cols, cx, cy, area = [], [], [], []
    for j in range(k):
        x, y = centres[j]
        c = labels[int(round(y)), int(round(x))]
        if c == 0 or counts[j] < 4:
            continue
        cols.append(c - 1)
        cx.append(float(x))
        cy.append(float(y))
        area.append(float(counts[j]))
    return Spots(np.array(cols, dtype=int), np.array(cx), np.array(cy), np.array(area))
