"""Vision benchmark: ms per frame of the whole pipeline (decoded BGR frame -> WorldState) on one
thread at 640x480 and 1280x720, beside the original K-means grouping in the same run, and the
position / heading error and identity accuracy against the simulator's ground truth; and the
real path on recording-like frames.

    .venv/bin/python bench/vision.py [--frames 200] [--real-seconds 15]

`real_*`: what the service does per frame, JPEG bytes in -> decode (at half size, the
service's default) -> pipeline -> colour adaptation -> world state encoded, on frames of the
simulator's recording-like camera profile (services/sim/camera_profile.py: interlaced, washed
out, colours drifting, JPEG 40), two seeded scenes of `--real-seconds` at 30 fps (a robot parked
in the dim corner, the ball at rest against a parked plate, fast spinning plates; a plate
under a hot spot, two robots chasing the ball), from automatic calibration only (no
thresholds given; the searches are not timed: the service runs them in a child process).
Accuracy as services/vision/evaluate.py defines it. Beside it, in the same run:
`real_ms_p50_whole_decode` (the same frames decoded whole) and `clean_jpeg_ms_p50` (today's
clean renders, JPEG 80 as the simulator publishes them, through the same path).

The last line is one JSON object with the figures. `peak_rss_mb` is this process (which holds
every rendered frame); `service_peak_rss_mb` is the vision service itself, run as a child process
in batch mode over rendered frames written to a folder (its VmHWM from /proc while it runs).
`ms_*_autocal_searching`: the pipeline while automatic calibration searches in its child
process, as the service runs it; `autocal_inline_search_ms`: the stall one search in line was.
"""
from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from services.sim import scenes  # noqa: E402
from services.sim.camera_profile import ProfiledCamera  # noqa: E402
from services.sim.render import Renderer  # noqa: E402
from services.sim.scenes import random_truth  # noqa: E402
from services.vision.evaluate import replay, score  # noqa: E402
from services.vision.kmeans import kmeans_spots  # noqa: E402
from services.vision.pipeline import Vision, VisionConfig  # noqa: E402
from venus.pitch import load_pitch  # noqa: E402

def run(size: tuple[int, int], n: int, seed: int) -> dict:
    base = load_pitch(0)
    pitch = base if size == (640, 480) else base.for_resolution(*size)
    renderer = Renderer(pitch)
    rng = np.random.default_rng(seed)
    frames = [(t, renderer.render(t, rng).image) for t in (random_truth(rng) for _ in range(n))]
    ms, pos, head, ok, total, kms = [], [], [], 0, 0, []
    for i, (truth, img) in enumerate(frames):
        vision = Vision(VisionConfig.from_pitch(base))  # independent scenes: no track carries over
        t0 = time.perf_counter()
        world = vision.process(img, (i + 1) * 33_000_000)
        ms.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        kmeans_spots(img, vision.config.thresholds)
        kms.append((time.perf_counter() - t0) * 1e3)
        found = {(r.team, r.marker): r for r in world.robots}
        for g in truth.robots:
            total += 1
            r = found[(g.team, g.marker)]
            d = math.hypot(r.x - g.x, r.y - g.y)
            if r.visible and d < 0.05:
                ok += 1
                pos.append(d * 1e3)
                dh = math.atan2(math.sin(r.heading - g.heading), math.cos(r.heading - g.heading))
                head.append(abs(math.degrees(dh)))
    return {"ms_p50": float(np.median(ms)), "ms_p99": float(np.percentile(ms, 99)),
            "kmeans_spots_ms_p50": float(np.median(kms)), "pos_err_mm_median": float(np.median(pos)),
            "heading_err_deg_p95": float(np.percentile(head, 95)), "id_accuracy": ok / total}


def kmeans_accuracy(n: int, seed: int) -> dict:
    """Identities and position error when the original K-means grouping feeds the same pipeline."""
    base = load_pitch(0)
    renderer = Renderer(base)
    rng = np.random.default_rng(seed)
    vision = Vision(VisionConfig.from_pitch(base))
    ours = Vision(VisionConfig.from_pitch(base))
    vision.finder.find = lambda img, region=None: kmeans_spots(img, vision.config.thresholds)  # type: ignore[method-assign]
    res = {"kmeans": [0, 0, []], "ours": [0, 0, []]}
    for i in range(n):
        truth = random_truth(rng)
        # one robot in four loses a corner spot under an arm or a hand: K is then wrong
        img = renderer.render(truth, rng).image
        for name, v in (("kmeans", vision), ("ours", ours)):
            w = v.process(img, (i + 1) * 33_000_000)
            f = {(r.team, r.marker): r for r in w.robots}
            for g in truth.robots:
                r = f[(g.team, g.marker)]
                d = math.hypot(r.x - g.x, r.y - g.y)
                res[name][1] += 1
                if r.visible and d < 0.05:
                    res[name][0] += 1
                    res[name][2].append(d * 1e3)
    return {k: {"id_accuracy": a / t, "pos_err_mm_median": float(np.median(e)) if e else None}
            for k, (a, t, e) in res.items()}


