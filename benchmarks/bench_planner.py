"""Planner speed against pyastar2d (C++), python-tcod (C) and scikit-image's MCP (Cython).

    pip install -e '.[bench]'
    python benchmarks/bench_planner.py [--json FILE] [--quick]

Every planner gets the same maps (synthetic, one connected free region), the
same start–goal pairs and the same cost: entering a cell costs
``1 + w_o·P`` with P the geometric obstacle map and w_o = 0.5, 4-connected.
Per map, each planner does its once-per-map set-up outside the timer
(vikpath: the padded grid; tcod: its AStar object; MCP: its object); the
timer covers one query: the call that returns the path. pyastar2d has no
per-map object, so its time includes its own per-query allocation.

Reported: median µs per query over all queries of a size, each query timed as
the best of 3 runs, and the ratio of each planner to pyastar2d; and beside
it the median of each query's *first* run. The two differ by 2-3x for
vikpath (1.3-1.5x for pyastar2d): a repeated query runs faster as the CPU's
branch predictor learns its branches, and the search's branches (heap
order, which neighbour improves) depend on the map. The first run is what a
batch of fresh queries sees; the best of 3 is the protocol the targets in
RESULTS.md are stated for. vikpath runs
in two modes: ``plain`` (cell state, w_s = 0: a weighted A* over cells, the
same problem the peers solve) and ``full`` (the paper's (predecessor, cell)
state with w_s = 0.2, a harder problem than the peers'). It also times the
whole ``vikpath plan`` process on an example map, warm numba cache, with the
geometric P (no torch) and with the bundled model's P.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from vikpath.costs.costmaps import geometric_prob_map
from vikpath.data.synthetic import SYNTHETIC_KINDS, synthetic_map
from vikpath.search.astar import search
from vikpath.search.grid import prepare_grid

REPO = Path(__file__).resolve().parents[1]
W_O = 0.5
W_S = 0.2
SIZES = {64: 200, 256: 20, 1024: 3}  # map side: number of maps (one query each)
REPEATS = 3


def make_problems(side: int, n_maps: int, seed: int = 39):
    """Maps with far-apart start and goal cells in their (single) free region."""
    rng = np.random.default_rng(seed + side)
    problems = []
    for index in range(n_maps):
        occupancy = synthetic_map(SYNTHETIC_KINDS[index % len(SYNTHETIC_KINDS)], side, side, rng=rng)
        free = np.argwhere(occupancy == 0)  # (row, col)
        a = free[rng.integers(len(free))]
        distances = np.abs(free - a).sum(axis=1)
        b = free[rng.choice(np.flatnonzero(distances >= np.percentile(distances, 75)))]
        problems.append((occupancy, geometric_prob_map(occupancy),
                         (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))))
    return problems


def first_and_best(call) -> tuple[float, float, object]:
    """(µs of the first run, µs of the best of ``REPEATS`` runs, the answer)."""
    times, value = [], None
    for _ in range(REPEATS):
        began = time.perf_counter_ns()
        value = call()
        times.append((time.perf_counter_ns() - began) / 1e3)
    return times[0], min(times), value


def time_planners(problems) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Per planner, the best-of-3 and the first-run µs of every query."""
    import pyastar2d
    import tcod.path
    from skimage.graph import MCP

    names = ("vikpath plain", "vikpath full", "pyastar2d", "tcod", "skimage MCP")
    times: dict[str, list[float]] = {name: [] for name in names}
    first_times: dict[str, list[float]] = {name: [] for name in names}
    for occupancy, prob_map, start, goal in problems:
        entry_cost = 1.0 + W_O * prob_map
        grid = prepare_grid(occupancy, W_O * prob_map, connectivity=4)
        weights = np.where(occupancy == 1, np.inf, entry_cost).astype(np.float32)
        tcod_cost = np.where(occupancy == 1, 0, entry_cost).astype(np.float32)
        astar = tcod.path.AStar(tcod_cost, diagonal=0)
        mcp = MCP(np.where(occupancy == 1, -1, entry_cost), fully_connected=False)
        (sx, sy), (gx, gy) = start, goal

        def run_mcp():
            mcp.find_costs([(sy, sx)], [(gy, gx)])
            return mcp.traceback((gy, gx))

        runs = {
            "vikpath plain": lambda: search(grid, start, goal, w_h=1.0, w_s=0.0),
            "vikpath full": lambda: search(grid, start, goal, w_h=1.0, w_s=W_S),
            "pyastar2d": lambda: pyastar2d.astar_path(weights, (sy, sx), (gy, gx), allow_diagonal=False),
            "tcod": lambda: astar.get_path(sy, sx, gy, gx),
            "skimage MCP": run_mcp,
        }
        for name, call in runs.items():
            first, best, answer = first_and_best(call)
            path = answer.path if hasattr(answer, "path") else answer
            if path is None or len(path) == 0:
                raise RuntimeError(f"{name} found no path on a connected map")
            times[name].append(best)
            first_times[name].append(first)
    return times, first_times


