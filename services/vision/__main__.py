"""`python -m services.vision`: the world state every frame, from a camera, a file or Zenoh.

    python -m services.vision --source zenoh                 # the simulator's frames
    python -m services.vision --source camera:0 --pitch 0    # a camera, room0.txt applied
    python -m services.vision --batch video.mp4 --out world.jsonl   # offline, no Zenoh
    python -m services.vision.calibrate --source zenoh       # the calibration page (its --help)

Bad input (an unreadable or wrong-sized frame, a camera that goes away) is logged at a limited
rate, counted in the heartbeat, and skipped; the camera is reopened by itself.

vision_control sets thresholds, minimum areas, the undistort flag, automatic calibration and
the pitch geometry (polygons in the files' 640x480 pixels): a geometry is validated on arrival
(a malformed or non-convex outline is refused, logged at a limited rate and counted in
`control.geometry_refused`, the old one kept), the camera refitted to it, and the new model
used from the next frame on; vision_calibration then says what the service runs with.

With --auto, the automatic calibration's searches (0.1-0.3 s: the first, and every
--auto-retry frames while a colour is missing) run in a child process (services/vision/
worker.py) and their results are applied between frames, so frames keep their own latency;
the adaptation (tens of microseconds) stays in the frame loop. Batch mode searches in line.
"""
from __future__ import annotations

import argparse
import logging
import re
import sys
import time
from pathlib import Path

import cv2
import msgspec

from schemas import keys
from schemas.messages import CameraFrame, Hops, HsvRange, RobotStatus, VisionCalibration, VisionControl, now_ns
from services.vision import autocal
from services.vision.annotate import jpeg
from services.vision.calibration import pitch_with_geometry, read_min_area
from services.vision.feed import FeedThread
from services.vision.pipeline import Vision, VisionConfig
from services.vision.sources import (IMAGE_EXT, Camera, decode_frame, folder_frames, folder_sequence, shrink,
                                     video_frames)
from services.vision.worker import Done, SearchWorker
from venus import bus
from venus.logs import RateLimitedLog, setup_logging
from venus.pitch import BUNDLED, load_pitch

log = logging.getLogger("venus.vision")
DEFAULT_FPS = 30.0  # a folder of frames has no times of its own


class CliError(Exception):
    """Something the user gave that cannot be used: one line on stderr, exit code 2."""


def calibration_folder(folder: str | Path, number: int) -> Path:
    """The folder holding pitch `number`'s calibration files: `folder` itself, or its `vision/`
    (the original team's repository keeps them there). CliError if neither has them."""
    folder = Path(folder)
    if not folder.is_dir():
        raise CliError(f"no such calibration folder: {folder}")
    for cand in (folder, folder / "vision"):
        if (cand / f"color{number}.txt").exists():
            return cand
    have = sorted({int(m.group(1)) for c in (folder, folder / "vision") if c.is_dir()
                   for m in (re.fullmatch(r"color(\d+)\.txt", q.name) for q in c.iterdir()) if m})
    raise CliError(f"no calibration for pitch {number} in {folder} "
                   + (f"(it has pitch{'es' if len(have) > 1 else ''} {', '.join(map(str, have))})" if have
                      else "(no colorN.txt there, nor in its vision/ folder)"))


def build(args: argparse.Namespace) -> Vision:
    folder = calibration_folder(args.calibration, args.pitch)
    try:
        pitch = load_pitch(args.pitch, folder)
        min_area = read_min_area(folder, args.pitch)  # min_areaN.txt, saved by the page
    except FileNotFoundError as exc:
        missing = Path(exc.filename).name if exc.filename else str(exc).split()[0]  # (numpy says "<path> not found.")
        raise CliError(f"pitch {args.pitch}'s calibration in {folder} is incomplete: no {Path(missing).name}") from None
    except (OSError, ValueError, SyntaxError, KeyError, cv2.error) as exc:
        raise CliError(f"cannot read pitch {args.pitch}'s calibration in {folder}: {type(exc).__name__}: {exc}") from None
    kw = {"our_robot": args.our_robot, "camera_id": args.camera_id, "min_area": min_area}
    if args.no_thresholds:
        kw["thresholds"] = {}
    return Vision(VisionConfig.from_pitch(pitch, **kw))


