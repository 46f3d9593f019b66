"""Field maps without the bus: the grid, the FieldMap message against the strategy's own forces
at the same points, the drawing against the field's values, and `venus map` on a world file and
on a recording."""
from __future__ import annotations

import math
import subprocess
import sys

import cv2
import msgspec
import numpy as np
import pytest

from schemas import codec, keys
from schemas.messages import FieldMap, Pitch, Referee, StrategyStatus
from services.fieldmap.core import FieldMapper
from tests.conftest import ROOT
from tests.strategy.worlds import STAMP, world
from venus import cli as venus_cli
from venus.fieldmap import cli as map_cli
from venus.fieldmap import draw
from venus.fieldmap.grid import (DEFAULT_RESOLUTION_M, FIELD_STATES, Grid, NotComposable, field_over, from_message,
                                 geometry_for, state_plan, to_message)
from venus.strategy import plans as P
from venus.strategy.config import StrategyConfig
from venus.strategy.states import STATES

CFG = StrategyConfig()
GEOMETRY = geometry_for(CFG, None)
GRID = Grid.over(GEOMETRY)
# every robot on the pitch, the ball free between them: every state can be composed
BUSY = dict(ball=(0.3, 0.2), yellow_green=(-0.5, 0.0, 0.0), yellow_pink=(0.4, -0.5, 0.0),
            blue_green=(0.8, 0.3, math.pi), blue_pink=(0.2, 0.6, math.pi))
RNG = np.random.default_rng(15)


