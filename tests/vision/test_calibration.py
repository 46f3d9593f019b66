"""The calibration page's pure core (services/vision/calibration.py), without a browser."""
from __future__ import annotations

import shutil
from dataclasses import replace

import cv2
import numpy as np
import pytest

from schemas import codec
from schemas.messages import HsvRange, VisionCalibration
from services.vision import calibration as C
from services.vision.pipeline import Vision, VisionConfig
from tests.conftest import DATA
from venus.pitch import load_pitch, pitch_from_files, read_original, undistort_normalised

YELLOW_CENTRE = (237, 314)  # the centre spot of the plate at the lower left of pitch0.png
BALL = (599, 313)  # the red ball at the right of pitch0.png


@pytest.fixture(scope="module")
def frame():
    return cv2.imread(str(DATA / "pitch0.png"))


@pytest.fixture
def cal(tmp_path):
    for p in DATA.glob("*[01].txt"):
        shutil.copy(p, tmp_path)
    return C.read(tmp_path, 0)


def test_sampling_a_spot_widens_its_colour_until_the_mask_holds_it(frame, cal):
    x, y = YELLOW_CENTRE
    assert C.mask_views(frame, cal.thresholds)["yellow"][y, x] == 0  # the files' yellow misses it
    boxes = C.sample(frame, x, y)
    assert len(boxes) == 1
    (lo, hi), = boxes
    h, s, v = C.hsv_image(frame)[y, x]
    assert lo[0] <= h <= hi[0] and lo[1] <= s and lo[2] <= v and hi[1:] == (255, 255)
    assert 20 <= lo[0] and hi[0] <= 45  # a yellow hue, not the green and pink around it
    new = C.set_boxes(cal, "yellow", C.merge(cal.thresholds["yellow"], boxes, "widen"))
    (wlo, whi), = new.thresholds["yellow"]
    assert wlo == tuple(min(a, b) for a, b in zip(lo, cal.thresholds["yellow"][0][0]))
    m = C.mask_views(frame, new.thresholds)["yellow"]
    assert m[y, x] == 255 and m[y - 2:y + 3, x - 2:x + 3].all()
    assert new.source == "operator" and cal.thresholds["yellow"] == [((26, 154, 96), (38, 255, 255))]  # not in place


def test_red_wraps_into_two_boxes_and_widens_both(frame, cal):
    boxes = C.sample(frame, *BALL)
    assert len(boxes) == 2 and boxes[0][0][0] == 0 and boxes[1][1][0] == 180
    merged = C.merge(cal.thresholds["red"], boxes, "widen")
    assert len(merged) == 2 and merged[0][0][0] == 0 and merged[1][1][0] == 180
    assert C.mask_views(frame, {"red": merged})["red"][BALL[1], BALL[0]] == 255
    assert C.merge(cal.thresholds["red"], boxes, "set") == boxes


def test_merge_adds_a_far_box_then_grows_the_nearest():
    a = ((20, 100, 100), (30, 255, 255))
    far = ((100, 120, 120), (110, 255, 255))
    assert C.merge([a], [far], "widen") == [a, far]
    again = C.merge([a, far], [((60, 50, 90), (64, 255, 255))], "widen")  # no room: the nearer grows
    assert again == [((20, 50, 90), (64, 255, 255)), far]
    assert C.merge([], [a], "widen") == [a]
    with pytest.raises(ValueError, match="mode"):
        C.merge([a], [a], "grow")


@pytest.mark.parametrize("boxes, message", [
    ([[[0, 0, 0], [181, 255, 255]]], "high H must be in 0..180"),
    ([[[40, 0, 0], [30, 255, 255]]], "low H 40 is above high 30"),
    ([[[0, 0, -1], [30, 255, 255]]], "low V must be in 0..255"),
    ([[[0, 0, 0], [30, 255]]], r"high must be \[h, s, v\]"),
    ([[[0, 0, 0.5], [30, 255, 255]]], "whole number"),
    ([[[0, 0, True], [30, 255, 255]]], "must be a number"),
    ([[[0, 0, "a"], [30, 255, 255]]], "must be a number"),
    ([[0, 0, 0]], r"must be \[low, high\]"),
    ([[[0, 0, 0], [9, 9, 9]]] * 3, "at most 2 boxes"),
    ("no", "at most 2 boxes"),
])
def test_bad_boxes_are_refused_with_a_clear_message(cal, boxes, message):
    with pytest.raises(ValueError, match=message):
        C.set_boxes(cal, "yellow", boxes)


