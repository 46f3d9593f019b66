"""`extends:` and `script:` in compose files (venus/launch.py): a deployment built on another."""
from __future__ import annotations

import sys

import pytest

from tests.conftest import ROOT
from venus import launch


def test_a_file_extends_another_replacing_adding_and_removing_entries(tmp_path):
    (tmp_path / "base.yaml").write_text("""
bus: {mode: client}
roles:
  laptop:
    - {name: router, module: services.router}
    - {name: a, module: m.a, args: [--x]}
    - {name: b, module: m.b}
  other:
    - {name: c, module: m.c}
""")
    (tmp_path / "mine.yaml").write_text("""
extends: base.yaml
roles:
  laptop:
    - {name: a, script: my/a.py, args: [--y], session: true}
    - {name: b, remove: true}
    - {name: d, command: [./d]}
""")
    _, specs = launch.load(tmp_path / "mine.yaml", "laptop")
    assert [s.name for s in specs] == ["router", "a", "d"]
    assert specs[1].argv == [sys.executable, "my/a.py", "--y"] and specs[1].session
    assert specs[2].argv == ["./d"]
    assert [s.name for s in launch.load(tmp_path / "mine.yaml", "other")[1]] == ["c"]
    assert launch.bus_defaults(tmp_path / "mine.yaml") == {"mode": "client"}
    (tmp_path / "bad.yaml").write_text("extends: base.yaml\nroles: {laptop: [{name: zz, remove: true}]}\n")
    with pytest.raises(ValueError, match="nothing named 'zz'"):
        launch.load(tmp_path / "bad.yaml", "laptop")
    (tmp_path / "loop.yaml").write_text("extends: loop.yaml\nroles: {}\n")
    with pytest.raises(ValueError, match="circle"):
        launch.load(tmp_path / "loop.yaml")


def test_the_teammate_deployment_is_the_match_with_one_strategy_swapped():
    _, match = launch.load(ROOT / "compose" / "match.yaml")
    _, mate = launch.load(ROOT / "compose" / "teammate.yaml")
    assert [s.name for s in mate] == [s.name for s in match]
    differ = [(a.name, b.argv) for a, b in zip(match, mate) if a.argv != b.argv]
    assert differ == [("strategy-yellow-pink", [sys.executable, "examples/teammate/keeper.py", "--robot", "yellow-pink"])]
