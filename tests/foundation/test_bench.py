"""Every benchmark still starts: `--help` runs its imports and argument parsing, nothing more.
(The benchmarks themselves are run by hand or `make bench`; their figures are not asserted.)"""
from __future__ import annotations

import subprocess

import pytest

from tests.conftest import PY, ROOT

BENCHES = sorted((ROOT / "bench").glob("*.py"))


@pytest.mark.parametrize("bench", BENCHES, ids=lambda p: p.name)
def test_benchmark_starts(bench):
    out = subprocess.run([PY, str(bench), "--help"], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert "usage:" in out.stdout