def test_unknown_colours_and_too_many_boxes_in_all_are_refused(cal):
    with pytest.raises(ValueError, match="colour must be one of"):
        C.set_boxes(cal, "purple", [])
    two = [[[0, 0, 0], [9, 9, 9]], [[20, 0, 0], [29, 9, 9]]]
    c = cal
    with pytest.raises(ValueError, match="at most 8"):
        for colour in C.COLOURS:  # 10 boxes: more than the spot finder's lookup holds
            c = C.set_boxes(c, colour, two)
    assert C.set_boxes(cal, "blue", []).thresholds["blue"] == []  # a colour may be switched off


def test_min_area_is_checked(cal):
    assert C.set_min_area(cal, "green", 30).min_area["green"] == 30
    for bad in (0, 5001, -3, "7", None, 2.5):
        with pytest.raises(ValueError, match="green min area"):
            C.set_min_area(cal, "green", bad)


def test_moving_a_corner_and_the_frame_mapping(cal):
    moved = C.move_point(cal, "pitch", 0, 44.4, 30.6)
    assert moved.geometry["pitch"][0] == (44, 31) and cal.geometry["pitch"][0] == (38, 23)
    for args, message in [(("pitch", 4, 1, 1), "index"), (("goal", 0, 1, 1), "polygon must be"),
                          (("pitch", 0, 640, 1), "x must be in"), (("pitch", 0, 1, float("nan")), "y must be")]:
        with pytest.raises(ValueError, match=message):
            C.move_point(cal, *args)
    # 1280x720 frames: the files' pixels through the lens of Camera.for_resolution (scaled, centred)
    cam = load_pitch(0, DATA).camera
    big = cam.for_resolution(1280, 720)
    frame_geo = C.to_frame(cal.geometry, (1280, 720))
    for name, pts in cal.geometry.items():
        n = undistort_normalised(np.array(pts, float), cam.matrix, cam.distortion)
        ray = np.column_stack((n, np.ones(len(n))))
        px, _ = cv2.projectPoints(ray, np.zeros(3), np.zeros(3), big.matrix, big.distortion)
        np.testing.assert_allclose(frame_geo[name], px.reshape(-1, 2), atol=0.01)
    x, y = C.from_frame(*frame_geo["pitch"][2], (1280, 720))
    assert (x, y) == pytest.approx(cal.geometry["pitch"][2])


def test_save_writes_the_original_format_and_reloads(frame, cal, tmp_path):
    out = tmp_path / "saved"
    new = C.set_boxes(cal, "yellow", C.merge(cal.thresholds["yellow"], C.sample(frame, *YELLOW_CENTRE), "widen"))
    new = C.set_min_area(C.move_point(new, "pitch", 1, 610, 20), "red", 20)
    written = C.save(new, out)
    assert {p.name for p in written} == {"color0.txt", "pitch0.txt", "room0.txt", "camera_matrix0.txt",
                                         "distortion0.txt", "min_area0.txt"}
    text = (out / "color0.txt").read_text()
    assert text.startswith("{'blue': [((62, 138, 117), (94, 255, 255))], 'pink': [((162, 82, 135), (180, 255, 255))]")
    assert f"'yellow': [{new.thresholds['yellow'][0]}]" in text  # the original's layout
    assert (out / "pitch0.txt").read_text().startswith("{'rightgoal': [(621, 182), (617, 240), (618, 301)]")
    files = read_original(out, 0)
    assert files.colors == new.thresholds and files.geometry["pitch"][1] == (610, 20)
    assert files.room == cal.files.room
    np.testing.assert_allclose(files.camera_matrix, cal.files.camera_matrix)
    pitch = load_pitch(0, out)
    assert pitch.geometry_px["pitch"][1] == (610, 20) and 2.0 < pitch.length_m < 3.5
    assert C.read(out, 0).min_area["red"] == 20
    # the service built from these files finds the yellow centre spot the files used to miss
    world = Vision(VisionConfig.from_pitch(pitch, min_area=C.read(out, 0).min_area)).process(frame)
    assert sum(r.visible for r in world.robots) >= 3


