"""The calibration page in a real headless Chromium (Debian's, driven by playwright), served by
`python -m services.vision.calibrate` on a free loopback port: on the saved frame pitch0.png,
and live (frames on camera_frame) over a real Zenoh router with a running vision service."""
from __future__ import annotations

import json
import shutil
import threading
import time
import urllib.error
import urllib.request

import cv2

from schemas import keys
from schemas.messages import CameraFrame
from services.vision import calibration as C
from tests.conftest import DATA, free_port, post_json, wait_port
from venus import bus
from venus.pitch import load_pitch, read_original

FRAME = DATA / "pitch0.png"
YELLOW_CENTRE = (237, 314)  # the centre spot of the plate at the lower left of pitch0.png

MASK_AT = """([x, y]) => {
  const img = document.getElementById('mask');
  if (!img.complete || !img.naturalWidth) return -1;
  const c = document.createElement('canvas'); c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext('2d'); g.drawImage(img, 0, 0);
  return g.getImageData(x, y, 1, 1).data[0];
}"""


def files_copy(folder):
    folder.mkdir(parents=True, exist_ok=True)
    for p in (DATA).glob("*0.txt"):
        shutil.copy(p, folder)
    return folder


def start_page(procs, tmp_path, *extra, frame=True):
    port = free_port()
    source = ["--frame", str(FRAME)] if frame else ["--source", "zenoh"]
    proc = procs.python("-m", "services.vision.calibrate", *source, "--http", f"127.0.0.1:{port}",
                        "--calibration", str(files_copy(tmp_path / "files")), "--save-to", str(tmp_path / "saved"),
                        *extra)
    try:
        wait_port(port, 20)
    except TimeoutError:
        proc.kill()
        raise AssertionError(proc.communicate()[1].decode())
    return f"http://127.0.0.1:{port}", proc


def state(base):
    with urllib.request.urlopen(base + "/api/calibration", timeout=5) as r:
        return json.loads(r.read())


def screen_xy(page, x, y):
    """Image pixel (x, y) (centre convention) -> the page's CSS pixels over the overlay."""
    box = page.locator("#overlay").bounding_box()
    return box["x"] + (x + 0.5) * box["width"] / 640, box["y"] + (y + 0.5) * box["height"] / 480


def drag(page, start, end, steps=5):
    """Press on image pixel `start`, move to `end` in steps, release."""
    page.mouse.move(*screen_xy(page, *start))
    page.mouse.down()
    for k in range(1, steps + 1):
        page.mouse.move(*screen_xy(page, start[0] + (end[0] - start[0]) * k / steps,
                                   start[1] + (end[1] - start[1]) * k / steps))
    page.mouse.up()


def open_page(browser, base):
    page = browser.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(base + "/")
    page.wait_for_function("document.getElementById('frame').naturalWidth === 640"
                           " && document.getElementById('mask').naturalWidth === 640", timeout=10000)
    return page, errors


def test_page_samples_edits_drags_and_saves(browser, procs, tmp_path):
    base, proc = start_page(procs, tmp_path, "--no-bus")
    page, errors = open_page(browser, base)
    assert "pitch0.png 640x480" in page.inner_text("#source")
    assert page.locator("#overlay circle.handle").count() == 4 + 3 + 3 + 4 + 4

    # the files' yellow misses the centre spot; a click on it (sampling into yellow, widen) catches it
    page.click("#views button[data-name=yellow]")
    page.wait_for_function(f"({MASK_AT})({list(YELLOW_CENTRE)}) === 0")
    page.click("#targets button[data-name=yellow]")
    page.mouse.click(*screen_xy(page, *YELLOW_CENTRE))
    page.wait_for_function(f"({MASK_AT})({list(YELLOW_CENTRE)}) > 200", timeout=5000)
    assert "yellow (widen) from (237, 314)" in page.inner_text("#status")
    s = state(base)
    th = {c: [tuple(map(tuple, b)) for b in v] for c, v in s["thresholds"].items()}
    frame = cv2.imread(str(FRAME))
    assert C.mask_views(frame, th)["yellow"][YELLOW_CENTRE[1], YELLOW_CENTRE[0]] == 255
    assert th["yellow"][0][0][1] < 154  # widened below the files' saturation

    # numbers typed into the table: yellow's high H, green's minimum area
    high_h = page.locator("tr[data-colour=yellow][data-box='0'] input.hsv[data-j='3']")
    high_h.fill("40")
    high_h.press("Tab")
    area = page.locator("tr[data-colour=green] input.area")
    area.fill("21")
    area.press("Tab")
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and (state(base)["thresholds"]["yellow"][0][1][0] != 40
                                           or state(base)["min_area"]["green"] != 21):
        time.sleep(0.05)
    assert state(base)["thresholds"]["yellow"][0][1][0] == 40 and state(base)["min_area"]["green"] == 21

    # drag the top-left pitch corner from (38, 23) to (50, 35)
    drag(page, (38, 23), (50, 35))
    page.wait_for_function("document.getElementById('status').textContent.includes('pitch point 0 -> (50, 35)')",
                           timeout=5000)
    assert state(base)["geometry"]["pitch"][0] == [50, 35]
    page.screenshot(path=str(tmp_path / "calibration-page.png"), full_page=True)

    page.click("#save")
    page.wait_for_function("document.getElementById('status').textContent.startsWith('saved')", timeout=5000)
    saved = read_original(tmp_path / "saved", 0)
    assert saved.colors["yellow"] == [(th["yellow"][0][0], (40, 255, 255))]
    assert saved.geometry["pitch"][0] == (50, 35) and saved.geometry["leftgoal"] == [(32, 184), (35, 245), (37, 304)]
    assert load_pitch(0, tmp_path / "saved").geometry_px["pitch"][0] == (50, 35)
    assert C.read(tmp_path / "saved", 0).min_area["green"] == 21
    assert not errors and proc.poll() is None
    page.close()


