"""``vikpath eval`` throughput: 1,000 queries on 64x64 maps through every
non-learned planner, on two worker processes.

    python benchmarks/bench_eval.py [--queries 1000] [--workers 2] [--json FILE]

The store (100 synthetic maps, 10 random free start-goal pairs each, seed 39)
is written to a temporary folder first and not timed. Timed: the whole
:func:`vikpath.evaluate.runner.run_evaluation` call as ``vikpath eval`` makes
it (reading the store, checking tasks, hashing the file, forking the workers,
the reference A* per query, every planner, the metrics), in a fresh process
with a warm numba cache. The target (issue 5) is under 5 s on two cores.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from vikpath.baselines.planners import NON_LEARNED_PLANNERS
from vikpath.data.synthetic import SYNTHETIC_KINDS, synthetic_map
from vikpath.io.store import write_map_store

TARGET_S = 5.0


def write_store(path: Path, n_queries: int, per_map: int = 10, side: int = 64, seed: int = 39) -> None:
    n_maps = -(-n_queries // per_map)
    rng = np.random.default_rng(seed)
    # the default kinds in turn, as `vikpath prepare synthetic` draws them
    maps = np.stack([synthetic_map(SYNTHETIC_KINDS[index % len(SYNTHETIC_KINDS)], side, side, rng=rng)
                     for index in range(n_maps)])
    tasks = []
    for index, occupancy in enumerate(maps):
        free = np.argwhere(occupancy == 0)
        for _ in range(per_map):
            a, b = free[rng.integers(len(free), size=2)]
            tasks.append((index, a[1], a[0], b[1], b[0]))
    write_map_store(path, {"test": {"maps": maps, "tasks": np.array(tasks[:n_queries])}})


def timed_run(store: Path, workers: int) -> dict:
    """One evaluation in a fresh interpreter, as a user's command would be."""
    code = (
        "import json, time, sys\n"
        "began = time.perf_counter()\n"
        "from vikpath.evaluate.runner import run_evaluation\n"
        "from vikpath.evaluate.aggregate import summarize\n"
        f"result = run_evaluation({str(store)!r}, planner_names={list(NON_LEARNED_PLANNERS)!r},\n"
        f"                        workers={workers}, progress=False)\n"
        "elapsed = time.perf_counter() - began\n"
        "print(json.dumps({'elapsed_s': elapsed, 'summary': summarize(result.rows)}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        store = Path(folder) / "bench.h5"
        write_store(store, args.queries)
        timed_run(store, args.workers)  # fills the numba cache if it is cold
        runs = [timed_run(store, args.workers) for _ in range(3)]
    best = min(runs, key=lambda run: run["elapsed_s"])
    report = {"queries": args.queries, "workers": args.workers, "planners": list(NON_LEARNED_PLANNERS),
              "elapsed_s_best_of_3": best["elapsed_s"],
              "elapsed_s_all": [run["elapsed_s"] for run in runs], "target_s": TARGET_S,
              "per_planner_mean_latency_ms": {k: v["search_latency_ms"] for k, v in best["summary"].items()},
              "per_planner_mean_expanded": {k: v["expanded"] for k, v in best["summary"].items()},
              "machine": platform.processor() or platform.machine(), "python": platform.python_version()}
    print(f"{args.queries} queries x {len(NON_LEARNED_PLANNERS)} planners, {args.workers} workers: "
          f"{best['elapsed_s']:.2f} s (best of 3; target < {TARGET_S:.0f} s)")
    for name, latency in report["per_planner_mean_latency_ms"].items():
        print(f"  {name:16s} {latency * 1e3:8.1f} us/query  {report['per_planner_mean_expanded'][name]:8.1f} expanded")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
