"""The fieldmap service as a process, over a real router, beside real strategy processes: the map
of our robot's state at 2 Hz, its potential at the robot the strategy's own, its forces those of
the strategy's fields at the same points; a chaser's map names its state and has no grid; a
strategy that stops is no longer mapped."""
from __future__ import annotations

import threading
import time

import pytest

from schemas import keys
from schemas.messages import FieldMap, Referee, StrategyStatus, now_ns
from tests.conftest import wait_for
from tests.fieldmap.test_maps import BUSY, CFG, GEOMETRY, GRID, chosen_cells
from tests.strategy.worlds import world
from venus import bus
from venus.fieldmap.grid import from_message, state_plan
from venus.strategy import plans as P



def feed(world_pub, referee_pub, stop: threading.Event, every_tenth=None) -> threading.Thread:
    """The world at 30 Hz (the same poses, fresh stamps); the referee, and `every_tenth(stamp)`, at
    10 Hz; until `stop` is set."""
    def publish() -> None:
        k = 0
        while not stop.wait(1 / 30):
            t = now_ns()
            world_pub.put(world(**BUSY, stamp_ns=t))
            if k % 3 == 0:
                referee_pub.put(Referee(stamp_ns=t, phase="play", yellow_attacks="right", blue_attacks="left"))
                if every_tenth is not None:
                    every_tenth(t)
            k += 1

    feeder = threading.Thread(target=publish, daemon=True)
    feeder.start()
    return feeder

def test_fieldmap_maps_each_running_strategy_with_the_strategys_own_fields(router, procs):
    ours = procs.python("-m", "services.strategy", "--robot", "yellow-green", "--log-level", "WARNING", *router.argv())
    procs.python("-m", "services.strategy", "--robot", "blue-pink", "--behaviour", "chaser", "--log-level", "WARNING",
                 *router.argv())
    fieldmap = procs.python("-m", "services.fieldmap", "--log-level", "WARNING", *router.argv())
    me = BUSY["yellow_green"][:2]
    assert GRID.xy(*GRID.cell(*me)) == pytest.approx(me, abs=1e-12)  # our robot sits on a cell's centre
    stop = threading.Event()
    maps: dict[str, list[tuple[float, FieldMap]]] = {"yellow-green": [], "blue-pink": []}
    with bus.Node("probe", router.options(), heartbeat=False, handle_signals=False) as node:
        world_pub = node.publisher(keys.WORLD)
        referee_pub = node.publisher(keys.REFEREE)
        status = node.latest(keys.STRATEGY_STATUS, robot="yellow-green")
        node.subscribe(keys.FIELD_MAP, lambda m, k: maps[m.robot].append((time.monotonic(), m))
                       if m.robot in maps else None)

        feeder = feed(world_pub, referee_pub, stop)
        try:
            got = wait_for(lambda: [m for _, m in maps["yellow-green"] if m.valid], 40)[-1]
            st = wait_for(lambda: (s := status.poll()) is not None and s.state == got.state and s, 5)
            assert got.state == "FREE_BALL_YOURS" and (got.rows, got.cols, got.resolution) == (103, 137, 0.02)
            grid, u, f = from_message(got)
            # the potential the strategy process reads at its robot, in the map's cell there
            assert u[grid.cell(*me)] == pytest.approx(st.potential, rel=1e-9)
            # the forces: the strategy's fields at the same points
            plan = state_plan(got.state, world(**BUSY), CFG, GEOMETRY, side=-1.0)
            for i, j in chosen_cells():
                u_s, f_s = P.evaluate(plan.terms, grid.xy(i, j))
                assert u[i, j] == pytest.approx(float(u_s), rel=1e-12)
                assert tuple(f[i, j]) == pytest.approx(tuple(f_s), rel=1e-12, abs=1e-12)
            # the chaser drives without fields: its map says so
            chaser = wait_for(lambda: maps["blue-pink"], 10)[-1][1]
            assert not chaser.valid and chaser.state in ("CHASE", "DRIVE_GRAB") and chaser.rows == chaser.cols == 0

            # twice a second
            n0, t0 = len(maps["yellow-green"]), time.monotonic()
            time.sleep(3.0)
            rate = (len(maps["yellow-green"]) - n0) / (time.monotonic() - t0)
            assert 1.3 < rate < 2.7, rate

            # our strategy stops: its robot is no longer mapped (within a second of its last status)
            ours.terminate()
            ours.wait(10)
            stopped = time.monotonic()
            time.sleep(2.0)
            assert all(t < stopped + 1.6 for t, _ in maps["yellow-green"])
            assert maps["blue-pink"][-1][0] > stopped + 1.0  # the chaser still is
            assert fieldmap.poll() is None
        finally:
            stop.set()
            feeder.join()


