"""Venus messages as the views Foxglove and Lichtblick draw natively (pure functions, no bus).

- a camera frame (vision's annotated feed, or a raw frame) -> `foxglove.CompressedImage`;
- a world state (vision's, or the simulator's truth) -> `foxglove.SceneUpdate` in the `pitch`
  frame: the pitch's lines, each robot as a box in its team's colour with a heading arrow and
  its id, the ball as a sphere;
- a world state -> `foxglove.ImageAnnotations` over the feed: each robot's plate circled and
  numbered with its heading, the ball circled (the feed's own drawing, as vision's annotate.py);
- a field map -> `foxglove.Grid` of float32 potential, force_x, force_y, in the pitch frame.
"""
from __future__ import annotations

import math

import numpy as np
from foxglove import messages as fg

from schemas.messages import CameraFrame, FieldMap, GroundTruth, Pitch, Robot, WorldState

FRAME = "pitch"  # the scene's frame id: the pitch frame of schemas/README.md (metres, origin at the centre spot)
CAMERA_FRAME_ID = "camera"

ROBOT_SIZE_M = 0.20  # a robot's square chassis (the specification's 20 cm)
ROBOT_HEIGHT_M = 0.12
BALL_DIAMETER_M = 0.05
LINE_M = 0.01

TEAM_RGB = {"yellow": (1.0, 0.85, 0.0), "blue": (0.1, 0.45, 1.0)}
MARKER_RGB = {"green": (0.0, 0.8, 0.0), "pink": (1.0, 0.35, 0.8)}
ORDER = ("yellow-green", "yellow-pink", "blue-green", "blue-pink")  # numbered as on vision's feed