def batch_frames(args: argparse.Namespace, want_full):
    """(frames, what the folder held that is not a frame of the sequence, a description)."""
    path = Path(args.batch)
    if not path.exists():
        raise CliError(f"no such file or folder: {path}")
    if path.is_dir():
        seq = folder_sequence(path)
        if not seq.paths:
            raise CliError(f"no frames in {path} (images: {', '.join(sorted(IMAGE_EXT))})")
        fps = args.fps or DEFAULT_FPS
        note = f"{len(seq.paths)} frames named like {seq.pattern}, {fps:g} fps" + (
            "" if args.fps else " (the folder has no frame times: give --fps)")
        return folder_frames(seq, fps, args.decode_scale, want_full), seq.skipped, note
    try:
        return video_frames(path, args.fps, args.decode_scale, want_full), [], f"video {path.name}"
    except OSError as exc:
        raise CliError(str(exc)) from None


def run_batch(args: argparse.Namespace) -> int:
    """One line of JSON per frame: the WorldState with the frame's name ("frame": the file name,
    or the video's frame index) first; a frame that cannot be read gives {"frame", "valid":
    false, "error"}. What is in a folder and not a frame of its sequence is reported on stderr,
    not processed."""
    vision = build(args)
    auto = autocal.AutoCalibration(retry=args.auto_retry) if args.auto else None  # searched in line
    vision.track_windows = auto is None  # (the adaptation learns from every spot of the frame)
    search_due = {"now": False}

    def want_full() -> bool:  # the search looks at the frame at full size
        search_due["now"] = auto is not None and auto.wanted()
        return search_due["now"]

    frames, skipped, note = batch_frames(args, want_full)
    for name, why in skipped:
        log.warning("skipped %s: %s", name, why)
    out = open(args.out, "w") if args.out and args.out != "-" else sys.stdout
    bad = done = 0
    try:
        for f in frames:
            if f.image is None:
                bad += 1
                out.write(msgspec.json.encode({"frame": f.name, "valid": False, "error": f.error}).decode() + "\n")
                continue
            if search_due["now"] and f.full is not None:
                auto.apply(vision, auto.search(f.full, vision.config.pitch.for_resolution(*f.full.shape[1::-1])))
            world = vision.process(f.image, f.stamp_ns, args.decode_scale)
            if auto is not None:
                auto.after(vision, f.image)
            out.write(msgspec.json.encode({"frame": f.name, **msgspec.to_builtins(world)}).decode() + "\n")
            done += 1
    finally:
        if out is not sys.stdout:
            out.close()
    print(f"vision: {done} frames processed ({note})" + (f", {bad} not" if bad else "")
          + (f"; {len(skipped)} files that are not frames of the sequence skipped: "
             + ", ".join(f"{n} ({why})" for n, why in skipped[:8]) + (" ..." if len(skipped) > 8 else "")
             if skipped else ""), file=sys.stderr)
    return 0


def calibration_message(vision: Vision, auto: bool, source: str) -> VisionCalibration:
    files = vision.config.pitch.files
    th = {k: [HsvRange(low=tuple(lo), high=tuple(hi)) for lo, hi in v] for k, v in vision.config.thresholds.items()}
    return VisionCalibration(stamp_ns=now_ns(), pitch=vision.config.pitch.number, thresholds=th,
                             min_area_px=dict(vision.finder.min_area),
                             geometry_px={k: [tuple(p) for p in v] for k, v in vision.config.pitch.geometry_px.items()},
                             capture=files.capture if files else {}, undistort=vision.undistort,
                             auto_calibrate=auto, source=source)


