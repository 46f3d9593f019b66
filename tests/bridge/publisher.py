"""A stand-in for vision and fieldmap in the bridge's tests: a world (30 Hz), the annotated feed
(10 Hz, a real JPEG of pitch 0), a field map per robot (2 Hz) and the referee (10 Hz), from their
own process so a test can kill it.

    python -m tests.bridge.publisher --connect tcp/127.0.0.1:PORT --namespace NS
"""
from __future__ import annotations

import argparse
import math

import cv2
import numpy as np

from schemas import keys
from schemas.messages import Ball, CameraFrame, FieldMap, Pitch, Referee, Robot, WorldState, now_ns
from venus import bus

ROBOTS = (("yellow", "green"), ("yellow", "pink"), ("blue", "green"), ("blue", "pink"))
ROWS, COLS, RES = 12, 16, 0.15


def world(i: int) -> WorldState:
    t = i / 30
    robots = [Robot(team=team, marker=marker, x=-0.9 + 0.6 * k + 0.1 * math.sin(t), y=0.3 * math.cos(t + k),
                    heading=0.5 * k + t, visible=True, px=100.0 + 120 * k, py=240.0 + 20 * math.sin(t))
              for k, (team, marker) in enumerate(ROBOTS)]
    return WorldState(stamp_ns=now_ns(), frame_seq=i, robots=robots,
                      ball=Ball(x=0.2 * math.sin(t), y=0.1, visible=True, px=320.0, py=200.0))


def field_map(robot: str, i: int) -> FieldMap:
    n = ROWS * COLS
    return FieldMap(stamp_ns=now_ns(), robot=robot, state="ATTACK", x0=-1.1, y0=-0.8, resolution=RES, rows=ROWS,
                    cols=COLS, potential=[float((j + i) % 23) for j in range(n)],
                    force_x=[math.cos(j) for j in range(n)], force_y=[math.sin(j) for j in range(n)])


def main() -> int:
    p = argparse.ArgumentParser()
    bus.add_session_arguments(p)
    args = p.parse_args()
    img = np.full((480, 640, 3), (40, 110, 40), np.uint8)
    cv2.circle(img, (320, 200), 8, (0, 0, 255), -1)
    jpeg = cv2.imencode(".jpg", img)[1].tobytes()
    with bus.Node("test-publisher", bus.SessionOptions.from_args(args)) as node:
        w, feed, ref = node.publisher(keys.WORLD), node.publisher(keys.FEED), node.publisher(keys.REFEREE)
        maps = {f"{t}-{m}": node.publisher(keys.FIELD_MAP, robot=f"{t}-{m}") for t, m in ROBOTS[:2]}
        i = 0
        while node.sleep(1 / 30):
            i += 1
            w.put(world(i))
            if i % 3 == 0:
                feed.put(CameraFrame(stamp_ns=now_ns(), seq=i, width_px=640, height_px=480, data=jpeg))
                ref.put(Referee(stamp_ns=now_ns(), phase="play", match_time_s=i / 30,
                                pitch=Pitch(length_m=2.4, width_m=1.6, goal_width_m=0.5, goal_depth_m=0.1,
                                            defence_depth_m=0.3, defence_width_m=0.8)))
            if i % 15 == 0:
                for r, pub in maps.items():
                    pub.put(field_map(r, i))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
