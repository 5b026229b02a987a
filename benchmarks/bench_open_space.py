"""The learned P against R(I) on whole maps: states expanded and search time (issue 21).

    python benchmarks/bench_open_space.py MAP_OR_FOLDER... [--queries 50] [--json FILE]

MovingAI ``.map`` files, ROS ``.yaml`` maps, images or ``.npy`` maps (a
folder: every such file in it). On each map, ``--queries`` seeded start-goal
pairs of free cells of its largest free region, planned twice with the same
Planner settings (the paper's, 4-connected, no metrics): on the learned P of
the bundled model and on R(I) (``prob_map="target"``), the target the model
learns. Reported per map and over all: mean states expanded and the summed
in-kernel search time, each as learned / R(I) (targets: <= 1.1 and <= 1.15);
the P of an obstacle-free map; the time to make the learned P.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.ndimage import label

import vikpath
from vikpath.io.maps import load_map

SUFFIXES = (".map", ".yaml", ".yml", ".png", ".pgm", ".npy")


def map_files(arguments: list[str]) -> list[Path]:
    found = []
    for argument in arguments:
        path = Path(argument)
        if path.is_dir():
            found += sorted(p for p in path.rglob("*") if p.suffix.lower() in SUFFIXES and p.suffix != ".pgm"
                            or (p.suffix == ".pgm" and not p.with_suffix(".yaml").exists()))
        else:
            found.append(path)
    return found


def queries(occupancy: np.ndarray, count: int, seed: int = 39) -> tuple[np.ndarray, np.ndarray]:
    """``count`` (start, goal) pairs of (x, y) in the largest free region."""
    regions, n = label(occupancy == 0)
    sizes = np.bincount(regions.ravel())[1:]
    rows, cols = np.nonzero(regions == 1 + int(np.argmax(sizes)))
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(rows), size=(count, 2))
    points = np.stack([cols[picks], rows[picks]], axis=-1)
    return points[:, 0], points[:, 1]


def measure(occupancy: np.ndarray, starts, goals, prob_map) -> tuple[float, float, float]:
    """Mean expanded, summed search ms, and the seconds to make the Planner (P)."""
    began = time.perf_counter()
    planner = vikpath.Planner(occupancy, prob_map=prob_map)
    made = time.perf_counter() - began
    planner.plan_many(starts[:2], goals[:2], with_metrics=False, workers=1)  # warm
    results = planner.plan_many(starts, goals, with_metrics=False, workers=1)
    return (float(np.mean([r.expanded for r in results])), float(sum(r.latency_ms for r in results)), made)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("maps", nargs="+")
    parser.add_argument("--queries", type=int, default=50)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    empty = vikpath.Planner(np.zeros((64, 64), dtype=np.uint8)).prob_map.max()
    print(f"obstacle-free 64x64 map: learned P max {empty}")
    rows = []
    for path in map_files(args.maps):
        occupancy = load_map(str(path))
        starts, goals = queries(occupancy, args.queries)
        learned = measure(occupancy, starts, goals, None)
        target = measure(occupancy, starts, goals, "target")
        row = {"map": str(path.name), "shape": list(occupancy.shape), "expanded_learned": learned[0],
               "expanded_target": target[0], "search_ms_learned": learned[1], "search_ms_target": target[1],
               "learned_p_seconds": learned[2]}
        rows.append(row)
        print(f"{path.name} {occupancy.shape[1]}x{occupancy.shape[0]}: expanded {learned[0]:.0f} vs {target[0]:.0f} "
              f"({learned[0] / target[0]:.3f}x), search {learned[1]:.1f} vs {target[1]:.1f} ms "
              f"({learned[1] / target[1]:.3f}x), learned P {learned[2]:.2f} s", flush=True)
    expanded = sum(r["expanded_learned"] for r in rows) / sum(r["expanded_target"] for r in rows)
    search = sum(r["search_ms_learned"] for r in rows) / sum(r["search_ms_target"] for r in rows)
    print(f"all {len(rows)} maps: expanded {expanded:.3f}x, search time {search:.3f}x (learned P / R(I))")
    if args.json:
        args.json.write_text(json.dumps({"maps": rows, "expanded_ratio": expanded, "search_ratio": search,
                                         "empty_map_p_max": float(empty)}, indent=2) + "\n")


if __name__ == "__main__":
    main()