def test_save_refuses_an_outline_that_no_longer_is_one(cal, tmp_path):
    squashed = cal
    for i in range(4):
        squashed = C.move_point(squashed, "pitch", i, 100 + i, 100)
    with pytest.raises(ValueError, match="convex quadrilateral"):
        C.save(squashed, tmp_path / "x")
    crossed = C.move_point(C.move_point(cal, "pitch", 1, 605, 454), "pitch", 2, 613, 18)
    with pytest.raises(ValueError, match="convex quadrilateral"):
        C.save(crossed, tmp_path / "x")
    assert not (tmp_path / "x").exists()


def test_bad_min_area_file_is_an_error(tmp_path, cal):
    C.save(cal, tmp_path)
    (tmp_path / "min_area0.txt").write_text("{'red': 0}")
    with pytest.raises(ValueError, match="red min area"):
        C.read(tmp_path, 0)


def test_messages_round_trip_and_agreement(cal):
    new = C.set_min_area(C.set_boxes(cal, "pink", [[[150, 80, 80], [180, 255, 255]]]), "pink", 9)
    ctl = codec.decode(codec.encode(C.control(new)), type(C.control(new)))
    assert ctl.thresholds["pink"][0].low == (150, 80, 80) and ctl.min_area_px["pink"] == 9
    assert ctl.undistort is None and ctl.auto_calibrate is None  # leaves the rest as it is
    msg = codec.decode(codec.encode(C.message(new)), VisionCalibration)
    assert C.agrees(new, msg) and not C.agrees(cal, msg) and not C.agrees(cal, None)
    back = C.from_message(cal, msg)
    assert back.thresholds == new.thresholds and back.min_area == new.min_area and back.source == "vision"
    bad = VisionCalibration(thresholds={"pink": [HsvRange(low=(150, 80, 80), high=(180, 255, 255))] * 3})
    with pytest.raises(ValueError, match="at most 2"):
        C.from_message(cal, bad)


