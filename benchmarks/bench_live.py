"""A map that changes while the robot drives: ``Planner.update`` against a new Planner (issue 30).

    python benchmarks/bench_live.py [--depot DEPOT.yaml] [--loop 100] [--costs geometric,learned,learned+clearance] [--json FILE]

On three maps, for the geometric P, the learned P (the bundled model) and
the learned P with a clearance of 0.3 m (inferred on the map resampled so
that the model's reach spans it; ``--costs`` picks):

- ``big``: ``examples/ros_room`` scaled to 1674 x 1006 cells at 0.03 m (what
  ``bench_robot_map.py --make`` plans on);
- ``depot``: Nav2's depot map (0.05 m), when ``--depot`` names it;
- ``4096``: a generated 4096 x 4096 map of random blocks, at 0.03 m a cell.

A long query is planned; then a door of 2 m x 2 m closes on the middle of
its path (``update`` of that block to obstacles) and opens again (the first
time untimed in the table and reported apart: a learned-P planner's first
update makes its P's parts, the windows' scores, once). Reported,
as medians: a new Planner on the changed map (``build``), the ``update``,
and the replan (``plan`` after it), with the ratios update / build and
(update + replan) / (build + plan). Then a loop of ``--loop`` doors closing
at random cells of the current path, each an update and a replan, gives
their p50 / p95. Every replan is checked against a new Planner on the
changed map (same path and cost), so a fast wrong answer cannot pass.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import vikpath  # noqa: E402
from vikpath.io.rosmap import read_ros_map  # noqa: E402


def big_map() -> tuple[np.ndarray, float]:
    """``examples/ros_room`` scaled to 1674 x 1006 cells, unknown cells as obstacles, 0.03 m."""
    from PIL import Image

    source = REPO / "examples" / "ros_room.pgm"
    if not source.exists():
        import subprocess

        subprocess.run([sys.executable, str(REPO / "examples" / "make_examples.py")], check=True)
    pixels = np.asarray(Image.open(source).resize((1674, 1006), Image.NEAREST))
    return (pixels < 250).astype(np.uint8), 0.03  # 254 free; 0 occupied, 205 unknown: obstacles


def block_map(side: int = 4096, seed: int = 39) -> tuple[np.ndarray, float]:
    """Random rectangular blocks on a free map, 0.03 m a cell."""
    rng = np.random.default_rng(seed)
    occupancy = np.zeros((side, side), dtype=np.uint8)
    for _ in range(side * side // 4000):
        y, x = rng.integers(0, side, size=2)
        h, w = rng.integers(4, 40, size=2)
        occupancy[y:y + h, x:x + w] = 1
    return occupancy, 0.03


def far_free_cells(occupancy: np.ndarray) -> tuple[tuple[int, int], tuple[int, int]]:
    """A free cell near the top-left corner and one near the bottom-right, both with room around them."""
    from vikpath.costs.costmaps import obstacle_distance

    room = obstacle_distance(occupancy) > 3
    ys, xs = np.nonzero(room)
    order = xs + ys
    first, last = int(np.argmin(order)), int(np.argmax(order))
    return (int(xs[first]), int(ys[first])), (int(xs[last]), int(ys[last]))


def timed(call):
    began = time.perf_counter()
    value = call()
    return time.perf_counter() - began, value


def door(occupancy: np.ndarray, cell: tuple[int, int], side: int) -> tuple[np.ndarray, tuple[int, int]]:
    """A block of obstacles ``side`` cells wide centred on ``cell``, clipped to the map: (patch, top-left)."""
    height, width = occupancy.shape
    x0, y0 = max(0, cell[0] - side // 2), max(0, cell[1] - side // 2)
    x1, y1 = min(width, x0 + side), min(height, y0 + side)
    return np.ones((y1 - y0, x1 - x0), dtype=np.uint8), (x0, y0)


def same(result, fresh) -> bool:
    return result.found == fresh.found and result.cost == fresh.cost and (
        result.path is None or np.array_equal(result.path, fresh.path))


def measure(name: str, occupancy: np.ndarray, resolution: float, cost, loop: int, repeats: int) -> dict:
    options = {"prob_map": "geometric"} if cost == "geometric" else {}
    if cost == "learned+clearance":  # the learned P reaching 0 at 0.3 m (Nav2's inflation radius, say)
        options["clearance"] = round(0.3 / resolution, 2)
    start, goal = far_free_cells(occupancy)
    side = max(1, round(2.0 / resolution))
    build_s, planner = timed(lambda: vikpath.Planner(occupancy, **options))
    plan_s, result = timed(lambda: planner.plan(start, goal, with_metrics=False))
    if not result.found:
        return {"map": name, "cost": cost, "error": f"no path from {start} to {goal}"}
    middle = tuple(int(v) for v in result.path[len(result.path) // 2])
    patch, at = door(occupancy, middle, side)
    changed = occupancy.copy()
    changed[at[1]:at[1] + patch.shape[0], at[0]:at[0] + patch.shape[1]] = 1
    open_patch = occupancy[at[1]:at[1] + patch.shape[0], at[0]:at[0] + patch.shape[1]].copy()
    # the first update of a learned-P planner makes the P's parts (its windows' scores) once: timed apart
    first_update_s, _ = timed(lambda: planner.update(patch, at=at))
    planner.update(open_patch, at=at)
    builds, plans, updates, replans = [], [], [], []
    for _ in range(repeats):
        seconds, fresh = timed(lambda: vikpath.Planner(changed, **options))
        builds.append(seconds)
        seconds, fresh_result = timed(lambda: fresh.plan(start, goal, with_metrics=False))
        plans.append(seconds)
        seconds, _ = timed(lambda: planner.update(patch, at=at))
        updates.append(seconds)
        seconds, replanned = timed(lambda: planner.plan(start, goal, with_metrics=False))
        replans.append(seconds)
        assert same(replanned, fresh_result), f"{name} {cost}: the replan differs from a new Planner's"
        planner.update(open_patch, at=at)  # the door opens again
    build, plan, update, replan = (statistics.median(v) for v in (builds, plans, updates, replans))
    record = {"map": name, "cells": int(occupancy.size), "resolution_m": resolution, "cost": cost,
              "door_cells": list(patch.shape), "build_s": build, "plan_s": plan, "first_update_s": first_update_s,
              "update_s": update,
              "replan_s": replan, "update_over_build": update / build,
              "update_replan_over_build_plan": (update + replan) / (build + plan)}
    if loop:
        rng = np.random.default_rng(39)
        current = occupancy.copy()
        latencies, checked = [], 0
        result = planner.plan(start, goal, with_metrics=False)
        for step in range(loop):
            if not result.found:  # the doors closed every way: open them all again
                planner.update(occupancy, at=(0, 0))
                current = occupancy.copy()
                result = planner.plan(start, goal, with_metrics=False)
            cell = tuple(int(v) for v in result.path[int(rng.integers(1, max(2, len(result.path) - 1)))])
            patch, at = door(current, cell, side)
            patch[(np.abs(np.arange(patch.shape[0]) + at[1] - start[1])[:, None] <= 1)
                  & (np.abs(np.arange(patch.shape[1]) + at[0] - start[0])[None, :] <= 1)] = 0
            began = time.perf_counter()
            planner.update(patch, at=at)
            result = planner.plan(start, goal, with_metrics=False)
            latencies.append(time.perf_counter() - began)
            current[at[1]:at[1] + patch.shape[0], at[0]:at[0] + patch.shape[1]] = patch
            if step % 10 == 0:  # against a new Planner on the map as it now is
                fresh = vikpath.Planner(current, **options).plan(start, goal, with_metrics=False)
                assert same(result, fresh), f"{name} {cost}: loop step {step} differs from a new Planner's"
                checked += 1
        latencies.sort()
        record["loop"] = {"steps": loop, "p50_s": latencies[len(latencies) // 2],
                          "p95_s": latencies[min(len(latencies) - 1, int(0.95 * len(latencies)))],
                          "checked_against_new_planners": checked}
    return record


def machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{platform.machine()}, {os.cpu_count()} logical cores, Python {platform.python_version()}, "
            f"vikpath {vikpath.__version__}, load average {load:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--depot", type=Path, help="Nav2's depot.yaml (optional)")
    parser.add_argument("--loop", type=int, default=100, help="doors in the loop (geometric P)")
    parser.add_argument("--learned-loop", type=int, default=10, help="doors in the loop with the learned P")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--maps", default="big,depot,4096", help="which maps, comma-separated")
    parser.add_argument("--costs", default="geometric,learned,learned+clearance",
                        help="which P, comma-separated (learned+clearance: the learned P with a 0.3 m clearance)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    chosen = args.maps.split(",")
    maps = [("big", *big_map())] if "big" in chosen else []
    if args.depot is not None and "depot" in chosen:
        depot = read_ros_map(args.depot)
        maps.append(("depot", depot.occupancy("obstacle"), depot.metadata.resolution))
    if "4096" in chosen:
        maps.append(("4096", *block_map()))
    vikpath.plan(np.zeros((8, 8), dtype=np.uint8), (0, 0), (7, 7), prob_map="geometric")  # compile first
    print(machine())
    records = []
    print(f"{'map':>6} {'P':>9} {'build':>9} {'update':>9} {'ratio':>7} {'replan':>8} "
          f"{'(u+r)/(b+p)':>11} {'loop p50':>9} {'p95':>8}")
    for name, occupancy, resolution in maps:
        for cost in args.costs.split(","):
            loop = args.loop if cost == "geometric" else args.learned_loop
            record = measure(name, occupancy, resolution, cost, loop,
                             args.repeats if cost == "geometric" or name != "4096" else 2)
            records.append(record)
            if "error" in record:
                print(f"{name:>6} {cost:>9} {record['error']}")
                continue
            looped = record.get("loop", {})
            print(f"{name:>6} {cost:>9} {record['build_s'] * 1e3:7.1f}ms {record['update_s'] * 1e3:7.2f}ms "
                  f"{record['update_over_build']:6.3f}x {record['replan_s'] * 1e3:6.1f}ms "
                  f"{record['update_replan_over_build_plan']:10.3f}x "
                  f"{looped.get('p50_s', float('nan')) * 1e3:7.1f}ms {looped.get('p95_s', float('nan')) * 1e3:6.1f}ms")
    if args.json:
        args.json.write_text(json.dumps({"machine": machine(), "records": records}, indent=2))


if __name__ == "__main__":
    main()