def chosen_cells(n: int = 40) -> list[tuple[int, int]]:
    cells = [(0, 0), (GRID.rows - 1, GRID.cols - 1), (GRID.rows // 2, GRID.cols // 2)]
    return cells + [(int(i), int(j)) for i, j in zip(RNG.integers(0, GRID.rows, n), RNG.integers(0, GRID.cols, n))]


def test_the_grid_covers_the_pitch_in_2_cm_cells_symmetric_about_the_centre():
    g = GEOMETRY
    assert GRID.resolution == DEFAULT_RESOLUTION_M == map_cli.DEFAULT_RESOLUTION_M
    assert abs(GRID.x0 + GRID.xy(0, GRID.cols - 1)[0]) < 1e-12 and abs(GRID.y0 + GRID.xy(GRID.rows - 1, 0)[1]) < 1e-12
    assert -g.half_length < GRID.x0 < -g.half_length + GRID.resolution  # centres inside the walls, none lost
    assert -g.half_width < GRID.y0 < -g.half_width + GRID.resolution
    pts = GRID.points()
    assert pts.shape == (GRID.rows, GRID.cols, 2) and (GRID.rows, GRID.cols) == (103, 137)
    for i, j in chosen_cells():
        assert tuple(pts[i, j]) == pytest.approx(GRID.xy(i, j)) and GRID.cell(*GRID.xy(i, j)) == (i, j)
    with pytest.raises(ValueError, match="resolution"):
        Grid.over(g, 0.0)


@pytest.mark.parametrize("state", FIELD_STATES)
def test_the_field_map_message_carries_the_strategys_forces_at_the_same_points(state):
    w = world(**BUSY)
    plan = state_plan(state, w, CFG, GEOMETRY, side=-1.0)
    assert plan.state == state and plan.terms
    msg = to_message("yellow-green", state, GRID, *field_over(plan, GRID), stamp_ns=w.stamp_ns)
    got = codec.decode(codec.encode(msg), FieldMap)  # the wire and back
    assert (got.robot, got.state, got.rows, got.cols, got.resolution) == ("yellow-green", state, 103, 137, 0.02)
    grid, u, f = from_message(got)
    for i, j in chosen_cells():
        x, y = got.x0 + j * got.resolution, got.y0 + i * got.resolution  # FieldMap's own layout
        k = i * got.cols + j
        u_s, f_s = P.evaluate(plan.terms, (x, y))  # the strategy's sum at that one point
        assert got.potential[k] == pytest.approx(float(u_s), rel=1e-12, abs=1e-12)
        assert (got.force_x[k], got.force_y[k]) == pytest.approx(tuple(f_s), rel=1e-12, abs=1e-12)
        assert u[i, j] == got.potential[k] and tuple(f[i, j]) == (got.force_x[k], got.force_y[k])
    # at the robot itself: what the strategy reads for its decision
    me = (-0.5, 0.0)
    assert float(plan.at(me)[0]) == pytest.approx(float(P.evaluate(plan.terms, me)[0]))


def test_each_state_is_made_of_its_own_fields():
    w = world(**BUSY)
    names = {s: [t.name for t in state_plan(s, w, CFG, GEOMETRY, -1.0).terms] for s in FIELD_STATES}
    assert names["FREE_BALL_YOURS"] == ["walls", "robots", "ball"]
    assert names["ENEMY1_BALL_TAKE_GOAL"][-1] == names["ENEMY_BALL_TAKE_PASS"][-1] == "block"
    assert names["FREE_BALL_NONE_GOALSIDE"][-1] == "anchor"
    assert any("shadow" in n for n in names["FREE_BALL_BOTH_GOALSIDE"])
    assert names["ATTACK_GOAL"] == ["walls", "robots"]
    u_ball = field_over(state_plan("FREE_BALL_YOURS", w, CFG, GEOMETRY, -1.0), GRID)[0]
    assert GRID.cell(0.3, 0.2) == np.unravel_index(np.argmin(u_ball), u_ball.shape)  # the well is at the ball
    assert set(FIELD_STATES) == set(STATES)  # every state of Table 2 has its fields


def test_a_state_that_needs_a_robot_off_the_pitch_says_which_and_auto_picks_table_2s():
    alone = world(ball=(0.3, 0.2), ghosts=("yellow-pink", "blue-green", "blue-pink"))
    with pytest.raises(NotComposable, match="not on the pitch.*yellow-green"):
        state_plan("ATTACK_PASS", alone, CFG, GEOMETRY, -1.0)
    with pytest.raises(NotComposable, match="not a state with fields"):
        state_plan("CHASE", alone, CFG, GEOMETRY, -1.0)
    with pytest.raises(NotComposable, match="blue-pink is not on the pitch"):
        state_plan("FREE_BALL_YOURS", alone, StrategyConfig(robot="blue-pink"), GEOMETRY, 1.0)
    assert state_plan("auto", alone, CFG, GEOMETRY, -1.0).state == "FREE_BALL_YOURS"


def test_the_mapper_maps_running_strategies_and_names_states_without_fields():
    mapper = FieldMapper()
    w = world(**BUSY)
    ref = Referee(stamp_ns=STAMP, phase="play", yellow_attacks="left", blue_attacks="right",
                  pitch=Pitch(length_m=2.6, width_m=2.0, goal_width_m=0.5))
    mapper.on_status(StrategyStatus(stamp_ns=STAMP, robot="yellow-green", state="FREE_BALL_YOURS"), 10.0)
    mapper.on_status(StrategyStatus(stamp_ns=STAMP, robot="blue-pink", state="CHASE"), 10.0)
    mapper.on_status(StrategyStatus(stamp_ns=STAMP, robot="nobody", state="CHASE"), 10.0)
    out = {o.robot: o for o in mapper.maps(w, ref, 10.5)}
    assert set(out) == {"yellow-green", "blue-pink"}
    ours = out["yellow-green"].msg
    assert ours.valid and ours.state == "FREE_BALL_YOURS" and ours.stamp_ns == w.stamp_ns
    assert (ours.cols, ours.rows) == (130, 100)  # the referee's 2.6 x 2.0 m pitch
    chaser = out["blue-pink"].msg
    assert not chaser.valid and chaser.state == "CHASE" and chaser.rows == chaser.cols == 0
    assert mapper.maps(w, ref, 11.6) == []  # no status for over a second: their strategies stopped


def test_the_fields_the_strategy_dropped_are_left_out_of_its_map():
    mapper = FieldMapper()
    w = world(**BUSY)
    full = state_plan("FREE_BALL_BOTH_GOALSIDE", w, CFG, GEOMETRY, -1.0)
    assert "pass_shadow1" in [t.name for t in full.terms]
    mapper.on_status(StrategyStatus(stamp_ns=STAMP, robot="yellow-green", state="FREE_BALL_BOTH_GOALSIDE",
                                    dropped=["pass_shadow1"]), 10.0)
    (out,) = mapper.maps(w, None, 10.1)
    _, u, _ = from_message(out.msg)
    rest = [t for t in full.terms if t.name != "pass_shadow1"]
    for i, j in chosen_cells(10):
        assert u[i, j] == pytest.approx(float(P.evaluate(rest, GRID.xy(i, j))[0]), rel=1e-12)
    assert not np.allclose(u, field_over(full, GRID)[0])


def pixel(img: np.ndarray, view: draw.View, x: float, y: float) -> tuple[int, int]:
    u, v = view.to_px(x, y)
    return int(round(float(v))), int(round(float(u)))


def nearest_shaft(p, shafts: np.ndarray) -> float:
    """The distance [px] from pixel p to the nearest arrow, shafts (S, 2, 2): tails and heads."""
    a, b = shafts[:, 0], shafts[:, 1]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-12), 0.0, 1.0)
    return float(np.min(np.hypot(*(p - (a + t[:, None] * ab)).T)))


