"""The bridge's views as pure functions: what the viewers are sent for each Venus message."""
from __future__ import annotations

import math

import numpy as np

from schemas.messages import Ball, CameraFrame, FieldMap, GroundTruth, Pitch, Robot, WorldState
from services.foxglove import views
from services.foxglove.bridge import fallback_pitch
from tests.bridge.proto import decoded

PITCH = Pitch(length_m=2.4, width_m=1.6, goal_width_m=0.5, goal_depth_m=0.1, defence_depth_m=0.3, defence_width_m=0.8)


def test_pitch_lines_walls_with_goal_openings_and_defence_areas():
    segs = views.pitch_lines(PITCH)
    # two side walls, halfway, and per end: two wall pieces, three goal sides, three defence sides
    assert len(segs) == 3 + 2 * (2 + 3 + 3)
    xs = [x for a, b in segs for x in (a[0], b[0])]
    assert max(xs) == 1.3 and min(xs) == -1.3
    assert ((1.2, -0.8), (1.2, -0.25)) in segs and ((1.2, 0.25), (1.2, 0.8)) in segs
    assert views.pitch_lines(Pitch()) == []  # nothing known: nothing drawn
    fb = fallback_pitch()
    assert 2.0 < fb.length_m < 3.5 and 0.2 < fb.goal_width_m < fb.width_m


def test_scene_robots_as_boxes_with_heading_arrows_and_the_ball():
    w = WorldState(stamp_ns=1_500_000_000, robots=[Robot(team="blue", marker="pink", x=0.3, y=-0.2, heading=1.0,
                                                         visible=True),
                                                   Robot(team="yellow", marker="green", ghost=True)],
                   ball=Ball(x=0.1, y=0.2, visible=True))
    s = decoded(views.scene_update(w, PITCH))
    ids = [e.id for e in s.entities]
    assert ids == ["pitch", "blue-pink", "yellow-green", "ball"]
    r = s.entities[1]
    assert r.frame_id == views.FRAME and r.timestamp.seconds == 1 and r.timestamp.nanos == 500_000_000
    body = r.cubes[0]
    assert (body.pose.position.x, body.pose.position.y) == (0.3, -0.2)
    assert math.isclose(2 * math.atan2(body.pose.orientation.z, body.pose.orientation.w), 1.0)
    assert body.size.x == views.ROBOT_SIZE_M and body.color.b > body.color.r  # blue team
    assert r.arrows[0].pose.orientation.z == body.pose.orientation.z
    assert s.entities[2].cubes[0].color.a < 0.5 and "lifted" in s.entities[2].texts[0].text
    ball = s.entities[3].spheres[0]
    assert (ball.pose.position.x, ball.pose.position.y) == (0.1, 0.2)
    truth = decoded(views.scene_update(GroundTruth(robots=w.robots), None, prefix="truth/", alpha=0.35))
    assert [e.id for e in truth.entities] == ["truth/blue-pink", "truth/yellow-green", "truth/ball"]


def test_annotations_in_raw_pixels_and_images_only_when_compressed():
    w = WorldState(robots=[Robot(team="blue", marker="green", px=100, py=50, heading=0.0, visible=True),
                           Robot(team="blue", marker="pink", px=9, py=9)],  # not seen: not drawn
                   ball=Ball(px=320, py=240, imaginary=True))
    a = decoded(views.image_annotations(w))
    assert [(c.position.x, c.position.y) for c in a.circles] == [(100, 50), (320, 240)]
    assert a.texts[0].text == "2 blue-green"  # numbered as vision's feed numbers it
    line = a.points[0].points
    assert (line[1].x, line[1].y) == (120, 50)  # heading 0: to the right in the image
    assert decoded(views.compressed_image(CameraFrame(encoding="jpeg", data=b"x"))).format == "jpeg"
    assert views.compressed_image(CameraFrame(encoding="bgr8")) is None


def test_grid_cells_and_refusal_of_a_malformed_map():
    fm = FieldMap(stamp_ns=3, rows=2, cols=3, x0=-0.5, y0=-0.25, resolution=0.25, potential=[1, 2, 3, 4, 5, 6],
                  force_x=[0.5] * 6, force_y=[-1.0] * 6)
    g = decoded(views.grid(fm))
    assert g.column_count == 3 and g.cell_stride == 12 and g.row_stride == 36
    assert (g.pose.position.x, g.pose.position.y) == (-0.625, -0.375)
    cells = np.frombuffer(g.data, "<f4").reshape(6, 3)
    assert cells[:, 0].tolist() == [1, 2, 3, 4, 5, 6] and set(cells[:, 2]) == {-1.0}
    assert views.grid(FieldMap(rows=2, cols=3, potential=[1.0])) is None