def timestamp(stamp_ns: int) -> fg.Timestamp:
    return fg.Timestamp(sec=stamp_ns // 1_000_000_000, nsec=stamp_ns % 1_000_000_000)


def _colour(rgb: tuple[float, float, float], a: float = 1.0) -> fg.Color:
    return fg.Color(r=rgb[0], g=rgb[1], b=rgb[2], a=a)


def _yaw(heading: float) -> fg.Quaternion:
    return fg.Quaternion(x=0.0, y=0.0, z=math.sin(heading / 2), w=math.cos(heading / 2))


def _pose(x: float, y: float, z: float = 0.0, heading: float = 0.0) -> fg.Pose:
    return fg.Pose(position=fg.Vector3(x=x, y=y, z=z), orientation=_yaw(heading))


# --------------------------------------------------------------------------- images


def compressed_image(frame: CameraFrame) -> fg.CompressedImage | None:
    """A JPEG or PNG frame as the viewers' compressed image (None for raw bgr8)."""
    if frame.encoding not in ("jpeg", "png"):
        return None
    return fg.CompressedImage(timestamp=timestamp(frame.stamp_ns), frame_id=CAMERA_FRAME_ID, data=frame.data,
                              format=frame.encoding)


def image_annotations(world: WorldState, our_robot: str = ORDER[0]) -> fg.ImageAnnotations:
    """Vision's plates and ball over the feed, in raw-image pixels (px, py)."""
    t = timestamp(world.stamp_ns)
    order = [our_robot] + [o for o in ORDER if o != our_robot]
    circles, points, texts = [], [], []
    for r in world.robots:
        if not (r.visible or r.ghost):
            continue
        rid = r.robot_id
        colour = _colour((0.3, 0.5, 1.0)) if r.ghost else _colour((1.0, 1.0, 1.0))
        circles.append(fg.CircleAnnotation(timestamp=t, position=fg.Point2(x=r.px, y=r.py), diameter=32.0,
                                           thickness=1.5, outline_color=colour,
                                           fill_color=_colour(TEAM_RGB[r.team], 0.15)))
        tip = fg.Point2(x=r.px + 20 * math.cos(r.heading), y=r.py - 20 * math.sin(r.heading))
        points.append(fg.PointsAnnotation(timestamp=t, type=fg.PointsAnnotationType.LineList,
                                          points=[fg.Point2(x=r.px, y=r.py), tip], outline_color=colour,
                                          thickness=1.5))
        number = order.index(rid) if rid in order else -1
        texts.append(fg.TextAnnotation(timestamp=t, position=fg.Point2(x=r.px + 12, y=r.py - 10),
                                       text=f"{number} {rid}" + (" (lifted)" if r.ghost else ""), font_size=12.0,
                                       text_color=colour, background_color=_colour((0.0, 0.0, 0.0), 0.5)))
    b = world.ball
    if b.visible or b.imaginary:
        colour = _colour((1.0, 0.0, 0.0)) if b.visible else _colour((1.0, 0.65, 0.0))
        circles.append(fg.CircleAnnotation(timestamp=t, position=fg.Point2(x=b.px, y=b.py), diameter=16.0,
                                           thickness=2.0, outline_color=colour, fill_color=_colour((0, 0, 0), 0.0)))
    return fg.ImageAnnotations(circles=circles, points=points, texts=texts)


# --------------------------------------------------------------------------- the scene


def pitch_lines(p: Pitch) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The pitch's walls, halfway line, goals and defence areas as segments (metres)."""
    if p.length_m <= 0 or p.width_m <= 0:
        return []
    hx, hy = p.length_m / 2, p.width_m / 2
    gw = min(p.goal_width_m, p.width_m) / 2
    segs = [((-hx, -hy), (hx, -hy)), ((-hx, hy), (hx, hy)), ((0.0, -hy), (0.0, hy))]
    for sx in (-1.0, 1.0):
        x = sx * hx
        if gw > 0:  # the end wall with its opening, and the goal box behind it
            segs += [((x, -hy), (x, -gw)), ((x, gw), (x, hy))]
            back = x + sx * p.goal_depth_m
            segs += [((x, -gw), (back, -gw)), ((back, -gw), (back, gw)), ((back, gw), (x, gw))]
        else:
            segs.append(((x, -hy), (x, hy)))
        if p.defence_depth_m > 0 and p.defence_width_m > 0:
            dx, dy = x - sx * p.defence_depth_m, p.defence_width_m / 2
            segs += [((x, -dy), (dx, -dy)), ((dx, -dy), (dx, dy)), ((dx, dy), (x, dy))]
    return segs


def pitch_entity(p: Pitch, stamp_ns: int) -> fg.SceneEntity:
    pts = []
    for a, b in pitch_lines(p):
        pts += [fg.Point3(x=a[0], y=a[1], z=0.0), fg.Point3(x=b[0], y=b[1], z=0.0)]
    line = fg.LinePrimitive(type=fg.LinePrimitiveLineType.LineList, pose=_pose(0, 0), thickness=LINE_M,
                            points=pts, color=_colour((1.0, 1.0, 1.0), 0.9))
    return fg.SceneEntity(timestamp=timestamp(stamp_ns), frame_id=FRAME, id="pitch", lines=[line] if pts else [])


def robot_entity(r: Robot, stamp_ns: int, prefix: str, alpha: float) -> fg.SceneEntity:
    seen = r.visible and not r.ghost
    a = alpha if seen else alpha * 0.35
    body = fg.CubePrimitive(pose=_pose(r.x, r.y, ROBOT_HEIGHT_M / 2, r.heading),
                            size=fg.Vector3(x=ROBOT_SIZE_M, y=ROBOT_SIZE_M, z=ROBOT_HEIGHT_M),
                            color=_colour(TEAM_RGB[r.team], a))
    plate = fg.CubePrimitive(pose=_pose(r.x, r.y, ROBOT_HEIGHT_M + 0.005, r.heading),
                             size=fg.Vector3(x=ROBOT_SIZE_M * 0.5, y=ROBOT_SIZE_M * 0.5, z=0.01),
                             color=_colour(MARKER_RGB[r.marker], a))
    arrow = fg.ArrowPrimitive(pose=_pose(r.x, r.y, ROBOT_HEIGHT_M + 0.02, r.heading), shaft_length=0.16,
                              shaft_diameter=0.015, head_length=0.06, head_diameter=0.04,
                              color=_colour((1.0, 1.0, 1.0), a))
    label = fg.TextPrimitive(pose=_pose(r.x, r.y, ROBOT_HEIGHT_M + 0.12), billboard=True, font_size=14.0,
                             scale_invariant=True, color=_colour((1.0, 1.0, 1.0), max(a, 0.6)),
                             text=r.robot_id + (" (lifted)" if r.ghost else "" if r.visible else " (lost)"))
    return fg.SceneEntity(timestamp=timestamp(stamp_ns), frame_id=FRAME, id=f"{prefix}{r.robot_id}",
                          cubes=[body, plate], arrows=[arrow], texts=[label])


def ball_entity(world: WorldState | GroundTruth, stamp_ns: int, prefix: str, alpha: float) -> fg.SceneEntity:
    b = world.ball
    rgb = (1.0, 0.1, 0.0) if b.visible else (1.0, 0.6, 0.0)
    a = alpha if (b.visible or b.imaginary) else alpha * 0.3
    sphere = fg.SpherePrimitive(pose=_pose(b.x, b.y, BALL_DIAMETER_M / 2),
                                size=fg.Vector3(x=BALL_DIAMETER_M, y=BALL_DIAMETER_M, z=BALL_DIAMETER_M),
                                color=_colour(rgb, a))
    return fg.SceneEntity(timestamp=timestamp(stamp_ns), frame_id=FRAME, id=f"{prefix}ball", spheres=[sphere])


def scene_update(world: WorldState | GroundTruth, pitch: Pitch | None, prefix: str = "",
                 alpha: float = 1.0) -> fg.SceneUpdate:
    """The world as entities that replace the previous ones (same ids); the pitch's lines go with
    every update, so a viewer that connects late draws them at once."""
    entities = []
    if pitch is not None:
        entities.append(pitch_entity(pitch, world.stamp_ns))
    entities += [robot_entity(r, world.stamp_ns, prefix, alpha) for r in world.robots]
    entities.append(ball_entity(world, world.stamp_ns, prefix, alpha))
    return fg.SceneUpdate(entities=entities)


# --------------------------------------------------------------------------- the field map

GRID_FIELDS = ("potential", "force_x", "force_y")


def grid(fm: FieldMap) -> fg.Grid | None:
    """The field map as a grid of cells (potential, force_x, force_y as float32), or None when
    its arrays do not hold rows x cols values."""
    n = fm.rows * fm.cols
    if n == 0 or any(len(getattr(fm, f)) != n for f in GRID_FIELDS):
        return None
    cells = np.empty((n, len(GRID_FIELDS)), dtype="<f4")
    for i, f in enumerate(GRID_FIELDS):
        cells[:, i] = getattr(fm, f)
    res = fm.resolution
    fields = [fg.PackedElementField(name=f, offset=4 * i, type=fg.PackedElementFieldNumericType.Float32)
              for i, f in enumerate(GRID_FIELDS)]
    # FieldMap cell (i, j) is centred at (x0 + j res, y0 + i res); a Grid's pose is its corner
    return fg.Grid(timestamp=timestamp(fm.stamp_ns), frame_id=FRAME, pose=_pose(fm.x0 - res / 2, fm.y0 - res / 2),
                   column_count=fm.cols, cell_size=fg.Vector2(x=res, y=res), row_stride=fm.cols * 4 * len(GRID_FIELDS),
                   cell_stride=4 * len(GRID_FIELDS), fields=fields, data=cells.tobytes())