def test_bad_requests_get_a_clear_400_and_the_page_lives_on(procs, tmp_path):
    base, proc = start_page(procs, tmp_path, "--no-bus")
    api = base + "/api/"
    cases = [
        ("sample", "{not json", "not JSON"),
        ("sample", "[1, 2]", "JSON object"),
        ("sample", '{"colour": "yellow", "x": 1e9, "y": 3}', "outside the 640x480 frame"),
        ("sample", '{"colour": "yellow", "x": 10, "y": 10, "radius": 99}', "radius must be in 0..10"),
        ("sample", '{"colour": "mauve", "x": 10, "y": 10}', "colour must be one of"),
        ("sample", '{"colour": "red", "x": "ten", "y": 10}', "x must be a number"),
        ("sample", '{"colour": "red", "x": 10, "y": 10, "mode": "grow"}', "mode must be set or widen"),
        ("thresholds", '{"colour": "red", "boxes": [[[0, 0, 0], [200, 255, 255]]]}', "high H must be in 0..180"),
        ("thresholds", '{"colour": "red"}', "missing field 'boxes'"),
        ("min_area", '{"colour": "red", "value": -4}', "red min area must be in 1..5000"),
        ("point", '{"name": "pitch", "index": 7, "x": 1, "y": 1}', "point index must be in 0..3"),
        ("point", '{"name": "moon", "index": 0, "x": 1, "y": 1}', "polygon must be one of"),
        ("point", '{"name": "pitch", "index": 0, "x": null, "y": 1}', "x must be a number"),
    ]
    for action, body, message in cases:
        status, out = post_json(api + action, body)
        assert status == 400 and message in out["error"], (action, body, status, out)
    assert post_json(api + "pull", "{}")[0] == 409  # no bus: nothing heard from vision
    assert post_json(api + "explode", "{}")[0] == 404
    assert post_json(api + "sample", b"\xff\xfe")[0] == 400
    for i in range(4):  # an outline squashed to a point is not saved
        assert post_json(api + "point", json.dumps({"name": "pitch", "index": i, "x": 100, "y": 100}))[0] == 200
    status, out = post_json(api + "save", "{}")
    assert status == 400 and "convex quadrilateral" in out["error"] and not (tmp_path / "saved").exists()
    assert proc.poll() is None and state(base)["thresholds"]["red"][0] == [[0, 208, 47], [5, 255, 255]]


