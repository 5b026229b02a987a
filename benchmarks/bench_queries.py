"""Query streams: the whole ``vikpath plan MAP --queries FILE`` process on 10,000 queries.

    python benchmarks/bench_queries.py [--queries 10000] [--runs 3] [--map examples/forest_64.png]
                                       [--synthetic forest] [--json FILE]

One 64x64 map (``examples/forest_64.png``, or with ``--synthetic KIND`` a map
from vikpath's synthetic generator, seed 39) and ``--queries`` start-goal
pairs of free cells drawn at random with seed 39, written to a query file.
Each case times the whole process, ``python -m vikpath.cli plan MAP
--queries FILE [--cost geometric]`` with stdout to a file, ``--runs`` times
after one warm-up run (numba's cache warm), and reports the best and the
median wall time and the queries per second of the median. The same
command on an empty query file gives the fixed cost (start-up, map, P), and
the rest divided by the number of queries is the cost of one query.
Target: 10,000 queries with ``--cost geometric`` in at most 3 s. The
learned P (the default, the bundled model) is timed alike, for comparison.
``python -c pass`` is timed too: how fast the machine is right now, and the
machine is named (processor, logical cores, system, Python, load average):
the README's figure is this script's ``--runs 3`` median of the geometric
case and its fixed cost.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SEED = 39
TARGET_S = 3.0
TARGET_QUERIES = 10_000
#: as a user's shell has it: stdout to a file block-buffered (the stream flushes each answer)
ENV = {key: value for key, value in os.environ.items() if key != "PYTHONUNBUFFERED"}


def write_map(folder: Path, map_path: Path | None, kind: str | None) -> tuple[Path, np.ndarray]:
    """The map file to plan on and its occupancy."""
    from vikpath.io.maps import load_map

    if kind is not None:
        from vikpath.data.synthetic import synthetic_map

        occupancy = synthetic_map(kind, 64, 64, rng=np.random.default_rng(SEED))
        path = folder / f"{kind}_64.npy"
        np.save(path, occupancy)
        return path, occupancy
    return map_path, load_map(str(map_path))


def write_queries(path: Path, occupancy: np.ndarray, count: int) -> None:
    """``count`` lines ``sx,sy,gx,gy`` of free cells drawn with seed 39."""
    rng = np.random.default_rng(SEED)
    free = np.argwhere(occupancy == 0)  # (row, col)
    pairs = free[rng.integers(len(free), size=(count, 2))]
    path.write_text("".join(f"{s[1]},{s[0]},{g[1]},{g[0]}\n" for s, g in pairs))


def time_command(command: list[str], runs: int, out: Path) -> list[float]:
    """Wall seconds of ``runs`` runs after a warm-up; exit status 0 or 1 expected."""
    walls = []
    for index in range(runs + 1):
        with out.open("wb") as sink:
            began = time.perf_counter()
            completed = subprocess.run(command, stdout=sink, stderr=subprocess.PIPE, env=ENV)
            wall = time.perf_counter() - began
        if completed.returncode not in (0, 1):
            raise RuntimeError(f"{' '.join(command)} exited {completed.returncode}: "
                               f"{completed.stderr.decode().strip()}")
        if index:  # the first run warms the caches
            walls.append(wall)
    return walls


def machine() -> str:
    """The machine, in words, and how busy it is (the 1-minute load average, where the system has one)."""
    load = f", load average {os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else ""
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical cores, "
            f"{platform.system()} {platform.release()}, Python {platform.python_version()}{load}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--queries", type=int, default=TARGET_QUERIES, help="queries in the stream")
    parser.add_argument("--runs", type=int, default=3, help="timed runs per case (after one warm-up)")
    parser.add_argument("--map", type=Path, default=REPO / "examples" / "forest_64.png",
                        help="the map (64x64 for the target)")
    parser.add_argument("--synthetic", metavar="KIND", help="plan on a synthetic 64x64 map of this kind instead")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        map_path, occupancy = write_map(folder, args.map, args.synthetic)
        queries, empty, out = folder / "queries.txt", folder / "empty.txt", folder / "answers.jsonl"
        write_queries(queries, occupancy, args.queries)
        empty.write_text("")
        python_alone = statistics.median(time_command([sys.executable, "-c", "pass"], args.runs, out))
        print(f"map {map_path} ({occupancy.shape[1]}x{occupancy.shape[0]}), {args.queries:,} queries "
              f"(seed {SEED}), {args.runs} runs a case; python -c pass {python_alone:.3f} s")
        print(f"machine: {machine()}")
        report = {"map": str(map_path), "queries": args.queries, "runs": args.runs, "machine": machine(),
                  "python_alone_s": python_alone, "target_s": TARGET_S, "cases": {}}
        for label, cost in (("geometric P", ["--cost", "geometric"]), ("learned P (bundled model)", [])):
            base = [sys.executable, "-m", "vikpath.cli", "plan", str(map_path), "--queries"]
            walls = time_command([*base, str(queries), *cost], args.runs, out)
            lines = out.read_text().splitlines()
            if len(lines) != args.queries or any('"error"' in line[:40] for line in lines):
                raise RuntimeError(f"expected {args.queries} answers without errors, got {len(lines)}")
            found = sum('"found": true' in line[:40] for line in lines)
            fixed = statistics.median(time_command([*base, str(empty), *cost], args.runs, out))
            best, median = min(walls), statistics.median(walls)
            per_query_us = (median - fixed) / max(args.queries, 1) * 1e6
            case = {"command": " ".join(["vikpath", "plan", str(map_path), "--queries", "FILE", *cost]),
                    "walls_s": walls, "best_s": best, "median_s": median, "queries_per_s": args.queries / median,
                    "fixed_s": fixed, "per_query_us": per_query_us, "found": found}
            report["cases"][label] = case
            print(f"{label:27s} best {best:.2f} s, median {median:.2f} s "
                  f"({args.queries / median:,.0f} queries/s); fixed cost {fixed:.2f} s, "
                  f"{per_query_us:.0f} µs a query; {found:,} of {args.queries:,} found")
        geometric = report["cases"]["geometric P"]["median_s"]
        scaled = "" if args.queries == TARGET_QUERIES else " (scaled: fewer queries than the target's)"
        met = geometric <= TARGET_S
        print(f"target: {TARGET_QUERIES:,} queries with the geometric P in <= {TARGET_S:g} s: "
              f"median {geometric:.2f} s, {'met' if met else 'MISSED'}{scaled}")
        report["target_met"] = met
        if args.json:
            args.json.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
