"""Benchmark `vikpath prepare`: build a data set and read all of its maps back.

    taskset -c 0,1 python benchmarks/bench_prepare.py --from ../shared/data/mpd_original

Targets (issue 3): ``mp`` with its 36,000 maps and tasks in under 60 s on 2
cores; reading all maps of a prepared file in under 1 s. The numba kernels
are compiled (or loaded from cache) by a small warm-up build first, so the
timed build measures the work, not the compiler; the warm-up time is
reported too.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    from vikpath.data.builders import PrepareOptions, prepare
    from vikpath.io.store import SPLITS, read_maps

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name", nargs="?", default="mp")
    parser.add_argument("--from", dest="source", type=Path, default=None)
    parser.add_argument("--maps", type=int, default=None)
    parser.add_argument("--keep", type=Path, default=None, help="keep the file here")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as folder:
        out = args.keep or Path(folder) / f"{args.name}.h5"
        started = time.perf_counter()
        prepare(args.name, args.source, Path(folder) / "warm.h5", PrepareOptions(originals=8),
                progress=False)
        warm = time.perf_counter() - started

        started = time.perf_counter()
        summary = prepare(args.name, args.source, out, PrepareOptions(maps=args.maps),
                          command=" ".join(sys.argv), progress=False)
        build = time.perf_counter() - started

        reads = []
        for _ in range(3):
            started = time.perf_counter()
            total = sum(len(read_maps(out, split)) for split in SPLITS if split in summary)
            reads.append(time.perf_counter() - started)
        size = out.stat().st_size

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    maps = sum(info["maps"] for info in summary.values())
    tasks = sum(info["tasks"] for info in summary.values())
    print(f"cores available: {cores}")
    print(f"warm-up (compile or load numba cache, 8 originals): {warm:.2f} s")
    print(f"prepare {args.name}: {maps} maps, {tasks} tasks in {build:.2f} s "
          f"({size / 2**20:.1f} MiB file)")
    print(f"read all {total} maps: best {min(reads):.3f} s of {len(reads)}")


if __name__ == "__main__":
    main()
