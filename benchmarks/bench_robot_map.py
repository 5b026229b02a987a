"""A big robot map, whole `vikpath plan` processes: the learned P against the geometric P (issue 21).

    python benchmarks/bench_robot_map.py MAP.yaml --start X,Y --goal X,Y [--rounds 3] [--json FILE]

Runs, as separate processes and alternated round by round, ``vikpath plan
MAP.yaml --world --start .. --goal ..`` with

1. ``--cost geometric`` (the peer),
2. the default (the bundled model's P),
3. ``--clearance 0.5`` (the learned P at 0.5 m, on the resampled map),
4. ``--cost geometric --clearance 0.5``,

and reports each one's median seconds and its ratio to 1 (targets: 2 <= 2.0x,
3 <= 1.3x on a ~1.7 M-cell map at 0.03 m a cell), with the path's least
clearance in metres. Without a map of that size at hand, ``--make FILE.yaml``
writes one: ``examples/ros_room`` scaled to 1674 x 1006 cells at 0.03 m.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RUNS = {"geometric": ["--cost", "geometric"], "learned": [], "learned, --clearance 0.5": ["--clearance", "0.5"],
        "geometric, --clearance 0.5": ["--cost", "geometric", "--clearance", "0.5"]}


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
    command = [sys.executable, "-m", "vikpath.cli", "plan", str(args.map), "--world", "--start", args.start,
               "--goal", args.goal]
    subprocess.run(command + ["--cost", "geometric"], capture_output=True)  # warm the caches
    subprocess.run(command, capture_output=True)
    seconds = {name: [] for name in RUNS}
    clearance = {}
    for _ in range(args.rounds):
        for name, extra in RUNS.items():
            began = time.perf_counter()
            done = subprocess.run(command + extra, capture_output=True, text=True)
            seconds[name].append(time.perf_counter() - began)
            answer = json.loads(done.stdout)
            clearance[name] = answer["metrics"].get("min_clearance_m")
    peer = statistics.median(seconds["geometric"])
    report = {}
    for name in RUNS:
        median = statistics.median(seconds[name])
        report[name] = {"median_s": round(median, 3), "ratio": round(median / peer, 3),
                        "runs_s": [round(s, 3) for s in seconds[name]], "min_clearance_m": clearance[name]}
        print(f"{name:28s} {median:6.2f} s  {median / peer:5.2f}x  (runs {', '.join(f'{s:.2f}' for s in seconds[name])};"
              f" least clearance {clearance[name]} m)")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
