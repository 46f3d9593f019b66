"""A fresh machine: the build's tools really produce binaries, and the repo reads nothing outside
the clone (issue #11 item 1: the fuzzer did not link on a fresh Debian 12, the tests read
../shared/data)."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

from tests.conftest import DATA, ROOT
from venus.pitch import BUNDLED

TOOLCHECK = ROOT / "scripts" / "toolcheck.sh"


def run_toolcheck(env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(TOOLCHECK)], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, **(env or {})))


def test_every_build_tool_produces_a_binary_here():
    out = run_toolcheck()
    assert out.returncode == 0, out.stderr


def test_a_clang_without_its_sanitizer_runtimes_is_named_with_the_package_to_install(tmp_path):
    """What a fresh Debian 12 had: clang installed, libclang-rt-14-dev not. A clang++ whose
    resource folder is empty stands for it (the same compiler, its runtimes absent)."""
    real = shutil.which("clang++")
    major = subprocess.run([real, "-dumpversion"], capture_output=True, text=True).stdout.split(".")[0]
    (tmp_path / "empty").mkdir()
    wrapper = tmp_path / "clang++"
    wrapper.write_text(f'#!/bin/sh\nexec {real} -resource-dir={tmp_path / "empty"} "$@"\n')
    wrapper.chmod(0o755)
    out = run_toolcheck({"FUZZ_CXX": str(wrapper)})
    assert out.returncode == 1
    lines = out.stderr.strip().splitlines()
    assert any("cannot link a fuzzer" in l and "libclang_rt.fuzzer" in l and l.endswith(f"install libclang-rt-{major}-dev")
               for l in lines), out.stderr
    assert lines[-1] == f"toolcheck: as root: apt-get install --no-install-recommends libclang-rt-{major}-dev"


def test_a_missing_compiler_is_named():
    out = run_toolcheck({"HOST_CXX": "no-such-g++"})
    assert out.returncode == 1 and "toolcheck: no-such-g++ not found: install g++" in out.stderr


def test_the_apt_list_holds_every_package_the_check_can_ask_for():
    listed = {l.strip() for l in (ROOT / "scripts" / "apt-packages.txt").read_text().splitlines()
              if l.strip() and not l.startswith("#")}
    asked = set(re.findall(r'(?<!# )fail "[^"]*" ([a-z0-9 .+-]+)$', TOOLCHECK.read_text(), re.M))
    asked = {p for group in asked for p in group.split()} - {"$rt"}
    assert asked <= listed | {"g++"}, asked - listed  # g++ is one of the compilers the README assumes
    assert "libclang-rt-dev" in listed  # the runtimes of Debian's default clang


def test_the_sample_data_is_in_the_repo_and_the_bundled_calibration_is_the_original():
    assert {p.name for p in DATA.glob("pitch[01].png")} == {"pitch0.png", "pitch1.png"}
    for p in BUNDLED.glob("*.txt"):
        assert p.read_bytes() == (DATA / p.name).read_bytes(), p.name


def test_no_file_of_the_repo_reads_outside_the_clone():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    outside = re.compile(r"\.\./shared|/work/|parents?\[\d+\]\s*/\s*['\"]shared['\"]|parent\s*/\s*['\"]shared['\"]")
    this = Path(__file__).resolve().relative_to(ROOT).as_posix()  # it names the patterns
    code = [f for f in files if f != this and re.search(r"(\.(py|sh|json5?|ya?ml|c|cpp|h|txt|toml|cmake)|Makefile|/run)$", f)]
    hits = [f"{f}:{n}" for f in code if (ROOT / f).exists()
            for n, line in enumerate((ROOT / f).read_text(errors="replace").splitlines(), 1) if outside.search(line)]
    assert code and not hits, hits