def service_rss(n: int, seed: int) -> dict:
    """Peak RSS (MB) and wall time of the real service (`python -m services.vision --batch`) on
    `n` rendered 640x480 frames, as a child process (its VmHWM from /proc, read while it runs)."""
    base = load_pitch(0)
    renderer = Renderer(base)
    rng = np.random.default_rng(seed)
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(n):
            cv2.imwrite(str(Path(tmp) / f"{i:05d}.png"), renderer.render(random_truth(rng), rng).image)
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "services.vision", "--batch", tmp, "--out", str(Path(tmp) / "w.jsonl")],
                                cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        # VmHWM of the child's own address space (exec starts a new one; getrusage of children
        # would count the pages it shared with this big process between fork and exec)
        peak_kb = 0
        while proc.poll() is None:
            try:
                for line in Path(f"/proc/{proc.pid}/status").read_text().splitlines():
                    if line.startswith("VmHWM:"):
                        peak_kb = max(peak_kb, int(line.split()[1]))
            except (OSError, ValueError):
                pass
            time.sleep(0.01)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"vision service failed: {proc.stderr.read()[-2000:]}")
        lines = (Path(tmp) / "w.jsonl").read_text().splitlines()
        peak = peak_kb
        visible = sum(sum(r["visible"] for r in json.loads(x)["robots"]) for x in lines)
    return {"service_peak_rss_mb": round(peak / 1024, 1), "service_frames": len(lines),
            "service_wall_s": round(wall, 2), "service_robots_seen": visible / max(1, 4 * len(lines))}


def autocal_off_loop(n: int, seed: int) -> dict:
    """ms per frame of the pipeline while automatic calibration searches without pause in its
    child process (SearchWorker, as the service runs it), beside the same frames with no search,
    and the search's own time in line (what each search used to stall the frame loop by)."""
    from services.vision.autocal import AutoCalibration
    from services.vision.worker import SearchWorker
    base = load_pitch(0)
    renderer = Renderer(base)
    rng = np.random.default_rng(seed)
    frames = [renderer.render(random_truth(rng), rng).image for _ in range(20)]
    inline = []
    for img in frames[:5]:
        t0 = time.perf_counter()
        AutoCalibration.search(img, base)
        inline.append((time.perf_counter() - t0) * 1e3)
    worker = SearchWorker()
    try:
        while not worker.idle:
            time.sleep(0.01)
        out = {}
        for searching in (False, True):
            vision = Vision(VisionConfig.from_pitch(base))
            ms, searches = [], 0
            for i in range(n):
                img = frames[i % len(frames)]
                t0 = time.perf_counter()
                if searching:
                    searches += worker.poll() is not None
                    if worker.idle:
                        worker.submit(img, base, 0)
                vision.process(img, (i + 1) * 33_000_000)
                ms.append((time.perf_counter() - t0) * 1e3)
                time.sleep(0.002)  # a paced loop, as with a camera (the child gets the CPU it needs)
            key = "searching" if searching else "idle"
            out[f"ms_p50_{key}"], out[f"ms_p99_{key}"] = float(np.median(ms)), float(np.percentile(ms, 99))
            if searching:
                out["searches"] = searches
    finally:
        worker.close()
    out["inline_search_ms_p50"] = float(np.median(inline[1:]))
    return out


