"""Same results, checked: seeded headless runs against their golden fingerprints (tests/sim/golden.py).

The simulator's speed work claimed bit-identical trajectories, but nothing committed would have
failed if they changed. A change meant to change them updates the file on purpose:
`.venv/bin/python -m tests.sim.golden --update` (and says so in its commit).
"""
from __future__ import annotations

import math

import pytest

from services.sim.physics import ROBOT_RADIUS
from tests.sim import golden

GOLDEN = golden.load()


@pytest.mark.parametrize("name", sorted(golden.SCENES))
def test_a_seeded_run_is_bit_identical_to_its_golden_fingerprint(name):
    assert name in GOLDEN, f"no golden fingerprint for {name}: python -m tests.sim.golden --update"
    got = golden.fingerprint(name)
    assert not golden.differences(name, got, GOLDEN[name]), "\n".join(golden.differences(name, got, GOLDEN[name]))


def test_the_fingerprint_sees_a_change_in_the_last_bit():
    """A difference of one ulp in one robot's start is caught, and said where."""
    scene, seed, steps = golden.SCENES["ram"]
    real = golden.SCENES["ram"]

    def nudged(seed):
        sim, control = scene(seed)
        r = sim.world.robots[2]
        r.x = math.nextafter(r.x, math.inf)
        return sim, control

    golden.SCENES["ram"] = (nudged, seed, steps)
    try:
        diffs = golden.differences("ram", golden.fingerprint("ram"), GOLDEN["ram"])
    finally:
        golden.SCENES["ram"] = real
    assert diffs and "first different checkpoint at step" in diffs[-1]


def test_the_scenes_have_contacts_grabs_and_kicks():
    """The fingerprints cover what the speed work touched: robots against robots, the ball held."""
    contacts, held = {}, {}
    for name, (scene, seed, steps) in golden.SCENES.items():
        sim, control = scene(seed)
        contacts[name] = held[name] = 0
        for step in range(steps):
            control(sim, step)
            sim.step()
            rs = [r for r in sim.world.robots if not r.lifted]
            contacts[name] += any(math.hypot(a.x - b.x, a.y - b.y) < 2 * ROBOT_RADIUS + 0.002
                                  for i, a in enumerate(rs) for b in rs[i + 1:])
            held[name] += sim.world.ball.held_by is not None
    assert all(contacts[n] > 100 for n in ("random_play", "ram", "corner_crush", "true_units")), contacts
    assert held["grab_and_kick"] > 100, held
