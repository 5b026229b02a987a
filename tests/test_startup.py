"""The first run's word on stderr: one line while numba compiles, none once cached."""

import json
import os
import subprocess
import sys
from pathlib import Path

from vikpath.commands import startup

REPO = Path(__file__).resolve().parents[1]


def _plan(cache_dir):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    return subprocess.run([sys.executable, "-m", "vikpath.cli", "plan", "examples/gaps_64.png", "--start", "1,1",
                           "--goal", "60,60", "--cost", "geometric"], cwd=REPO,
                          env=env, capture_output=True, text=True, timeout=600)


def test_a_cold_cache_gets_one_line_and_a_warm_one_none(tmp_path):
    cold = _plan(tmp_path / "numba")
    assert cold.returncode == 0, cold.stderr
    lines = cold.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("vikpath: first run: compiling the planner for this machine")
    warm = _plan(tmp_path / "numba")
    assert warm.returncode == 0 and warm.stderr == ""
    assert json.loads(warm.stdout)["path"] == json.loads(cold.stdout)["path"]


def test_missing_index_is_seen(tmp_path):
    class Dispatcher:  # a numba dispatcher's cache, as startup reads it
        class _cache:
            class _cache_file:
                _index_path = str(tmp_path / "kernel.nbi")

    assert startup._cache_missing(Dispatcher)
    (tmp_path / "kernel.nbi").write_bytes(b"")
    assert not startup._cache_missing(Dispatcher)
    assert startup._cache_missing(object())  # no cache at all: it will compile