@pytest.mark.parametrize("state", ["FREE_BALL_YOURS", "ENEMY_BALL_TAKE_PASS", "FREE_BALL_BOTH_GOALSIDE"])
def test_a_rendered_map_shows_the_fields_values_and_forces_at_chosen_grid_points(state, tmp_path):
    w = world(**BUSY)
    img, plan, grid, u, f, scale = map_cli.draw_map(state, w, None, CFG)
    path = tmp_path / "map.png"
    cv2.imwrite(str(path), img)
    png = cv2.imread(str(path))  # what the user gets
    assert png.shape == img.shape and np.array_equal(png, img)
    view = draw.View(GEOMETRY)
    shafts = draw.quiver(f, grid, view)
    arrows = np.array(shafts)
    busy = [(r.x, r.y, 0.16) for r in w.robots] + [(w.ball.x, w.ball.y, 0.05), (*plan.target, 0.06)]
    checked = 0
    for i, j in chosen_cells(400):
        x, y = grid.xy(i, j)
        r, c = pixel(png, view, x, y)
        if any(math.hypot(x - bx, y - by) < rad for bx, by, rad in busy) or nearest_shaft((c, r), arrows) < 7.0:
            continue  # an arrow, a robot or the ball is drawn there
        if abs(abs(x) - GEOMETRY.half_length) < 0.03 or abs(abs(y) - GEOMETRY.half_width) < 0.03 or abs(x) < 0.02 \
                or abs(abs(x) - (GEOMETRY.half_length - GEOMETRY.box_depth)) < 0.02 \
                or abs(abs(y) - GEOMETRY.box_half_width) < 0.02:
            continue  # the pitch's lines
        expected = float(P.evaluate(plan.terms, (x, y))[0])  # the field at that point, from the strategy
        assert tuple(int(v) for v in png[r, c]) == scale.colour(expected), (state, i, j, expected)
        checked += 1
    assert checked >= 150
    # the arrows: along the field's force at their cells, drawn in the image
    assert len(shafts) > 100
    for (u0, v0), (u1, v1) in shafts:
        x, y = view.from_px(u0, v0)
        fx, fy = P.evaluate(plan.terms, (float(x), float(y)))[1]
        angle = math.atan2(-(v1 - v0), u1 - u0)  # image y is down
        assert abs(math.remainder(angle - math.atan2(fy, fx), math.tau)) < 1e-6
    mids = [((u0 + u1) / 2, (v0 + v1) / 2) for (u0, v0), (u1, v1) in shafts if math.hypot(u1 - u0, v1 - v0) > 12]
    white = [png[int(round(v)), int(round(u))].min() > 150 for u, v in mids]
    assert sum(white) > 0.9 * len(white)
    # the colour bar: hi at its top, lo at its bottom
    left = view.margin_px * 2 + view.pitch_px[0] + 9
    top, bottom = view.margin_px + view.title_px, view.margin_px + view.title_px + view.pitch_px[1] - 1
    assert tuple(int(v) for v in png[top, left]) == scale.colour(scale.hi)
    assert tuple(int(v) for v in png[bottom, left]) == scale.colour(scale.lo)