def test_venus_map_draws_the_world_live_from_the_bus(router, procs, tmp_path):
    import cv2
    import numpy as np

    from tests.fieldmap.test_maps import venus_map
    from venus.fieldmap import cli as map_cli
    stop = threading.Event()
    w = world(**BUSY)
    ref = Referee(stamp_ns=now_ns(), phase="play", yellow_attacks="left", blue_attacks="right")
    with bus.Node("probe", router.options(), heartbeat=False, handle_signals=False) as node:
        world_pub, referee_pub = node.publisher(keys.WORLD), node.publisher(keys.REFEREE)

        def publish() -> None:
            while not stop.wait(0.05):
                world_pub.put(w)
                referee_pub.put(ref)

        feeder = threading.Thread(target=publish, daemon=True)
        feeder.start()
        try:
            out = venus_map("FREE_BALL_YOURS", "--robot", "yellow-pink", "-o", "live.png", "--no-show",
                            *router.argv(), cwd=tmp_path)
        finally:
            stop.set()
            feeder.join()
    assert out.returncode == 0, out.stderr
    expected, plan, *_ = map_cli.draw_map("FREE_BALL_YOURS", w, ref, CFG.__class__(robot="yellow-pink"))
    assert np.array_equal(cv2.imread(str(tmp_path / "live.png")), expected)
    # with nothing on the bus, it says so
    out = venus_map("auto", "--timeout", "1", "--no-show", *router.argv(), cwd=tmp_path)
    assert out.returncode == 2 and "no world state on" in out.stderr


def test_a_map_nobody_subscribes_to_is_not_computed(router, procs):
    """In a match with no dashboard page open nobody reads the maps: the service computes none
    (its heartbeat counts them as unwatched) until a subscriber to a robot's map appears, and
    then only that robot's."""
    fieldmap = procs.python("-m", "services.fieldmap", "--log-level", "WARNING", *router.argv())
    stop = threading.Event()
    beats: list = []
    with bus.Node("probe", router.options(), heartbeat=False, handle_signals=False) as node:
        world_pub, referee_pub = node.publisher(keys.WORLD), node.publisher(keys.REFEREE)
        status_pubs = {r: node.publisher(keys.STRATEGY_STATUS, robot=r) for r in ("yellow-green", "yellow-pink")}
        node.subscribe(keys.HEARTBEAT, lambda m, k: beats.append(m) if m.service == "fieldmap" else None)

        feeder = feed(world_pub, referee_pub, stop, lambda t: [pub.put(StrategyStatus(
            stamp_ns=t, robot=robot, state="FREE_BALL_YOURS")) for robot, pub in status_pubs.items()])
        try:
            # nobody subscribes: none is computed, both are counted as unwatched
            wait_for(lambda: beats and beats[-1].counters.get("field_map.unwatched", 0) >= 8, 40)
            assert beats[-1].counters.get("field_map.sent", 0) == 0, beats[-1].counters
            # a subscriber to yellow-pink's map: its maps come, twice a second; yellow-green's still not
            maps: list[FieldMap] = []
            node.subscribe(keys.FIELD_MAP, lambda m, k: maps.append(m), robot="yellow-pink")
            wait_for(lambda: len(maps) >= 2, 10)
            assert all(m.robot == "yellow-pink" and m.valid for m in maps)
            before = beats[-1].counters.get("field_map.unwatched", 0)
            wait_for(lambda: beats[-1].counters.get("field_map.unwatched", 0) >= before + 2, 10)
            assert beats[-1].counters["field_map.sent"] < beats[-1].counters["field_map.unwatched"]
            assert fieldmap.poll() is None
        finally:
            stop.set()
            feeder.join()