def _median_wall(command: list[str], runs: int) -> float:
    walls = []
    for _ in range(runs):
        began = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True)
        walls.append(time.perf_counter() - began)
    return statistics.median(walls)


def _imports_torch(arguments: list[str]) -> bool:
    code = ("import sys, runpy\n"
            f"sys.argv = {['vikpath', *arguments]!r}\n"
            "try:\n    runpy.run_module('vikpath.cli', run_name='__main__')\n"
            "except SystemExit:\n    pass\n"
            "print('torch' in sys.modules, file=sys.stderr)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    return result.stderr.strip().splitlines()[-1] == "True"


def time_whole_process(runs: int = 7) -> dict:
    """Median wall time of ``vikpath plan`` on an example map (warm numba
    cache), with the geometric P and with the bundled model's P."""
    arguments = ["plan", str(REPO / "examples" / "forest_64.png"), "--start", "2,2", "--goal", "61,61"]
    report = {"python_alone_s": _median_wall([sys.executable, "-c", "pass"], runs),
              "import_numba_s": _median_wall([sys.executable, "-c", "import numba"], runs)}
    for cost in ("geometric", "model"):
        command = [sys.executable, "-m", "vikpath.cli", *arguments, "--cost", cost]
        subprocess.run(command, check=True, capture_output=True)  # warm the caches
        report[cost] = {"command": " ".join(["vikpath", *arguments, "--cost", cost]),
                        "median_s": _median_wall(command, runs),
                        "torch_imported": _imports_torch([*arguments, "--cost", cost])}
    return report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument("--quick", action="store_true", help="fewer maps (a smoke run)")
    args = parser.parse_args()

    sizes = {side: max(1, n // 10) for side, n in SIZES.items()} if args.quick else SIZES
    # Compile the kernels before timing anything.
    warm = make_problems(16, 1)[0]
    search(prepare_grid(warm[0], warm[1]), warm[2], warm[3], w_s=W_S)
    search(prepare_grid(warm[0], warm[1]), warm[2], warm[3], w_s=0.0)

    report = {"machine": {"python": platform.python_version(), "cpu": platform.processor() or platform.machine()},
              "cost": f"1 + {W_O}*P (geometric P), 4-connected", "sizes": {}}
    print(f"{'map':>10} {'planner':>14} {'median us':>11} {'vs pyastar2d':>13} {'first run us':>13} {'vs pyastar2d':>13}")
    for side, n_maps in sizes.items():
        times, first_times = time_planners(make_problems(side, n_maps))
        reference = statistics.median(times["pyastar2d"])
        first_reference = statistics.median(first_times["pyastar2d"])
        rows = {}
        for name, values in times.items():
            median = statistics.median(values)
            first = statistics.median(first_times[name])
            rows[name] = {"median_us": median, "ratio_to_pyastar2d": median / reference,
                          "first_run_median_us": first, "first_run_ratio_to_pyastar2d": first / first_reference,
                          "queries": len(values)}
            print(f"{side:>4}x{side:<5} {name:>14} {median:>11.1f} {median / reference:>12.2f}x "
                  f"{first:>13.1f} {first / first_reference:>12.2f}x")
        report["sizes"][f"{side}x{side}"] = rows
    process = time_whole_process()
    report["whole_process"] = process
    print(f"\npython alone {process['python_alone_s']:.3f} s, python + import numba "
          f"{process['import_numba_s']:.3f} s")
    for cost in ("geometric", "model"):
        print(f"whole process `{process[cost]['command']}`: {process[cost]['median_s']:.3f} s median "
              f"(torch imported: {process[cost]['torch_imported']})")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