def test_page_and_a_running_vision_service_agree_over_zenoh(browser, router, procs, tmp_path):
    # the service runs on the files with a minimum area saved by the page (min_area0.txt)
    svc = files_copy(tmp_path / "service")
    C.save(C.set_min_area(C.read(svc, 0), "pink", 9), svc)
    vision = procs.python("-m", "services.vision", "--source", "zenoh", "--feed-hz", "0",
                          "--calibration", str(svc), *router.argv())
    # the page starts from files whose blue differs from the service's: it must take the service's
    files = files_copy(tmp_path / "files")
    cal = C.set_boxes(C.read(files, 0), "blue", [[[70, 100, 100], [90, 255, 255]]])
    C.save(cal, files)
    base, _ = start_page(procs, tmp_path, *router.argv(), frame=False)  # live: the camera_frame topic
    img = cv2.imread(str(FRAME))
    jpg = cv2.imencode(".jpg", img)[1].tobytes()
    seen = []
    stop = threading.Event()
    with bus.Node("probe", router.options(), heartbeat=False, handle_signals=False) as node:
        node.subscribe(keys.VISION_CALIBRATION, lambda m, k: seen.append(m))
        pub = node.publisher(keys.CAMERA_FRAME, camera="cam0")

        def feed() -> None:
            seq = 0
            while not stop.wait(0.05):
                seq += 1
                pub.put(CameraFrame(stamp_ns=time.time_ns(), seq=seq, width_px=640, height_px=480, data=jpg))

        t = threading.Thread(target=feed, daemon=True)
        t.start()
        try:
            page, errors = open_page(browser, base)
            n = int(page.get_attribute("#frame", "data-n"))
            page.wait_for_function(f"Number(document.getElementById('frame').dataset.n) > {n + 3}")  # refreshed
            assert "zenoh cam0 640x480" in page.inner_text("#source")
            page.wait_for_function("document.getElementById('vision').dataset.agrees === 'true'", timeout=20000)
            s = state(base)
            assert s["source"] == "vision" and s["thresholds"]["blue"] == [[[62, 138, 117], [94, 255, 255]]]
            assert s["min_area"]["pink"] == 9
            assert "in agreement (files)" in page.inner_text("#vision")

            page.click("#targets button[data-name=yellow]")
            page.mouse.click(*screen_xy(page, *YELLOW_CENTRE))
            page.wait_for_function("document.getElementById('status').textContent.includes('yellow (widen)')")
            mine = state(base)["thresholds"]["yellow"]
            assert mine[0][0][1] < 154
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and not (
                    seen and [[list(r.low), list(r.high)] for r in seen[-1].thresholds["yellow"]] == mine):
                time.sleep(0.05)
            assert seen and [[list(r.low), list(r.high)] for r in seen[-1].thresholds["yellow"]] == mine, \
                "the vision service did not take the page's yellow"
            page.wait_for_function("document.getElementById('vision').dataset.agrees === 'true'", timeout=5000)
            assert seen[-1].source == "operator" and "in agreement (operator)" in page.inner_text("#vision")

            # a pitch corner dragged from (38, 23) to (50, 35) and dropped: the running service refits
            # its camera to it at once and says so in its calibration
            drag(page, (38, 23), (50, 35))
            page.wait_for_function("document.getElementById('status').textContent.includes('pitch point 0 -> (50, 35)')",
                                   timeout=5000)
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and tuple(seen[-1].geometry_px["pitch"][0]) != (50, 35):
                time.sleep(0.05)
            assert tuple(seen[-1].geometry_px["pitch"][0]) == (50, 35), "the vision service did not take the corner"
            assert [tuple(p) for p in seen[-1].geometry_px["pitch"][1:]] == [(613, 18), (605, 454), (54, 457)]
            assert [list(r.low) for r in seen[-1].thresholds["yellow"]] == [mine[0][0]]  # colours untouched
            page.wait_for_function("document.getElementById('vision').dataset.agrees === 'true'", timeout=5000)
            page.screenshot(path=str(tmp_path / "calibration-page-live.png"))
            assert vision.poll() is None and not errors
            page.close()
        finally:
            stop.set()
            t.join()


def test_a_vision_service_on_a_camera_shares_raw_frames_with_the_page(router, procs, tmp_path):
    video = tmp_path / "camera.avi"  # OpenCV opens a video file where it opens a camera
    out = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (640, 480))
    for _ in range(20):
        out.write(cv2.imread(str(FRAME)))
    out.release()
    vision = procs.python("-m", "services.vision", "--source", f"camera:{video}", "--raw-hz", "20",
                          "--feed-hz", "0", *router.argv())
    base, _ = start_page(procs, tmp_path, *router.argv(), frame=False)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and state(base)["frame"]["seq"] < 3:
        time.sleep(0.1)
    s = state(base)
    assert s["frame"]["ready"] and s["frame"]["seq"] >= 3 and (s["frame"]["width"], s["frame"]["height"]) == (640, 480)
    status, out = post_json(base + "/api/sample", json.dumps({"colour": "yellow", "x": 237, "y": 314}))
    assert status == 200 and out["sampled"][0][0][0] > 15
    assert vision.poll() is None