def test_mask_views_and_page_json(frame, cal):
    views = C.mask_views(frame, cal.thresholds)
    assert set(views) == {"all", *C.COLOURS}
    assert views["all"].shape == frame.shape and views["red"].shape == frame.shape[:2]
    x, y = BALL
    assert views["red"][y, x] == 255 and tuple(views["all"][y, x]) in ((0, 0, 255), (200, 80, 255))  # red, or pink over it
    assert tuple(views["all"][5, 5]) == tuple(frame[5, 5] // 4)  # the rest is the frame, dimmed
    js = C.as_json(cal, (1280, 720))
    assert js["frame"] == {"width": 1280, "height": 720}
    assert js["geometry_frame"]["pitch"][0] == [(38 + 0.5) * 1.5 - 0.5 + 160, (23 + 0.5) * 1.5 - 0.5]  # pixel centres
    assert js["thresholds"]["red"][1] == [[175, 211, 30], [180, 255, 255]]


def test_geometry_updates_are_validated_and_move_the_pixel_to_metre_mapping():
    pitch = load_pitch(0, DATA)
    outline = pitch.geometry_px["pitch"]
    shifted = [(x + 20, y) for x, y in outline]
    new = C.pitch_with_geometry(pitch, {"pitch": [list(p) for p in shifted]})
    assert new.geometry_px["pitch"] == shifted and new.geometry_px["leftgoal"] == pitch.geometry_px["leftgoal"]
    assert pitch.geometry_px["pitch"] == outline  # not in place
    # the camera is refitted to the new outline, as a restart on files holding it would fit it:
    # the new corners are far nearer the pitch's corners than under the old fit, and a pixel in
    # the middle lies further left of the outline than before (the fit tilts the camera too)
    restart = pitch_from_files(replace(pitch.files, geometry=dict(pitch.files.geometry, pitch=shifted)))
    assert np.allclose(new.camera.rvec, restart.camera.rvec) and np.allclose(new.camera.tvec, restart.camera.tvec)
    err_new = np.abs(new.pixel_to_pitch(shifted, 0.0) - new.outline_m).max()
    err_old = np.abs(pitch.pixel_to_pitch(shifted, 0.0) - pitch.outline_m).max()
    assert err_new < 0.06 and err_old > 2 * err_new
    px = [[320.0, 240.0]]
    old_m, new_m = pitch.pixel_to_pitch(px, 0.1)[0], new.pixel_to_pitch(px, 0.1)[0]
    assert old_m[0] - new_m[0] > 0.1 and abs(old_m[1] - new_m[1]) < 0.03
    goal = [[30, 180], [33, 240], [35, 300]]
    assert C.pitch_with_geometry(pitch, {"leftgoal": goal}).geometry_px["leftgoal"] == [tuple(p) for p in goal]
    bad = [
        ({"pitch": [outline[0], outline[2], outline[1], outline[3]]}, "convex quadrilateral"),  # crossed
        ({"pitch": [[100, 100], [102, 100], [102, 102], [100, 102]]}, "convex quadrilateral"),  # tiny
        ({"pitch": list(reversed(outline))}, "convex quadrilateral"),  # anticlockwise
        ({"pitch": outline[:3]}, "pitch needs 4 points, not 3"),
        ({"pitch": [[x, y] for x, y in outline[:3]] + [[700, 400]]}, "pitch point 3 x must be in 0..639"),
        ({"pitch": [[x, y] for x, y in outline[:3]] + [[1.5, 400]]}, "whole number"),
        ({"pitch": [[x, y] for x, y in outline[:3]] + [[5]]}, "pitch point 3 must be [x, y]"),
        ({"pitch": "square"}, "list of [x, y]"),
        ({"leftgoal": goal[:2]}, "leftgoal needs 3 points"),
        ({"moon": goal}, "polygon must be one of"),
        ([1, 2], "must be an object"),
    ]
    for update, message in bad:
        with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
            C.pitch_with_geometry(pitch, update)
    assert pitch.geometry_px["pitch"] == outline


def test_geometry_travels_in_vision_control_and_counts_for_agreement(cal):
    moved = C.move_point(cal, "pitch", 0, 50, 35)
    ctl = codec.decode(codec.encode(C.control(moved, colours=False, geometry=True)), type(C.control(cal)))
    assert ctl.thresholds is None and ctl.min_area_px is None and ctl.geometry_px["pitch"][0] == (50, 35)
    assert C.control(cal).geometry_px is None  # colours only, as before
    msg = codec.decode(codec.encode(C.message(cal)), VisionCalibration)
    assert C.agrees(cal, msg) and not C.agrees(moved, msg)
    assert C.from_message(moved, msg).geometry["pitch"][0] == cal.geometry["pitch"][0]


def test_the_page_sends_a_dropped_corner_only_once_the_outline_is_one_vision_takes(cal, tmp_path):
    from services.vision.calibrate import Session
    sent = []
    s = Session(cal, tmp_path, "test", publish=sent.append)
    assert "convex quadrilateral" in s.change(C.move_point, "pitch", 0, 630, 470)  # through the far corner: held
    assert sent == [] and s.cal.geometry["pitch"][0] == (630, 470)
    assert s.change(C.move_point, "pitch", 0, 50, 35) == ""
    assert len(sent) == 1 and sent[0].geometry_px["pitch"][0] == (50, 35) and sent[0].thresholds is None
    s.change(C.set_min_area, "pink", 9)
    assert sent[-1].min_area_px["pink"] == 9 and sent[-1].geometry_px is None
