"""The first run's word on stderr: one line while numba compiles, none once cached."""

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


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


CHILD = r"""
import json
from numba.core import event

compiles = []


class Count(event.Listener):
    def on_start(self, ev):
        compiles.append(ev.data.get("dispatcher"))

    def on_end(self, ev):
        pass


event.register("numba:compile", Count())
from vikpath.commands.startup import _cache_missing
from vikpath.search.astar import search_query
from vikpath.search.query import plan_query

missing = [_cache_missing(search_query), _cache_missing(plan_query)]
import numpy as np
import vikpath

vikpath.plan(np.zeros((4, 4), np.uint8), (0, 0), (3, 3), prob_map="geometric")
print(json.dumps({"missing": missing, "compiles": len(compiles)}))
"""


def test_the_cache_check_sees_what_numba_will_compile(tmp_path):
    """In a fresh numba cache the planner's kernels are missing and a plan
    compiles them; in the same cache a second process finds them and
    compiles nothing (numba's own compile events, counted)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    runs = [json.loads(subprocess.run([sys.executable, "-c", CHILD], cwd=REPO, env=env, capture_output=True,
                                      text=True, timeout=600, check=True).stdout) for _ in range(2)]
    assert runs[0]["missing"] == [True, True] and runs[0]["compiles"] > 0
    assert runs[1]["missing"] == [False, False] and runs[1]["compiles"] == 0