def test_the_auto_scale_and_its_ticks():
    s = draw.Scale.auto(np.linspace(-10, 10, 1001))
    assert s.lo == pytest.approx(-9.6) and s.hi == pytest.approx(8.0)
    assert draw.Scale(-9.4, 6.0).ticks() == [-5, 0, 5]
    assert draw.Scale(-20, 20).ticks() == [-20, -10, 0, 10, 20]
    assert draw.Scale(0, 1).colour(-5) == draw.Scale(0, 1).colour(0) != draw.Scale(0, 1).colour(1)


def venus_map(*args, cwd):
    return subprocess.run([sys.executable, "-m", "venus", "map", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=60, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


def test_venus_map_draws_a_world_file_and_a_recording(tmp_path, monkeypatch, capsys):
    from venus.bag.writer import BagWriter
    ns = "venus/pitch0"
    w = world(**BUSY)
    (tmp_path / "world.yaml").write_text(msgspec.json.encode(w).decode())  # JSON is YAML
    out = venus_map("auto", "--world", "world.yaml", "--no-show", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "map-FREE_BALL_YOURS-yellow-green.png" in out.stdout
    img = cv2.imread(str(tmp_path / "map-FREE_BALL_YOURS-yellow-green.png"))
    expected, *_ = map_cli.draw_map("FREE_BALL_YOURS", w, None, CFG)
    assert np.array_equal(img, expected)

    # a recording: the world 1 s in, the referee's sides (yellow attacks left: defends the right)
    bag = tmp_path / "match.mcap"
    writer = BagWriter(bag, ns)
    t0 = STAMP
    for k in range(60):
        t = t0 + k * 33_000_000
        moved = world(**{**BUSY, "ball": (0.3 + 0.01 * k, 0.2)}, stamp_ns=t)
        writer.write(keys.WORLD.key(ns), t, codec.encode(moved))
        if k % 3 == 0:
            writer.write(keys.REFEREE.key(ns), t, codec.encode(Referee(stamp_ns=t, phase="play",
                                                                         yellow_attacks="left",
                                                                         blue_attacks="right")))
    writer.close()
    out = venus_map("FREE_BALL_YOURS", "--bag", "match.mcap", "--at", "1.0", "-o", "bag.png", "--range", "-20", "20",
                    "--no-show", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    k = 30  # the last world at or before 1.0 s: 30 * 33 ms
    at_1s = world(**{**BUSY, "ball": (0.3 + 0.01 * k, 0.2)}, stamp_ns=t0 + k * 33_000_000)
    ref = Referee(stamp_ns=t0, phase="play", yellow_attacks="left", blue_attacks="right")
    expected, plan, *_ = map_cli.draw_map("FREE_BALL_YOURS", at_1s, ref, CFG, scale_range=(-20.0, 20.0))
    assert np.array_equal(cv2.imread(str(tmp_path / "bag.png")), expected)
    assert plan.target == pytest.approx((0.6, 0.2))

    # clear errors, no file
    for args, message in ((("NOT_A_STATE", "--world", "world.yaml"), "not a state with fields"),
                          (("auto", "--world", "missing.yaml"), "cannot read it"),
                          (("auto", "--bag", "world.yaml"), "not an MCAP file"),
                          (("auto", "--bag", "match.mcap", "--at", "99"), "the recording lasts"),
                          (("auto", "--world", "world.yaml", "--robot", "red-green"), "robot 'red-green'"),
                          (("auto", "--world", "world.yaml", "--range", "5", "1"), "LO must be below HI"),
                          (("auto", "--world", "world.yaml", "--colormap", "rainbow"), "colour map must be one of")):
        with monkeypatch.context() as m:
            m.chdir(tmp_path)
            assert venus_cli.main(["map", *args, "--no-show", "-o", "never.png"]) == 2, args
        assert message in capsys.readouterr().err, args
    assert not (tmp_path / "never.png").exists()
