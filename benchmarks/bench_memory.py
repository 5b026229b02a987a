"""Big maps: peak memory of the whole `vikpath plan` against vikpath's own estimate, and how fast a map that
cannot fit is refused.

    python benchmarks/bench_memory.py [--sides 2048,4096,10000] [--json FILE]

For each side N it writes an empty N x N ``.npy`` map and runs, as a separate
process, ``vikpath plan MAP --start 0,0 --goal N-1,N-1 --cost geometric``
(4-connected, the turning term on: 5 states a cell), reading the child's peak
resident memory from ``getrusage``. It reports bytes a cell above the peak
of a 64 x 64 plan (the process itself: Python, numba, the kernels) and the
ratio of :func:`vikpath.core.memory.plan_bytes` (the estimate the refusal uses)
to that: it should stay >= 1, never promising less than a plan takes. Then it
times a refusal: the largest side with ``--max-memory`` set below its
estimate (target, issue 20: exit 2 with the estimate within 5 s), and the
peer in the same run, ``python -c "import numba"``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from vikpath.core.memory import plan_bytes


def run(command: list[str]) -> tuple[float, int, subprocess.CompletedProcess]:
    """Seconds, the child's peak RSS in bytes, and the finished process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    began = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    seconds = time.perf_counter() - began
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    # ru_maxrss of children is the largest of any child so far: run sides in increasing order
    return seconds, max(peak, before) * 1024, done


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", default="2048,4096,10000")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    sides = sorted(int(side) for side in args.sides.split(","))
    vikpath = [sys.executable, "-m", "vikpath.cli"]
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        # the process itself (Python, numba, the compiled kernels): a 64x64 plan's peak
        small = Path(folder) / "empty64.npy"
        np.save(small, np.zeros((64, 64), dtype=np.uint8))
        _, base, _ = run([*vikpath, "plan", str(small), "--start", "0,0", "--goal", "63,63", "--cost", "geometric"])
        print(f"64x64 (the process itself): peak {base / 2 ** 20:.0f} MiB", flush=True)
        for side in sides:
            path = Path(folder) / f"empty{side}.npy"
            np.save(path, np.zeros((side, side), dtype=np.uint8))
            seconds, peak, done = run([*vikpath, "plan", str(path), "--start", "0,0",
                                       "--goal", f"{side - 1},{side - 1}", "--cost", "geometric"])
            estimate = plan_bytes(side, side, connectivity=4, directional=True, cost="geometric")
            found = done.returncode == 0 and json.loads(done.stdout)["found"]
            grown = peak - base  # what the map took, which the estimate is of
            rows.append({"side": side, "seconds": round(seconds, 2), "peak_bytes": peak, "found": found,
                         "process_bytes": base, "bytes_per_cell": round(grown / side ** 2, 1),
                         "estimate_bytes": estimate, "estimate_over_peak": round(estimate / grown, 3)})
            print(f"{side}x{side}: {seconds:.1f} s, peak {peak / 2 ** 30:.2f} GiB, {grown / side ** 2:.0f} bytes "
                  f"a cell above the process; estimate {estimate / 2 ** 30:.2f} GiB ({estimate / grown:.2f}x "
                  f"that), found {found}", flush=True)
        side = sides[-1]
        limit = plan_bytes(side, side, connectivity=4, directional=True, cost="geometric") // 2
        seconds, _, done = run([*vikpath, "plan", str(Path(folder) / f"empty{side}.npy"), "--start", "0,0",
                                "--goal", "1,1", "--cost", "geometric", "--max-memory", str(limit)])
        numba_seconds, _, _ = run([sys.executable, "-c", "import numba"])
        refusal = {"side": side, "seconds": round(seconds, 2), "exit": done.returncode,
                   "stderr": done.stderr.strip(), "import_numba_seconds": round(numba_seconds, 2)}
        print(f"refusal of {side}x{side} under --max-memory {limit}: exit {done.returncode} in {seconds:.1f} s "
              f"(import numba {numba_seconds:.1f} s): {done.stderr.strip()}")
    if args.json:
        args.json.write_text(json.dumps({"plans": rows, "refusal": refusal}, indent=2) + "\n")


if __name__ == "__main__":
    main()
