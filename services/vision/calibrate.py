"""`python -m services.vision.calibrate`: calibrate vision from a web page, no desktop needed.

    python -m services.vision.calibrate --frame data/pitch0.png --no-bus
    python -m services.vision.calibrate --source zenoh --http 127.0.0.1:8765   # the camera_frame topic
    python -m services.vision.calibrate --source camera:0 --no-bus             # a camera of its own

With a camera that the vision service holds, run the service with `--raw-hz 5`: it then puts
the camera's raw frames on camera_frame, where `--source zenoh` finds them.

The page shows the frame (live, pushed over a WebSocket) and a mask per colour; a click samples
the colour around it into the chosen colour's thresholds (set, or widen); thresholds and
minimum areas can be typed in; the pitch outline, goals and defence areas are dragged on the
image; Save writes colorN.txt and pitchN.txt (and min_areaN.txt) in the original format.

On the bus it asks the running vision service for its calibration (an empty vision_control),
takes it as long as the operator has changed nothing, and sends every change at once as a
vision_control: thresholds and minimum areas, and the pitch geometry when a corner is dropped
(an outline that is no convex quadrilateral is held back until it is one). The service applies
it on arrival: a new geometry refits its camera pose, so the pixel -> metre mapping follows.

The logic is in services/vision/calibration.py; this is the web and bus shell. Bad requests get
a 400 with {"error": ...}.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import logging
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Callable

import cv2
import numpy as np
from aiohttp import WSMsgType, web

from schemas import keys
from schemas.messages import VisionCalibration, VisionControl
from services.vision import calibration as C
from services.vision.annotate import jpeg
from services.vision.sources import Camera, decode_frame
from venus import bus
from venus.logs import setup_logging
from venus.web import error, json_object, serve_app
from venus.pitch import BUNDLED, ORIGINAL_SIZE

log = logging.getLogger("venus.calibrate")
PAGE = Path(__file__).with_name("calibrate.html")
VIEWS = ("all", *C.COLOURS)


class NotReady(Exception):
    """A request that cannot be served yet (no frame, nothing from the service): 409."""


class Session:
    """The page's state, shared by the HTTP handlers, the frame source and Zenoh's callbacks."""

    def __init__(self, cal: C.Calibration, save_dir: Path, label: str,
                 publish: Callable[[VisionControl], None] | None = None) -> None:
        self.cal = cal
        self.save_dir = save_dir
        self.label = label
        self.publish = publish
        self.lock = threading.Lock()
        self.frame: np.ndarray | None = None
        self.frame_seq = 0
        self.version = 1  # bumped on every change of the calibration or of the service's status
        self.following = True  # take the service's calibration until the operator changes something
        self.vision: VisionCalibration | None = None
        self.vision_mono = 0.0
        self.saved: list[str] = []
        self._views: tuple[tuple[int, int], dict[str, np.ndarray]] | None = None
        self._encoded: dict[tuple[int, int, str], bytes] = {}

    # -- inputs
    def set_frame(self, frame: np.ndarray) -> None:
        with self.lock:
            self.frame = frame
            self.frame_seq += 1

    def on_vision(self, msg: VisionCalibration, key: str = "") -> None:
        with self.lock:
            self.vision, self.vision_mono = msg, time.monotonic()
            if self.following:
                try:
                    self.cal = C.from_message(self.cal, msg)
                except ValueError as exc:
                    log.warning("vision's calibration not taken: %s", exc)
            self.version += 1

    def change(self, fn, *args) -> str:
        """An operator's edit: applied here, sent to the service at once (a geometry only once it
        is one the service takes: an outline dragged through a non-convex shape on its way is
        not sent). Returns why a geometry was not sent, or ''."""
        with self.lock:
            new = fn(self.cal, *args)
            colours = new.thresholds != self.cal.thresholds or new.min_area != self.cal.min_area
            geometry = new.geometry != self.cal.geometry
            self.cal, self.following = new, False
            self.version += 1
        held = ""
        if geometry:
            try:
                C.check_geometry(new.geometry, new.geometry)
            except ValueError as exc:
                geometry, held = False, str(exc)
        if (colours or geometry) and self.publish is not None:
            self.publish(C.control(new, colours=colours, geometry=geometry))
        return held

    def pull(self) -> None:
        with self.lock:
            if self.vision is None:
                raise NotReady("no calibration from the vision service yet")
            self.cal = C.from_message(self.cal, self.vision)
            self.following = True
            self.version += 1

    # -- outputs
    def size(self) -> tuple[int, int]:
        f = self.frame
        return (f.shape[1], f.shape[0]) if f is not None else ORIGINAL_SIZE

    def state(self) -> dict:
        with self.lock:
            out = C.as_json(self.cal, self.size())
            out["frame"].update(seq=self.frame_seq, label=self.label, ready=self.frame is not None)
            v = self.vision
            out["vision"] = {"bus": self.publish is not None, "seen": v is not None, "following": self.following,
                             "agrees": C.agrees(self.cal, v), "source": v.source if v else "",
                             "age_s": round(time.monotonic() - self.vision_mono, 1) if v else None}
            out.update(version=self.version, save_dir=str(self.save_dir), saved=self.saved)
            return out

    def image(self, view: str) -> tuple[bytes, str] | None:
        """The frame ('frame') or a mask view as (bytes, mime): masks are PNG (exact), the rest JPEG."""
        with self.lock:
            frame, seq, ver, th = self.frame, self.frame_seq, self.version, self.cal.thresholds
        if frame is None:
            return None
        key = (seq, ver, view)
        if key not in self._encoded:
            if view == "frame":
                data = jpeg(frame, 85)
            else:
                if self._views is None or self._views[0] != (seq, ver):
                    self._views = ((seq, ver), C.mask_views(frame, th))
                img = self._views[1][view]
                data = jpeg(img, 85) if view == "all" else cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1])[1].tobytes()
            self._encoded = {k: v for k, v in self._encoded.items() if k[:2] == (seq, ver)}
            self._encoded[key] = data
        return self._encoded[key], "image/jpeg" if view in ("frame", "all") else "image/png"


# --------------------------------------------------------------------------- HTTP


def _need(body: dict, name: str) -> object:
    if name not in body:
        raise ValueError(f"missing field {name!r}")
    return body[name]


def _frame_xy(session: Session, body: dict) -> tuple[float, float]:
    x, y = C.check_number(_need(body, "x"), "x"), C.check_number(_need(body, "y"), "y")
    w, h = session.size()
    if not (-0.5 <= x <= w - 0.5 and -0.5 <= y <= h - 0.5):
        raise ValueError(f"({x}, {y}) is outside the {w}x{h} frame")
    return x, y


def _sample(session: Session, body: dict) -> dict:
    colour = C.check_colour(_need(body, "colour"))
    mode = body.get("mode", "widen")
    if mode not in ("set", "widen"):
        raise ValueError(f"mode must be set or widen, not {mode!r}")
    x, y = _frame_xy(session, body)
    frame = session.frame
    if frame is None:
        raise NotReady("no frame yet")
    boxes = C.sample(frame, x, y, body.get("radius", 3))
    session.change(lambda cal: C.set_boxes(cal, colour, C.merge(cal.thresholds.get(colour, []), boxes, mode)))
    return {"sampled": [[list(lo), list(hi)] for lo, hi in boxes]}


def _point(session: Session, body: dict) -> dict:
    name, index = _need(body, "name"), _need(body, "index")
    x, y = _frame_xy(session, body)
    fx, fy = C.from_frame(x, y, session.size())
    w0, h0 = ORIGINAL_SIZE
    held = session.change(C.move_point, name, index, min(max(fx, 0), w0 - 1), min(max(fy, 0), h0 - 1))
    return {"held": f"not sent to vision: {held}"} if held and session.publish is not None else {}


def _save(session: Session, body: dict) -> dict:
    with session.lock:
        cal = session.cal
    written = [str(p) for p in C.save(cal, session.save_dir)]
    session.saved = written
    log.info("saved pitch %d into %s", cal.number, session.save_dir)
    return {"written": written}


ACTIONS = {
    "sample": _sample,
    "thresholds": lambda s, b: s.change(C.set_boxes, C.check_colour(_need(b, "colour")), _need(b, "boxes")) or {},
    "min_area": lambda s, b: s.change(C.set_min_area, C.check_colour(_need(b, "colour")), _need(b, "value")) or {},
    "point": _point,
    "save": _save,
    "pull": lambda s, b: s.pull() or {},
}


def make_app(session: Session, push_hz: float = 15.0) -> web.Application:
    async def index(request: web.Request) -> web.Response:
        return web.Response(text=PAGE.read_text(), content_type="text/html")

    async def get_state(request: web.Request) -> web.Response:
        return web.json_response(session.state())

    async def get_image(request: web.Request) -> web.Response:
        view = request.match_info["view"]
        if view not in ("frame", *VIEWS):
            return error(404, f"no view {view!r}: frame, {', '.join(VIEWS)}")
        img = session.image(view)
        if img is None:
            return error(409, "no frame yet")
        return web.Response(body=img[0], content_type=img[1], headers={"Cache-Control": "no-store"})

    async def post(request: web.Request) -> web.Response:
        action = ACTIONS.get(request.match_info["action"])
        if action is None:
            return error(404, f"no action {request.match_info['action']!r}")
        try:
            out = action(session, await json_object(request))
        except ValueError as exc:
            return error(400, str(exc))
        except NotReady as exc:
            return error(409, str(exc))
        except OSError as exc:
            return error(500, f"could not save: {exc}")
        return web.json_response(dict(out, state=session.state()))

    async def socket(request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=10.0)
        await ws.prepare(request)
        client = {"view": "all"}

        async def reader() -> None:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    try:
                        view = json.loads(msg.data).get("view")
                    except (ValueError, AttributeError):
                        continue
                    if view in VIEWS:
                        client["view"] = view

        task = asyncio.create_task(reader())
        sent: dict[str, object] = {}
        try:
            while not ws.closed and not task.done():
                with session.lock:
                    seq, ver = session.frame_seq, session.version
                if sent.get("state") != ver:
                    await ws.send_str(json.dumps({"type": "state", **session.state()}))
                    sent["state"] = ver
                if seq and sent.get("frame") != seq:
                    img = session.image("frame")
                    await ws.send_bytes(b"F" + img[0])
                    sent["frame"] = seq
                mask = (seq, ver, client["view"])
                if seq and sent.get("mask") != mask:
                    img = session.image(client["view"])
                    await ws.send_bytes((b"Mp" if img[1] == "image/png" else b"Mj") + img[0])
                    sent["mask"] = mask
                await asyncio.sleep(1.0 / push_hz)
        except (ConnectionResetError, RuntimeError):
            pass  # the page went away mid-send
        finally:
            task.cancel()
        return ws

    app = web.Application(client_max_size=256 * 1024)
    async def no_icon(request: web.Request) -> web.Response:
        return web.Response(status=204)

    app.add_routes([web.get("/", index), web.get("/favicon.ico", no_icon), web.get("/api/calibration", get_state),
                    web.get("/image/{view}", get_image), web.post("/api/{action}", post), web.get("/ws", socket)])
    return app


# --------------------------------------------------------------------------- frames and the bus


async def zenoh_frames(session: Session, latest: bus.Latest, running) -> None:
    before = None
    while running():
        msg = latest.poll()
        if msg is not None and latest.recv_mono != before:
            before = latest.recv_mono
            frame = decode_frame(msg)
            if frame is not None:
                session.set_frame(frame)
        await asyncio.sleep(1 / 60)


def camera_frames(session: Session, camera: Camera, running) -> None:
    while running():
        frame, _ = camera.read()
        if frame is not None:
            session.set_frame(frame)
    camera.close()


async def ask_vision(session: Session, pub: bus.Publisher, running) -> None:
    """An empty vision_control makes the service publish its calibration; asked until it does."""
    while running() and session.vision is None:
        pub.put(VisionControl())
        await asyncio.sleep(1.0)


async def serve(session: Session, host: str, port: int, running, tasks=()) -> None:
    """Serve the page until `running()` turns false; `tasks` (coroutines) run beside it."""
    await serve_app(make_app(session), host, port, running, name="calibrate", log=log, title="calibration page",
                    what=session.label, tasks=tasks)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.vision.calibrate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frame", metavar="IMAGE", help="calibrate on a saved frame (PNG, JPEG)")
    parser.add_argument("--source", default="zenoh", help="without --frame: zenoh (camera_frame) or camera:INDEX|DEVICE")
    parser.add_argument("--camera-id", default="cam0")
    parser.add_argument("--http", default="127.0.0.1:8765", metavar="HOST:PORT", help="where the page is served")
    parser.add_argument("--pitch", type=int, default=0, help="pitch number of the files (default 0)")
    parser.add_argument("--calibration", default=str(BUNDLED), help="folder of the original-format files")
    parser.add_argument("--save-to", metavar="FOLDER", help="where Save writes (default: --calibration)")
    parser.add_argument("--no-bus", action="store_true", help="no Zenoh: the files and the page only")
    bus.add_session_arguments(parser)
    args = parser.parse_args(argv)
    setup_logging()
    host, _, port = args.http.rpartition(":")
    if not host or not port.isdigit():
        parser.error(f"--http wants HOST:PORT, not {args.http!r}")
    if args.no_bus and not args.frame and not args.source.startswith("camera:"):
        parser.error("--no-bus needs --frame or --source camera:N")
    try:
        cal = C.read(args.calibration, args.pitch)
    except (OSError, ValueError, SyntaxError) as exc:
        parser.error(f"cannot read pitch {args.pitch} from {args.calibration}: {exc}")
    frame = None
    if args.frame:
        frame = cv2.imread(args.frame, cv2.IMREAD_COLOR)
        if frame is None:
            parser.error(f"cannot read the frame {args.frame}")
    label = f"frame {Path(args.frame).name}" if args.frame else (
        f"camera {args.source.split(':', 1)[1]}" if args.source.startswith("camera:") else f"zenoh {args.camera_id}")
    stop = threading.Event()

    def run(node: bus.Node | None) -> None:
        def running() -> bool:
            return not stop.is_set() and (node is None or node.running)

        publish = None
        tasks = []
        if node is not None:
            ctl = node.publisher(keys.VISION_CONTROL)
            publish = ctl.put
        session = Session(cal, Path(args.save_to or args.calibration), label, publish)
        if frame is not None:
            session.set_frame(frame)
        if node is not None:
            node.subscribe(keys.VISION_CALIBRATION, session.on_vision)
            tasks.append(ask_vision(session, ctl, running))
            if frame is None and args.source == "zenoh":
                tasks.append(zenoh_frames(session, node.latest(keys.CAMERA_FRAME, camera=args.camera_id), running))
        if frame is None and args.source.startswith("camera:"):
            cam = Camera(args.source.split(":", 1)[1], cal.files.capture if cal.files else {})
            threading.Thread(target=camera_frames, args=(session, cam, running), daemon=True).start()
        asyncio.run(serve(session, host, int(port), running, tasks))

    if args.no_bus:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
        run(None)
    else:
        with bus.Node("calibrate", bus.SessionOptions.from_args(args)) as node:
            run(node)
    return 0


if __name__ == "__main__":
    sys.exit(main())
