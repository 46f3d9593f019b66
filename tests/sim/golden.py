"""Golden fingerprints of seeded headless simulator runs: "same results" made checkable.

Each scene is a seeded Simulation driven by a seeded controller for a fixed number of physics
steps (contacts included: robots ramming robots, a ball crushed into a corner, a grab and a spin
kick, wall bounces, the real motor model with its dead band and spread). Its fingerprint is the
exact poses (x, y, heading of every robot; x, y, vx, vy of the ball, as float.hex) at chosen
steps, and a SHA-256 over the same numbers at every step. tests/sim/test_golden.py compares a
fresh run with tests/sim/golden.json bit for bit.

A change that is meant to change the physics (or a scene) updates the file on purpose, and says
so in its commit:

    .venv/bin/python -m tests.sim.golden --update        # rewrite tests/sim/golden.json
    .venv/bin/python -m tests.sim.golden                 # compare only, print what differs
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import struct
import sys
from pathlib import Path
from typing import Callable

import numpy as np

from services.sim.engine import ROBOT_IDS, SimConfig, Simulation
from services.sim.motors import MotorParams
from venus.drive import DriveSpec
from venus.holonomic import velocity

GOLDEN = Path(__file__).resolve().parent / "golden.json"
CHECK_EVERY = 100  # steps between recorded checkpoints (0.5 s of simulated time)


def _scatter(sim: Simulation, rng: np.random.Generator) -> None:
    """Robots apart at random poses, the ball moving fast."""
    f = sim.world.field
    placed: list[tuple[float, float]] = []
    for rid in ROBOT_IDS:
        while True:
            x, y = rng.uniform(-f.half_length + 0.15, f.half_length - 0.15), rng.uniform(-f.half_width + 0.15, f.half_width - 0.15)
            if all(math.hypot(x - a, y - b) > 0.3 for a, b in placed):
                break
        placed.append((x, y))
        sim.place_robot(rid, x, y, rng.uniform(-math.pi, math.pi))
    a = rng.uniform(-math.pi, math.pi)
    sim.place_ball(rng.uniform(-0.5, 0.5), rng.uniform(-0.4, 0.4), 3.0 * math.cos(a), 3.0 * math.sin(a))


def random_play(seed: int) -> tuple[Simulation, Callable[[Simulation, int], None]]:
    """Random drives, turns, grabbers and ball kicks: walls, goals and robots in the way."""
    sim = Simulation(SimConfig(seed=seed))
    rng = np.random.default_rng(100 + seed)
    _scatter(sim, rng)

    def control(s: Simulation, step: int) -> None:
        if step % 20:
            return
        for rid in ROBOT_IDS:
            if rng.random() < 0.2:
                s.drive(rid, rng.uniform(-math.pi, math.pi), 100, rng.uniform(-40, 40))
            if rng.random() < 0.05:
                s.grabber(rid, bool(rng.random() < 0.5))
        if rng.random() < 0.05 and s.world.ball.held_by is None:
            s.world.ball.vx, s.world.ball.vy = rng.uniform(-4, 4), rng.uniform(-4, 4)

    return sim, control


def ram(seed: int) -> tuple[Simulation, Callable[[Simulation, int], None]]:
    """Half the robots chase the ball at full power, the other half ram each other."""
    sim = Simulation(SimConfig(seed=seed))
    rng = np.random.default_rng(500 + seed)
    _scatter(sim, rng)

    def control(s: Simulation, step: int) -> None:
        if step % 6:
            return
        b = s.world.ball
        for k, rid in enumerate(ROBOT_IDS):
            r = s.robot(rid)
            target = b if k % 2 else s.robot(ROBOT_IDS[(k + 1) % 4])
            d = math.atan2(target.y - r.y, target.x - r.x) - r.heading + rng.normal(0, 0.3)
            s.drive(rid, d, 100, rng.uniform(-60, 60) if rng.random() < 0.3 else 0)

    return sim, control


def corner_crush(seed: int) -> tuple[Simulation, Callable[[Simulation, int], None]]:
    """One robot in a corner, its closed grabber's side to the ball; three more drive at the ball."""
    sim = Simulation(SimConfig(seed=seed))
    f = sim.world.field
    hl, hw = f.half_length, f.half_width
    rng = np.random.default_rng(700 + seed)
    corner, above, behind, beside = ROBOT_IDS[1], ROBOT_IDS[2], ROBOT_IDS[0], ROBOT_IDS[3]
    poses = {corner: (hl - 0.1243, -hw + 0.1243, 0.288), above: (hl - 0.1127, -hw + 0.3453, 0.137),
             behind: (hl - 0.3318, -hw + 0.325, -1.952), beside: (hl - 0.3435, -hw + 0.105, 0.02)}
    for rid, (x, y, h) in poses.items():
        sim.place_robot(rid, x, y, h)
    sim.place_ball(hl - 0.027, -hw + 0.231)

    def control(s: Simulation, step: int) -> None:
        if step % 6:
            return
        b = s.world.ball
        for rid in ROBOT_IDS:
            r = s.robot(rid)
            s.drive(rid, math.atan2(b.y - r.y, b.x - r.x) - r.heading + rng.normal(0, 0.2), 100, rng.uniform(-30, 30))

    return sim, control


