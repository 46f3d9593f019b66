"""Configuration: a file, flags on top, and a bad file or flag gets one clear line, no traceback."""
from __future__ import annotations

import subprocess

import pytest

from venus.strategy.config import ConfigError, StrategyConfig, load, parse_set
from tests.conftest import PY, ROOT


def test_defaults_derive_the_teammate_and_the_enemies():
    cfg = StrategyConfig(robot="blue-pink")
    assert (cfg.team, cfg.mate, cfg.enemies) == ("blue", "blue-green", ("yellow-green", "yellow-pink"))
    assert StrategyConfig(robot="yellow-green", teammate="none").mate is None
    assert cfg.stale_after_s == pytest.approx(0.1)  # three frames at 30 Hz


def test_the_file_then_the_flags(tmp_path):
    f = tmp_path / "venus.yaml"
    f.write_text("robot: yellow-pink\nbehaviour: chaser\nsafe_kick_deg: 20\nopponents: [blue-pink, blue-green]\n"
                 "fields:\n  ball_amp: -0.5\n")
    cfg = load(f, {"behaviour": "venus", "fields.robot_amp": 0.05})
    assert cfg.robot == "yellow-pink" and cfg.behaviour == "venus" and cfg.safe_kick_deg == 20.0
    assert cfg.enemies == ("blue-pink", "blue-green")
    assert cfg.fields.ball_amp == -0.5 and cfg.fields.robot_amp == 0.05
    assert load(None, parse_set(["planner=venus1", "lease_ms=200", "opponents=blue-pink,blue-green"])).planner == "venus1"


@pytest.mark.parametrize("text,message", [
    ("safe_kick_dg: 3\n", "unknown key 'safe_kick_dg' (did you mean 'safe_kick_deg'?)"),
    ("robot: purple-x\n", "robot 'purple-x' is not one of"),
    ("max_speed_mps: fast\n", "max_speed_mps: expected float, got 'fast'"),
    ("max_speed_mps: -1\n", "max_speed_mps must be a positive number"),
    ("planner: venus3\n", "planner must be one of venus2, venus1"),
    ("a: [\n", "not valid YAML at line 2"),
    ("- robot\n", "expected a mapping of settings"),
    ("fields:\n  ball: 1\n", "unknown key 'fields.ball'"),
    ("robot: yellow-green\nteammate: yellow-green\n", "teammate is the robot itself"),
    ("robot: yellow-green\nopponents: [yellow-pink, blue-pink]\n", "opponents include the robot or its teammate"),
])
def test_a_bad_file_is_one_clear_line(tmp_path, text, message):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError) as err:
        load(f)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_service_refuses_a_bad_configuration_in_one_line_without_a_traceback(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("grab: sometimes\n")
    for argv in (["--params-file", str(f)], ["--params-file", str(tmp_path / "missing.yaml")], ["--set", "lease_ms"],
                 ["--set", "kick_range_m=far"]):
        out = subprocess.run([PY, "-m", "services.strategy", *argv], capture_output=True, text=True, cwd=ROOT, timeout=60)
        assert out.returncode == 2, out
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("strategy: ") and "Traceback" not in out.stderr, out.stderr