def run_service(args: argparse.Namespace) -> int:
    vision = build(args)
    state = {"auto": args.auto, "calibrated": bool(vision.config.thresholds), "changed": True, "source": "files"}
    auto = autocal.AutoCalibration(retry=args.auto_retry)
    with bus.Node("vision", bus.SessionOptions.from_args(args)) as node:
        ratelog = RateLimitedLog(node.log)
        world_pub = node.publisher(keys.WORLD)
        feed_pub = node.publisher(keys.FEED)
        cal_pub = node.publisher(keys.VISION_CALIBRATION)
        status = node.latest(keys.ROBOT_STATUS, robot=args.our_robot)

        def on_control(msg: VisionControl, key: str) -> None:
            if msg.undistort is not None:
                vision.set_undistort(msg.undistort)
            if msg.thresholds is not None:
                vision.set_thresholds({k: [(tuple(r.low), tuple(r.high)) for r in v] for k, v in msg.thresholds.items()})
                state["calibrated"] = True
                auto.adopt(vision.config.thresholds)  # adapted from these while auto is on
            if msg.min_area_px is not None:
                vision.finder.min_area.update(msg.min_area_px)
            geometry = False
            if msg.geometry_px:  # validated and built here, applied by the frame loop between frames
                try:
                    state["pitch"] = pitch_with_geometry(state.get("pitch") or vision.config.pitch, msg.geometry_px)
                    geometry = True
                except ValueError as exc:
                    node.counters.add("control.geometry_refused")
                    ratelog.warning("geometry", "pitch geometry refused, the old one kept: %s", exc)
            if msg.thresholds is not None or msg.min_area_px is not None or geometry:
                state["source"] = "operator"
            if msg.auto_calibrate is not None:
                state["auto"] = msg.auto_calibrate
                state["calibrated"] = state["calibrated"] and not msg.auto_calibrate
                if msg.auto_calibrate:
                    auto.reset()  # calibrate afresh from the next frames
            state["changed"] = True

        node.subscribe(keys.VISION_CONTROL, on_control)
        worker: SearchWorker | None = None  # autocal's searches, in a child process once auto is on

        def searched(done: Done | None) -> bool:
            """A finished search applied between frames; True if the thresholds changed."""
            if done is None:
                return False
            node.counters.add("autocal.searches")
            if done.result is None:
                node.counters.add("autocal.errors")
                ratelog.warning("autocal", "automatic calibration's search failed: %s", done.error)
                return False
            return auto.apply(vision, done.result, done.generation)

        camera = None
        frames = None
        raw_pub, next_raw = None, 0.0  # the camera's own frames on camera_frame, for the calibration page
        if args.source.startswith("camera:"):
            files = vision.config.pitch.files
            camera = Camera(args.source.split(":", 1)[1], files.capture if files else {})
            raw_pub = node.publisher(keys.CAMERA_FRAME, camera=args.camera_id) if args.raw_hz > 0 else None
        elif args.source == "zenoh":
            frames = node.latest(keys.CAMERA_FRAME, camera=args.camera_id)
        feed_period = 1.0 / args.feed_hz if args.feed_hz > 0 else float("inf")
        feed = FeedThread(feed_pub, args.camera_id, args.our_robot, node.counters)
        scale = args.decode_scale
        last_feed = 0.0
        size = None
        while node.running:
            pitch = state.pop("pitch", None)
            if pitch is not None:  # new geometry: the pixel -> metre mapping follows from this frame on
                vision.set_pitch(pitch)
                state["changed"] = True
                node.counters.add("control.geometry_applied")
                log.info("pitch geometry applied: outline %s", pitch.geometry_px.get("pitch"))
            if state["changed"]:
                cal_pub.put(calibration_message(vision, state["auto"], state["source"]))
                state["changed"] = False
            if camera is not None:
                frame, stamp = camera.read()
                hops = Hops(capture_ns=stamp, frame_received_ns=stamp)
                if frame is None:
                    node.counters.add("camera.lost")
                    ratelog.warning("camera", "no frame from camera %s; reopening", args.source)
                    continue
                if raw_pub is not None and time.monotonic() >= next_raw:
                    next_raw = time.monotonic() + 1.0 / args.raw_hz
                    raw_pub.put(CameraFrame(stamp_ns=stamp, camera_id=args.camera_id, width_px=frame.shape[1],
                                            height_px=frame.shape[0], encoding="jpeg", data=jpeg(frame, 90)))
                raw = frame
                frame = shrink(raw, scale)
                full = (lambda raw=raw: raw)
            else:
                msg = frames.wait(0.2)
                if msg is None:  # wait() returns only a newly arrived frame
                    continue
                hops = Hops(capture_ns=msg.stamp_ns, frame_published_ns=msg.hops.frame_published_ns,
                            frame_received_ns=now_ns())
                stamp = msg.stamp_ns or hops.frame_received_ns
                frame = decode_frame(msg, scale)  # at 1/scale: the search and the feed decode it whole
                full = (lambda msg=msg: decode_frame(msg))
                if frame is None:
                    node.counters.add("frames.bad")
                    ratelog.warning("decode", "unreadable frame %d (%s, %d bytes)", msg.seq, msg.encoding, len(msg.data))
                    continue
            if size is not None and frame.shape[:2] != size and not args.any_size:
                node.counters.add("frames.wrong_size")
                ratelog.warning("size", "frame of %s, expected %s: skipped", frame.shape[:2], size)
                continue
            size = frame.shape[:2]
            rs = status.poll()
            vision.ball_sensor = bool(rs and status.fresh and rs.ball_sensor)
            if state["auto"]:  # from no thresholds, missing colours later: searched off this loop
                if worker is None:
                    worker = SearchWorker()
                if searched(worker.poll()):
                    state["calibrated"] = state["changed"] = True
                    state["source"] = "auto"
                if worker.idle and auto.wanted() and (whole := full()) is not None:
                    worker.submit(whole, vision.config.pitch.for_resolution(whole.shape[1], whole.shape[0]),
                                  auto.generation)
            vision.track_windows = not state["auto"]  # (the adaptation learns from every spot of the frame)
            world = vision.process(frame, stamp, scale)
            hops.world_published_ns = now_ns()
            world.hops = hops
            world_pub.put(world)
            node.counters.add("frames.processed")
            if vision.windowed or vision.window_refused:  # the tracking windows' share, in the heartbeat
                node.counters.add("frames.windowed" if vision.windowed else "frames.windows_refused")
            # what is for the next frames only, after the world is out: the robots' looks, the
            # colours' adaptation
            vision.settle()
            if state["auto"] and auto.after(vision, frame) and auto.adapter.updates % 10 == 1:
                state["changed"] = True  # adapted: published now and then
            if state["changed"]:
                cal_pub.put(calibration_message(vision, state["auto"], state["source"]))
                state["changed"] = False
            now = time.monotonic()
            if now - last_feed >= feed_period and feed_pub.matched:  # drawn only for someone watching
                last_feed = now  # (drawn on the feed thread, beside the next frames)
                feed.offer(full, vision.last, scale, frame,
                           vision.config.pitch.camera if vision.undistort else None, stamp, world.frame_seq)
        feed.close()
        if camera is not None:
            camera.close()
        if worker is not None:
            worker.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.vision", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--source", default="zenoh",
                        help="zenoh (frames on camera_frame), or camera:INDEX|DEVICE (default: zenoh)")
    parser.add_argument("--batch", metavar="VIDEO_OR_FOLDER", help="offline: process a video or a folder of images")
    parser.add_argument("--out", default="-", help="batch output, JSON lines (default: stdout)")
    parser.add_argument("--fps", type=float, metavar="N",
                        help=f"batch: frame times i/N seconds (a folder has none: default {DEFAULT_FPS:g}; a video "
                             "keeps its own clock unless this is given); velocities use them")
    parser.add_argument("--decode-scale", type=int, choices=(1, 2, 4), default=2,
                        help="process frames at 1/N size (JPEGs decoded so by libjpeg: their colour is at "
                             "half size anyway; default 2); positions and pixels are reported at full size")
    parser.add_argument("--pitch", type=int, default=0, help="pitch number of the calibration files (default 0)")
    parser.add_argument("--calibration", default=str(BUNDLED), help="folder of the original-format files")
    parser.add_argument("--camera-id", default="cam0")
    parser.add_argument("--our-robot", default="yellow-green", help="team-marker of the robot with the light sensor")
    parser.add_argument("--auto", action="store_true", help="calibrate colours automatically from the first frame")
    parser.add_argument("--auto-retry", type=int, default=90, metavar="FRAMES",
                        help="with --auto: look again for colours not found yet every FRAMES frames (default 90)")
    parser.add_argument("--no-thresholds", action="store_true", help="start from no thresholds (use with --auto)")
    parser.add_argument("--feed-hz", type=float, default=10.0, help="annotated feed rate (0: off)")
    parser.add_argument("--any-size", action="store_true", help="accept frames whose size changes")
    parser.add_argument("--raw-hz", type=float, default=0.0,
                        help="with a camera: publish its raw frames on camera_frame at this rate, for "
                             "the calibration page (default 0: off)")
    bus.add_session_arguments(parser)
    args = parser.parse_args(argv)
    if args.fps is not None and not args.fps > 0:
        parser.error("--fps must be positive")
    setup_logging()
    cv2.setNumThreads(1)
    try:
        return run_batch(args) if args.batch else run_service(args)
    except CliError as exc:
        print(f"vision: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
