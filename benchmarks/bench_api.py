"""The public API against pyastar2d, and plan_many against a loop (issue 12).

    pip install -e '.[bench]'
    python benchmarks/bench_api.py [--maps 200] [--batch 1000] [--json FILE]

Part 1, one call on a fresh map: the maps and queries of
``bench_planner.py`` (64×64 synthetic maps of every kind, one far-apart
query each, P the geometric map given as an array, 4-connected). Each call
is timed as the best of 3 (the calls take turns going first on a map: a
search repeated on the same map runs faster, its branches learnt), and the
median over the maps is reported with its
ratio to ``pyastar2d.astar_path`` on the same cost (``1 + w_o·P``, which it
allocates for per call; its weight array is made outside the timer), all in
the same run:

- ``vikpath.plan(occ, s, g, prob_map=P, with_metrics=False)``, full
  (w_s = 0.2) and plain (w_s = 0): everything from the raw map;
- ``vikpath.plan(occ, s, g, prob_map=P)``, full, with the metrics;
- ``Planner(occ, prob_map=P)`` built outside the timer, ``.plan(s, g)``
  with the metrics;
- the search kernel alone (``search(grid, ...)``, grid made outside), for
  scale.

Part 2, throughput: ``--batch`` fresh 64×64 queries (a map each) through a
one-thread loop of ``vikpath.plan`` and through ``vikpath.plan_many`` on the
stack (default workers, and ``workers=1``), metrics on, same run, best of
``--passes`` passes (5: the machine's speed drifts within a run).

Part 3, the hardware's bound on part 2: the search kernel alone in a
compiled loop over the same queries (no Python between them), on one
thread and on two threads at once (each doing the one thread's work),
best of ``--passes``: how much faster the second core makes the bare
search right now, the most a thread pool can gain.

Part 4, small batches: ``Planner.plan_many`` on one prepared 64×64 map
(the first of part 2's) with 10, 50 and 200 queries between random free
cells (seed 39), default workers against ``workers=1``, best of ``--passes`` rounds of repeated calls: where
handing chunks to threads costs more than it saves, two workers must not
be slower than one.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_planner import make_problems  # noqa: E402
from numba import njit  # noqa: E402

import vikpath  # noqa: E402
from vikpath.planning.planner import Planner  # noqa: E402
from vikpath.search.astar import _search_kernel, search, search_states  # noqa: E402
from vikpath.search.grid import STEP_LENGTHS, TURN_ANGLE, prepare_grid  # noqa: E402
from vikpath.search.workspace import SearchWorkspace  # noqa: E402

W_O = 0.5
W_S = 0.2
# issue 27's targets (benchmarks/guard.py fails beyond 1.5x each)
TARGETS = {"plan full, no metrics": 0.9, "plan plain, no metrics": 0.6,
           "plan full, metrics": 1.3, "Planner.plan full, metrics": 0.9}


def best_of(call, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        began = time.perf_counter_ns()
        call()
        times.append((time.perf_counter_ns() - began) / 1e3)
    return min(times)


def one_call(problems) -> dict[str, float]:
    import pyastar2d

    times: dict[str, list[float]] = {}
    for occupancy, prob_map, start, goal in problems:
        weights = np.where(occupancy == 1, np.inf, 1.0 + W_O * prob_map).astype(np.float32)
        (sx, sy), (gx, gy) = start, goal
        planner = Planner(occupancy, prob_map=prob_map, w_o=W_O, w_s=W_S)
        grid = prepare_grid(occupancy, W_O * prob_map)
        calls = {
            "pyastar2d": lambda: pyastar2d.astar_path(weights, (sy, sx), (gy, gx), allow_diagonal=False),
            "plan full, no metrics": lambda: vikpath.plan(occupancy, start, goal, prob_map=prob_map,
                                                          w_o=W_O, w_s=W_S, with_metrics=False),
            "plan plain, no metrics": lambda: vikpath.plan(occupancy, start, goal, prob_map=prob_map,
                                                           w_o=W_O, w_s=0.0, with_metrics=False),
            "plan full, metrics": lambda: vikpath.plan(occupancy, start, goal, prob_map=prob_map,
                                                       w_o=W_O, w_s=W_S),
            "Planner.plan full, metrics": lambda: planner.plan(start, goal),
            "search kernel full": lambda: search(grid, start, goal, w_s=W_S),
            "search kernel plain": lambda: search(grid, start, goal, w_s=0.0),
        }
        # The same search run again runs faster (the branch predictor learns it), so
        # the calls take turns going first: map k starts with the k-th call.
        names = list(calls)
        shift = len(times.get("pyastar2d", [])) % len(names)
        for name in names[shift:] + names[:shift]:
            times.setdefault(name, []).append(best_of(calls[name]))
    return {name: statistics.median(values) for name, values in times.items()}


def throughput(problems, passes: int) -> dict[str, float]:
    maps = np.stack([p[0] for p in problems])
    probs = np.stack([p[1] for p in problems])
    starts = np.array([p[2] for p in problems])
    goals = np.array([p[3] for p in problems])
    # warm-up: the pool's threads, their workspaces and first calls (64 queries: a batch of
    # a few would run in the calling thread)
    vikpath.plan_many(maps[:64], starts[:64], goals[:64], prob_map=probs[:64])
    best = {"loop of plan": np.inf, "plan_many": np.inf, "plan_many workers=1": np.inf}
    for _ in range(passes):
        began = time.perf_counter()
        for i in range(len(problems)):
            vikpath.plan(maps[i], problems[i][2], problems[i][3], prob_map=probs[i])
        best["loop of plan"] = min(best["loop of plan"], time.perf_counter() - began)
        began = time.perf_counter()
        vikpath.plan_many(maps, starts, goals, prob_map=probs)
        best["plan_many"] = min(best["plan_many"], time.perf_counter() - began)
        began = time.perf_counter()
        vikpath.plan_many(maps, starts, goals, prob_map=probs, workers=1)
        best["plan_many workers=1"] = min(best["plan_many workers=1"], time.perf_counter() - began)
    return {name: len(problems) / seconds for name, seconds in best.items()}


@njit(nogil=True)
def _search_loop(passables, costs, starts, goals, row_stride, offsets, move_rows, move_cols, corner_b,
                 turn_bound, step_length, g, parent, stamp, heap_items, heap_keys, heap_position):
    """The full search (w_s = 0.2) of every query, one after another: the bare kernel."""
    expanded = 0
    for i in range(starts.shape[0]):
        goal_state, count = _search_kernel(
            passables[i], costs[i], row_stride, offsets, move_rows, move_cols, move_cols, corner_b, step_length,
            TURN_ANGLE, turn_bound, starts[i], goals[i], 1.0, W_S, W_S, True, True, g, parent, stamp, i + 1,
            heap_items, heap_keys, heap_position)
        expanded += count
    return expanded


def kernel_scaling(problems, passes: int) -> float:
    """Two threads' throughput of the bare search over one thread's (part 3)."""
    grids = [prepare_grid(occupancy, W_O * prob_map) for occupancy, prob_map, _, _ in problems]
    passables = np.stack([grid.passable for grid in grids])
    costs = np.stack([grid.enter_cost for grid in grids])
    starts = np.array([grid.cell(p[2]) for grid, p in zip(grids, problems)])
    goals = np.array([grid.cell(p[3]) for grid, p in zip(grids, problems)])
    tables = (grids[0].row_stride, grids[0].offsets, grids[0].move_rows, grids[0].move_cols, grids[0].corner_b, grids[0].turn_bound)

    def one_thread() -> None:
        ws = SearchWorkspace()
        ws.begin(search_states(passables.shape[1], 4, True))
        ws.stamp.fill(0)  # the loop numbers its queries' generations 1, 2, ...
        _search_loop(passables, costs, starts, goals, *tables, STEP_LENGTHS[4], ws.g, ws.parent_move, ws.stamp,
                     ws.heap_items, ws.heap_keys, ws.heap_position)

    one_thread()
    return two_thread_scaling(one_thread, passes)


def two_thread_scaling(work, passes: int) -> float:
    """Two threads each calling ``work()`` at once over one thread calling it
    (their throughput over its), best of ``passes``: 2 where a second core
    is free and ``work`` holds no lock."""
    best_one = best_two = np.inf
    for _ in range(passes):
        began = time.perf_counter()
        work()
        best_one = min(best_one, time.perf_counter() - began)
        threads = [threading.Thread(target=work) for _ in range(2)]
        began = time.perf_counter()
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        best_two = min(best_two, time.perf_counter() - began)
    return 2 * best_one / best_two


def small_batches(occupancy, prob_map, passes: int) -> dict[int, float]:
    """Part 4: ``Planner.plan_many`` with default workers over ``workers=1``,
    time per call, for a few batch sizes."""
    planner = Planner(occupancy, prob_map=prob_map)
    free = np.argwhere(occupancy == 0)[:, ::-1]
    rng = np.random.default_rng(39)
    speedups = {}
    for n in (10, 50, 200):
        starts, goals = free[rng.choice(len(free), n)], free[rng.choice(len(free), n)]
        calls = max(5, 2000 // n)
        best = {}
        for _ in range(passes):
            for workers in (None, 1):
                began = time.perf_counter()
                for _ in range(calls):
                    planner.plan_many(starts, goals, workers=workers)
                best[workers] = min(best.get(workers, np.inf), (time.perf_counter() - began) / calls)
        speedups[n] = best[1] / best[None]
    return speedups


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--maps", type=int, default=200, help="maps for the one-call timings")
    parser.add_argument("--batch", type=int, default=1000, help="queries for the throughput")
    parser.add_argument("--passes", type=int, default=5, help="passes of the throughput part (best kept)")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args()

    warm = make_problems(16, 1)[0]
    for w_s in (0.0, W_S):
        vikpath.plan(warm[0], warm[2], warm[3], prob_map=warm[1], w_s=w_s)
    report = {"cpus": os.cpu_count(), "load_average": os.getloadavg()}
    medians = one_call(make_problems(64, args.maps))
    reference = medians["pyastar2d"]
    print(f"one call, {args.maps} fresh 64x64 maps, P given, 4-connected, best of 3, median "
          f"(load average {report['load_average'][0]:.1f} on {report['cpus']} CPUs)")
    print(f"{'call':>28} {'median us':>10} {'vs pyastar2d':>13} {'target':>8}")
    for name, value in medians.items():
        target = TARGETS.get(name)
        verdict = "" if target is None else f"<= {target:.1f}x " + ("met" if value / reference <= target else "MISSED")
        print(f"{name:>28} {value:>10.1f} {value / reference:>12.2f}x {verdict:>8}")
    report["one_call_median_us"] = medians
    report["one_call_ratio"] = {name: value / reference for name, value in medians.items()}

    batch = make_problems(64, args.batch, seed=1012)  # parts 2 and 3 share the queries
    rates = throughput(batch, args.passes)
    print(f"\nthroughput, {args.batch} fresh 64x64 queries with metrics, best of {args.passes} passes")
    for name, rate in rates.items():
        print(f"{name:>28} {rate:>10.0f} queries/s {rate / rates['loop of plan']:>6.2f}x the loop")
    ratio = rates["plan_many"] / rates["loop of plan"]
    print(f"plan_many / loop: {ratio:.2f}x (target >= 1.8x: {'met' if ratio >= 1.8 else 'MISSED'})")
    report["throughput_queries_per_s"] = rates
    scaling = kernel_scaling(batch, args.passes)
    print(f"the bare search kernel on two threads: {scaling:.2f}x one thread's throughput "
          f"(best of {args.passes}; the most a thread pool can gain here now)")
    report["bare_kernel_two_thread_scaling"] = scaling
    speedups = small_batches(batch[0][0], batch[0][1], args.passes)
    print("Planner.plan_many, small batches on one map, default workers over workers=1: "
          + ", ".join(f"{n} queries {x:.2f}x" for n, x in speedups.items()))
    report["small_batch_speedup"] = speedups
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