def real(seconds: float, camera_seed: int = 5, scene_seed: int = 101) -> dict:
    """The real path on recording-like frames (held-out seeds: not the tests')."""
    base = load_pitch(0)
    cam = ProfiledCamera(base, "recording", seed=camera_seed)
    seqs = [scenes.parked_scene(scene_seed, seconds, cam.dim_centre_m),
            scenes.washed_scene(scene_seed + 1, seconds, lambda t: cam.hot_spots_m(t)[0][:2])]
    clean = ProfiledCamera(base, "clean", seed=camera_seed)
    out: dict = {"ms": [], "ms_whole": [], "ms_clean": [], "worlds": [], "truths": []}
    t_render = time.perf_counter()
    shots = [[cam.shoot(t, t.sim_time_s) for t in seq] for seq in seqs]
    out["render_s"] = time.perf_counter() - t_render
    for seq, sh in zip(seqs, shots):
        jpegs, stamps = [s.jpeg for s in sh], [s.stamp_s for s in sh]
        worlds, ms = replay(jpegs, stamps, base)
        out["ms"] += ms
        out["worlds"] += worlds
        out["truths"] += [s.truth for s in sh]
        out["ms_whole"] += replay(jpegs, stamps, base, decode_scale=1)[1]
        cl = [clean.shoot(t, t.sim_time_s).jpeg for t in seq]
        out["ms_clean"] += replay(cl, stamps, base)[1]
    sc = score(out["worlds"], out["truths"])
    return {"score": sc, "ms_p50": float(np.median(out["ms"])), "ms_p99": float(np.percentile(out["ms"], 99)),
            "ms_whole_p50": float(np.median(out["ms_whole"])), "ms_clean_p50": float(np.median(out["ms_clean"])),
            "frames": len(out["ms"]), "jpeg_kb": float(np.mean([len(s.jpeg) for sh in shots for s in sh])) / 1024}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--real-seconds", type=float, default=15.0, help="length of each recording-like scene (30 fps)")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    rl = real(args.real_seconds)
    r640 = run((640, 480), args.frames, 1)
    r1280 = run((1280, 720), max(50, args.frames // 2), 2)
    km = kmeans_accuracy(max(40, args.frames // 4), 3)
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    svc = service_rss(max(30, args.frames // 2), 4)
    ac = autocal_off_loop(max(200, 2 * args.frames), 5)
    print(f"640x480   whole pipeline: {r640['ms_p50']:.3f} ms median, {r640['ms_p99']:.3f} ms p99; "
          f"K-means spot grouping alone: {r640['kmeans_spots_ms_p50']:.3f} ms median")
    print(f"1280x720  whole pipeline: {r1280['ms_p50']:.3f} ms median, {r1280['ms_p99']:.3f} ms p99; "
          f"K-means spot grouping alone: {r1280['kmeans_spots_ms_p50']:.3f} ms median")
    print(f"accuracy (640x480): position {r640['pos_err_mm_median']:.2f} mm median, heading "
          f"{r640['heading_err_deg_p95']:.2f} deg p95, identities {100 * r640['id_accuracy']:.1f}%")
    print(f"grouping on the same frames: ours {km['ours']}, K-means {km['kmeans']}")
    print(f"peak RSS {rss_mb:.0f} MB (this process, holding the rendered frames); the vision service alone: "
          f"{svc['service_peak_rss_mb']:.0f} MB over {svc['service_frames']} frames in batch mode "
          f"({svc['service_wall_s']} s with start-up, robots seen {100 * svc['service_robots_seen']:.1f}%)")
    print(f"autocal searching in its child process ({ac['searches']} searches): the pipeline "
          f"{ac['ms_p50_searching']:.3f} ms median, {ac['ms_p99_searching']:.3f} ms p99 (no search: "
          f"{ac['ms_p50_idle']:.3f} / {ac['ms_p99_idle']:.3f}); one search in line stalled it "
          f"{ac['inline_search_ms_p50']:.0f} ms")
    sc = rl["score"]
    print(f"recording-like frames ({rl['frames']} of 640x480, JPEG {rl['jpeg_kb']:.0f} kB, from automatic calibration): "
          f"JPEG in -> world out {rl['ms_p50']:.3f} ms median, {rl['ms_p99']:.3f} ms p99 (decoded whole: "
          f"{rl['ms_whole_p50']:.3f} ms; clean renders through the same path: {rl['ms_clean_p50']:.3f} ms)")
    print(f"  all four found {sc.all_four_pct:.1f}% of frames, {sc.swaps} swaps ({sc.misnamed_frames} misnamed "
          f"robot-frames), heading {sc.heading_err_deg_p95:.2f} deg p95, ball found {sc.ball_found_pct:.1f}% where "
          f"visible, false ball {sc.false_ball_pct:.1f}% of frames; robots marked seen {sc.visible_pct:.1f}%; "
          f"per robot found {', '.join(f'{k} {v:.1f}%' for k, v in sc.found_pct.items())}")
    print(json.dumps({"ms_p50_640": round(r640["ms_p50"], 3), "ms_p99_640": round(r640["ms_p99"], 3),
                      "ms_p50_1280": round(r1280["ms_p50"], 3), "ms_p99_1280": round(r1280["ms_p99"], 3),
                      "kmeans_ms_p50_640": round(r640["kmeans_spots_ms_p50"], 3),
                      "kmeans_id_accuracy": km["kmeans"]["id_accuracy"],
                      "pos_err_mm_median": round(r640["pos_err_mm_median"], 3),
                      "heading_err_deg_p95": round(r640["heading_err_deg_p95"], 3),
                      "id_accuracy": r640["id_accuracy"], "peak_rss_mb": round(rss_mb, 1),
                      "service_peak_rss_mb": svc["service_peak_rss_mb"],
                      "ms_p50_640_autocal_searching": round(ac["ms_p50_searching"], 3),
                      "ms_p99_640_autocal_searching": round(ac["ms_p99_searching"], 3),
                      "autocal_inline_search_ms": round(ac["inline_search_ms_p50"], 1),
                      "real_ms_p50": round(rl["ms_p50"], 3), "real_all_four_pct": round(sc.all_four_pct, 2),
                      "real_swaps": sc.swaps, "real_heading_err_deg_p95": round(sc.heading_err_deg_p95, 3),
                      "real_ball_found_pct": round(sc.ball_found_pct, 2),
                      "real_false_ball_pct": round(sc.false_ball_pct, 2),
                      "real_ms_p99": round(rl["ms_p99"], 3), "real_ms_p50_whole_decode": round(rl["ms_whole_p50"], 3),
                      "clean_jpeg_ms_p50": round(rl["ms_clean_p50"], 3), "real_frames": rl["frames"]}))


if __name__ == "__main__":
    main()