def grab_and_kick(seed: int) -> tuple[Simulation, Callable[[Simulation, int], None]]:
    """A robot opens its grabber, drives onto the ball, closes on it while pushing, carries it,
    then spins and opens: the spin kick (the real motor model's lag and spread throughout)."""
    sim = Simulation(SimConfig(seed=seed))
    rid = ROBOT_IDS[0]
    for other in ROBOT_IDS[1:]:
        sim.lift(other)
    sim.place_robot(rid, -0.4, 0.3, 0.0)
    sim.place_ball(-0.2, 0.3)
    script = {0: lambda s: s.grabber(rid, True), 100: lambda s: s.drive(rid, 0.0, 30),
              200: lambda s: s.grabber(rid, False), 300: lambda s: s.drive(rid, 0.0, 60),
              400: lambda s: s.spin(rid, 100), 460: lambda s: s.grabber(rid, True),
              520: lambda s: s.spin(rid, 0)}

    def control(s: Simulation, step: int) -> None:
        if step in script:
            script[step](s)

    return sim, control


def true_units(seed: int) -> tuple[Simulation, Callable[[Simulation, int], None]]:
    """The gateway's mixer (true m/s and rad/s through the drive description) on the real motor
    model: slow crawls near the dead band, a saturated sprint, curves."""
    sim = Simulation(SimConfig(seed=seed, motors=MotorParams()))
    rng = np.random.default_rng(900 + seed)
    drive = DriveSpec.for_robot(ROBOT_IDS[0])
    _scatter(sim, rng)

    def control(s: Simulation, step: int) -> None:
        if step % 40:
            return
        for rid in ROBOT_IDS:
            speed = float(rng.choice([0.02, 0.1, 0.3, 0.6, 2.0]))
            mix = velocity(drive, rng.uniform(-math.pi, math.pi), speed, rng.uniform(-3, 3))
            s.set_powers(rid, mix.powers)

    return sim, control


SCENES: dict[str, tuple[Callable, int, int]] = {  # name -> (scene, seed, steps)
    "random_play": (random_play, 3, 1600),
    "ram": (ram, 1, 1200),
    "corner_crush": (corner_crush, 0, 600),
    "grab_and_kick": (grab_and_kick, 2, 800),
    "true_units": (true_units, 4, 1200),
}


def state(sim: Simulation) -> list[float]:
    b = sim.world.ball
    out = [b.x, b.y, b.vx, b.vy]
    for r in sim.world.robots:
        out += [r.x, r.y, r.heading]
    return out


def fingerprint(name: str) -> dict:
    scene, seed, steps = SCENES[name]
    sim, control = scene(seed)
    digest = hashlib.sha256()
    checkpoints: dict[str, str] = {}
    for step in range(steps):
        control(sim, step)
        sim.step()
        values = state(sim)
        digest.update(struct.pack(f"<{len(values)}d", *values))
        if (step + 1) % CHECK_EVERY == 0:
            checkpoints[str(step + 1)] = " ".join(v.hex() for v in values)
    return {"seed": seed, "steps": steps, "sha256": digest.hexdigest(), "checkpoints": checkpoints,
            "layout": "ball x y vx vy, then x y heading of " + " ".join(r.robot_id for r in sim.world.robots)}


def differences(name: str, got: dict, want: dict) -> list[str]:
    """What differs, in words: the first checkpoint that moved, and by how much."""
    if got == want:
        return []
    out = [f"{name}: sha256 {got['sha256'][:12]} != golden {want['sha256'][:12]}"]
    for step, values in want["checkpoints"].items():
        mine = got["checkpoints"].get(step)
        if mine != values:
            worst = (max(abs(float.fromhex(a) - float.fromhex(b)) for a, b in zip(mine.split(), values.split()))
                     if mine else math.inf)
            out.append(f"{name}: first different checkpoint at step {step}, largest difference {worst:.3g}")
            break
    return out


def load() -> dict:
    return json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tests.sim.golden", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--update", action="store_true", help="rewrite tests/sim/golden.json from fresh runs")
    args = p.parse_args(argv)
    fresh = {name: fingerprint(name) for name in SCENES}
    if args.update:
        GOLDEN.write_text(json.dumps(fresh, indent=1, sort_keys=True) + "\n")
        print(f"wrote {GOLDEN} ({len(fresh)} scenes)")
        return 0
    golden = load()
    diffs = [d for name in SCENES for d in differences(name, fresh[name], golden.get(name, {"sha256": "none",
                                                                                          "checkpoints": {}}))]
    print("\n".join(diffs) if diffs else f"all {len(fresh)} scenes match {GOLDEN.name}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
