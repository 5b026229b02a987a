"""What a new user meets first: the whole `vikpath plan` process with an empty numba cache.

    python benchmarks/bench_cold_start.py [--runs 3] [--json FILE]

Each run copies the package to a fresh folder (so no compiled kernel of
this checkout is found: numba caches beside the sources) and times, as
separate processes, on examples/forest_64.png from (2, 2) to (61, 61):

1. ``--cost geometric`` with an empty cache (the planner's kernels compile);
2. the default plan (the bundled model's P) right after it (the model's
   kernels compile);
3. the default plan with an empty cache again (both compile);
4. the default plan warm (everything loads from the cache).

The peer in the same run is ``python -c "import numba"``, the floor any
numba program pays. Targets (issue 19): 1 within 15 s, 3 within 25 s, on
two cores; 4 as before (bench_planner.py's whole-process figures).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PLAN = ["plan", str(REPO / "examples" / "forest_64.png"), "--start", "2,2", "--goal", "61,61"]


def timed(command: list[str], cwd: Path, env: dict) -> tuple[float, str]:
    began = time.perf_counter()
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - began
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed: {done.stderr[-500:]}")
    return seconds, done.stderr.strip()


def one_run() -> dict[str, float]:
    with tempfile.TemporaryDirectory() as folder:
        copy = Path(folder)
        shutil.copytree(REPO / "vikpath", copy / "vikpath", ignore=shutil.ignore_patterns("__pycache__"))
        env = {**os.environ, "PYTHONPATH": str(copy)}
        env.pop("NUMBA_CACHE_DIR", None)
        cli = [sys.executable, "-m", "vikpath.cli"]
        report = {"import_numba_s": timed([sys.executable, "-c", "import numba"], copy, env)[0]}
        report["geometric_cold_s"], report["geometric_cold_stderr"] = timed([*cli, *PLAN, "--cost", "geometric"],
                                                                            copy, env)
        report["model_after_geometric_s"], _ = timed([*cli, *PLAN], copy, env)
        for cache in (copy / "vikpath").rglob("__pycache__"):
            for stale in (*cache.glob("*.nbi"), *cache.glob("*.nbc")):
                stale.unlink()
        report["model_cold_s"], _ = timed([*cli, *PLAN], copy, env)
        report["model_warm_s"], report["model_warm_stderr"] = timed([*cli, *PLAN], copy, env)
        return report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args()
    runs = [one_run() for _ in range(args.runs)]
    keys = ("import_numba_s", "geometric_cold_s", "model_after_geometric_s", "model_cold_s", "model_warm_s")
    print(f"{'':>26} " + " ".join(f"run {i + 1:>2}" for i in range(len(runs))) + "   median")
    for key in keys:
        values = [run[key] for run in runs]
        print(f"{key:>26} " + " ".join(f"{v:6.2f}" for v in values) + f"   {statistics.median(values):6.2f}")
    print(f"first run's stderr: {runs[0]['geometric_cold_stderr']!r}; warm stderr: {runs[0]['model_warm_stderr']!r}")
    if args.json:
        args.json.write_text(json.dumps(runs, indent=2))


if __name__ == "__main__":
    main()
