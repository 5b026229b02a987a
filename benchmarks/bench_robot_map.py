"""A big robot map, whole `vikpath plan` processes: the learned P against the geometric P (issue 21).

    python benchmarks/bench_robot_map.py MAP.yaml [--make] [--start X,Y] [--goal X,Y] [--rounds 3] [--json FILE]

Runs, as separate processes and alternated round by round, ``vikpath plan
MAP.yaml --world --start .. --goal ..`` with

1. ``--cost geometric`` (the peer),
2. the default (the bundled model's P),
3. ``--clearance 0.5`` (the learned P at 0.5 m, on the resampled map),
4. ``--cost geometric --clearance 0.5``,
5. ``--cost P.h5``: the learned P stored once by ``vikpath probmap MAP.yaml
   --out P.h5`` (untimed), i.e. replanning with a stored P,

and reports each one's median seconds and its ratio to 1 (targets: 2 <= 2.0x,
3 <= 1.3x on a ~1.7 M-cell map at 0.03 m a cell), the time the plan spent
making P (``metrics.prob_map_ms``) and the path's least clearance in metres
(``metrics.min_clearance_m``), and the machine it ran on. Without a map of
that size at hand, ``--make`` first writes one to MAP.yaml (and its .pgm):
``examples/ros_room`` scaled to 1674 x 1006 cells at 0.03 m (50.2 m x
30.2 m, origin (0, 0)). The default start (1.5, 27.0) m and goal (45.0, 1.5) m
are free on that map; its top-right corner (x > 37.7 m, y > 20.1 m) is
unknown space, which the default ``--unknown obstacle`` refuses a goal in.

A plan that fails (exit 1, no path; exit 2, refused) is reported with the
command and vikpath's message, and the script exits 1.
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

REPO = Path(__file__).resolve().parents[1]
STORED = "learned, stored P (--cost P.h5)"
RUNS = {"geometric": ["--cost", "geometric"], "learned": [], "learned, --clearance 0.5": ["--clearance", "0.5"],
        "geometric, --clearance 0.5": ["--cost", "geometric", "--clearance", "0.5"], STORED: ["--cost", "P.h5"]}


class PlanFailed(Exception):
    """A ``vikpath`` command that did not give a path: the message says which and why."""


def run_vikpath(command: list[str]) -> tuple[float, dict]:
    """Wall seconds and the JSON answer of one plan; PlanFailed when there is no path or no answer."""
    began = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - began
    shown = " ".join(["vikpath", *command[3:]])
    message = done.stderr.strip().splitlines()[-1] if done.stderr.strip() else "(nothing on stderr)"
    if done.returncode == 1:
        raise PlanFailed(f"{shown}: no path (exit 1)")
    if done.returncode != 0:
        raise PlanFailed(f"{shown}: exit {done.returncode}: {message}")
    try:
        answer = json.loads(done.stdout) if "plan" in command[3:4] else {}
    except json.JSONDecodeError:
        raise PlanFailed(f"{shown}: no JSON answer on stdout; stderr: {message}") from None
    return wall, answer


def machine() -> str:
    """The machine, in words, and how busy it is (the 1-minute load average, where the system has one)."""
    load = f", load average {os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else ""
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical cores, "
            f"{platform.system()} {platform.release()}, Python {platform.python_version()}{load}")


def make_map(target: Path) -> None:
    from PIL import Image

    source = REPO / "examples" / "ros_room.pgm"
    if not source.exists():
        subprocess.run([sys.executable, str(REPO / "examples" / "make_examples.py")], check=True)
    Image.open(source).resize((1674, 1006), Image.NEAREST).save(target.with_suffix(".pgm"))
    target.write_text(f"image: {target.with_suffix('.pgm').name}\nresolution: 0.03\norigin: [0.0, 0.0, 0.0]\n"
                      "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("map", type=Path)
    parser.add_argument("--start", default="1.5,27.0")
    parser.add_argument("--goal", default="45.0,1.5")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--make", action="store_true", help="Write the scaled example map to MAP first.")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    if args.make:
        make_map(args.map)
    try:
        report = measure(args.map, args.start, args.goal, args.rounds)
    except PlanFailed as failed:
        sys.exit(f"bench_robot_map: a plan failed, nothing timed: {failed}")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")


def measure(map_path: Path, start: str, goal: str, rounds: int) -> dict:
    """Every case of RUNS, ``rounds`` times, alternated; prints and returns the report."""
    vikpath = [sys.executable, "-m", "vikpath.cli"]
    command = [*vikpath, "plan", str(map_path), "--world", "--start", start, "--goal", goal]
    with tempfile.TemporaryDirectory() as tmp:
        stored = str(Path(tmp) / "P.h5")
        run_vikpath(command + ["--cost", "geometric"])  # warm the caches, and fail fast
        run_vikpath(command)
        run_vikpath([*vikpath, "probmap", str(map_path), "--out", stored])
        cases = {name: [stored if value == "P.h5" else value for value in extra] for name, extra in RUNS.items()}
        seconds = {name: [] for name in RUNS}
        answers = {}
        for _ in range(rounds):
            for name, extra in cases.items():
                wall, answers[name] = run_vikpath(command + extra)
                seconds[name].append(wall)
    peer = statistics.median(seconds["geometric"])
    print(f"{map_path}, from {start} to {goal} m, {rounds} rounds; {machine()}")
    report = {"map": str(map_path), "start": start, "goal": goal, "machine": machine(), "cases": {}}
    for name in RUNS:
        median = statistics.median(seconds[name])
        metrics = answers[name]["metrics"]
        clearance, prob_map_ms = metrics.get("min_clearance_m"), metrics.get("prob_map_ms")
        report["cases"][name] = {"median_s": round(median, 3), "ratio": round(median / peer, 3),
                                 "runs_s": [round(s, 3) for s in seconds[name]], "min_clearance_m": clearance,
                                 "prob_map_ms": prob_map_ms}
        making_p = f"P {prob_map_ms / 1000:.2f} s" if prob_map_ms is not None else "P -"
        print(f"{name:34s} {median:6.2f} s  {median / peer:5.2f}x  (runs {', '.join(f'{s:.2f}' for s in seconds[name])};"
              f" {making_p}; least clearance {clearance} m)")
    return report


if __name__ == "__main__":
    main()
