"""The speed guard: gross regressions of what a user meets, as ratios against peers in one run.

    pip install -e '.[bench]'      # pyastar2d, the peer of the one-call ratios
    python benchmarks/guard.py [--json FILE]

``.ci/run`` runs it after the tests; it takes about a minute on two cores.
Each line is one ratio (or, for the cold start, seconds), its target and
the limit at which the guard fails. A ratio fails only beyond its target by
:data:`MARGIN`: the targets are what the project promises (issue 27), the
margin what noise on a shared two-core machine never reached in repeated
runs of this file (see ``RESULTS.md``, "The speed guard"), so a red guard
is a regression, not a slow moment. Exit status 1 when any line fails.

The ratios, each measured interleaved with its peer:

1. ``vikpath.plan(occupancy, start, goal, prob_map=P, with_metrics=False)``
   on fresh 64x64 maps, full cost (w_s = 0.2) and plain (w_s = 0), over
   ``pyastar2d.astar_path`` on the same weights; ``vikpath.plan`` with the
   metrics; ``Planner.plan`` with the metrics on a Planner made beforehand
   (``bench_api.one_call``: per map the best of 3, the calls taking turns
   going first; the median over the maps);
2. ``vikpath.plan_many`` over a one-thread loop of ``vikpath.plan`` on the
   same fresh maps and queries, metrics on (best of the passes), divided by
   what a second thread gains a compiled loop in the same run
   (:func:`two_thread_gain`): the issue's 1.8x on a machine whose second
   core gives 2x, and no false alarm when another process holds it;
3. the whole warm ``vikpath plan`` with the learned P over the same command
   with ``--cost geometric`` (examples/forest_64.png, numba's cache warm;
   medians of alternated runs);
4. ``vikpath probmap`` on a store of 2048 64x64 maps, whole command, over
   the bare numpy engine (``predict_prob_maps`` on the same maps, timed
   inside a process of its own), maps per second, alternated. (512 maps
   until 2026-12-24: on a machine whose engine runs them in 0.66 s, the
   command's fixed 0.45 s of start-up and imports held the ratio near 0.6
   whatever the code did, 0.49-0.65 in a day's runs against a limit of
   0.47; with 2048 it is 0.76-0.83 there, and it measures the command's
   cost per map, which is what this line guards.)
5. the cold first ``vikpath plan`` with an empty numba cache
   (``NUMBA_CACHE_DIR`` a new folder), ``--cost geometric`` and the learned
   P, each in a cache of its own: seconds (its peer, ``python -c "import
   numba"``, is printed beside it).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))
from bench_api import W_O, W_S, one_call, two_thread_scaling  # noqa: E402
from bench_planner import make_problems  # noqa: E402

import vikpath  # noqa: E402

#: A line fails when its figure is worse than its target by this factor.
#: Chosen from repeated runs on the two-core development machine (RESULTS.md):
#: the worst of them stayed within 1.25x of every target, and a plan made 2x
#: slower crosses it.
MARGIN = 1.5

#: (figure, target, "at most" or "at least", unit).
TARGETS = {
    "plan full, no metrics / pyastar2d": (0.9, "at most", "x"),
    "plan plain, no metrics / pyastar2d": (0.6, "at most", "x"),
    "plan full, metrics / pyastar2d": (1.3, "at most", "x"),
    "Planner.plan full, metrics / pyastar2d": (0.9, "at most", "x"),
    # the plan_many >= 1.8x a loop, on a machine where a second thread gains 2x
    "plan_many / loop, per 2nd-thread gain": (0.9, "at least", "x"),
    "warm vikpath plan, learned / geometric": (1.15, "at most", "x"),
    "vikpath probmap / bare numpy engine": (0.7, "at least", "x"),
    "cold first plan, geometric": (15.0, "at most", " s"),
    "cold first plan, learned": (25.0, "at most", " s"),
}

PLAN = ["plan", str(REPO / "examples" / "forest_64.png"), "--start", "2,2", "--goal", "61,61"]
#: Figures printed beside the ratios (not checked): the raw plan_many gain and its peer.
NOTES: dict[str, float] = {}
CLI = [sys.executable, "-m", "vikpath.cli"]

#: The bare engine's side of 4: the maps of the store through the numpy
#: engine and nothing else, timed inside its own process.
BARE_ENGINE = r"""
import json, sys, time
import h5py
from vikpath.model.inference import load_model, predict_prob_maps
with h5py.File(sys.argv[1], "r") as handle:
    maps = handle["test/maps"][...]
model = load_model(None)
began = time.perf_counter()
predict_prob_maps(model, maps, batch_size=64)
print(json.dumps({"seconds": time.perf_counter() - began, "maps": len(maps)}))
"""


def limit_of(target: float, direction: str) -> float:
    return target * MARGIN if direction == "at most" else target / MARGIN


def run(command: list[str], env: dict | None = None) -> tuple[float, str]:
    """Seconds of a whole process, and its stdout; a failing process stops the guard."""
    began = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=REPO)
    seconds = time.perf_counter() - began
    if done.returncode != 0:
        raise SystemExit(f"guard: {' '.join(command)} failed: {done.stderr.strip()[-400:]}")
    return seconds, done.stdout


def api_ratios(n_maps: int, n_batch: int, passes: int) -> dict[str, float]:
    """1 and 2: the one-call ratios and plan_many over the loop."""
    warm = make_problems(16, 1)[0]
    for w_s in (0.0, W_S):
        vikpath.plan(warm[0], warm[2], warm[3], prob_map=warm[1], w_o=W_O, w_s=w_s)
    medians = one_call(make_problems(64, n_maps))
    reference = medians["pyastar2d"]
    figures = {f"{name} / pyastar2d": medians[name] / reference
               for name in ("plan full, no metrics", "plan plain, no metrics", "plan full, metrics",
                            "Planner.plan full, metrics")}
    batch = make_problems(64, n_batch, seed=1012)
    gain, scaling = plan_many_gain(batch, passes)
    figures["plan_many / loop, per 2nd-thread gain"] = gain / max(scaling, 1.0)
    NOTES["plan_many / loop of plan"] = gain
    NOTES["a second thread's gain, compiled spin loop"] = scaling
    return figures


@njit(nogil=True, cache=True)
def _spin(n: int) -> float:
    """Work with no memory traffic and no GIL: what a core does alone."""
    total = 0.0
    for i in range(n):
        total += math.sqrt(i + 1.0)
    return total


def two_thread_gain(passes: int, n: int = 20_000_000) -> float:
    """What a second thread gains right now: two threads of :func:`_spin`
    over one, each doing the one's work (2 on a quiet two-core machine, 1
    when another process holds the second core). Best of ``passes``."""
    _spin(10)  # compiled (or loaded from the cache) before the clock starts
    return two_thread_scaling(lambda: _spin(n), passes)


def plan_many_gain(problems, passes: int) -> tuple[float, float]:
    """2: ``plan_many`` over a one-thread loop of ``plan`` (metrics on, the
    same fresh maps), and beside it in each pass what a second thread gains
    right now (:func:`two_thread_gain`): about 2 on a quiet two-core machine,
    where plan_many / loop is 2 to 2.7; with the other core busy both fall
    towards 1 (beside a test run: plan_many / loop 1.08x), so the guard holds
    plan_many to what the machine offers, not to a core it lacks. The pass
    whose ratio of the two is best counts (a regression spoils every pass,
    a busy moment one)."""
    maps = np.stack([p[0] for p in problems])
    probs = np.stack([p[1] for p in problems])
    starts = np.array([p[2] for p in problems])
    goals = np.array([p[3] for p in problems])
    vikpath.plan_many(maps[:64], starts[:64], goals[:64], prob_map=probs[:64])  # the pool's threads
    best = (0.0, 1.0, 1.0)
    for _ in range(passes):
        began = time.perf_counter()
        for i in range(len(problems)):
            vikpath.plan(maps[i], problems[i][2], problems[i][3], prob_map=probs[i])
        loop_s = time.perf_counter() - began
        began = time.perf_counter()
        vikpath.plan_many(maps, starts, goals, prob_map=probs)
        gain = loop_s / (time.perf_counter() - began)
        scaling = two_thread_gain(1)
        if gain / max(scaling, 1.0) > best[0]:
            best = (gain / max(scaling, 1.0), gain, scaling)
    return best[1], best[2]


def warm_plan_ratio(rounds: int) -> float:
    """3: the whole warm command, learned P over --cost geometric."""
    run([*CLI, *PLAN])  # the cache is warm, the files in the page cache
    run([*CLI, *PLAN, "--cost", "geometric"])
    learned, geometric = [], []
    for _ in range(rounds):
        learned.append(run([*CLI, *PLAN])[0])
        geometric.append(run([*CLI, *PLAN, "--cost", "geometric"])[0])
    return statistics.median(learned) / statistics.median(geometric)


def probmap_ratio(folder: Path, n_maps: int, rounds: int) -> float:
    """4: vikpath probmap's maps/s over the bare engine's."""
    from vikpath.data.synthetic import SYNTHETIC_KINDS, synthetic_map
    from vikpath.io.store import write_map_store

    rng = np.random.default_rng(39)
    maps = np.stack([synthetic_map(SYNTHETIC_KINDS[i % len(SYNTHETIC_KINDS)], 64, 64, rng=rng)
                     for i in range(n_maps)])
    store, out = folder / "maps.h5", folder / "P.h5"
    write_map_store(store, {"test": {"maps": maps}})
    command = [*CLI, "probmap", str(store), "--out", str(out)]
    bare = [sys.executable, "-c", BARE_ENGINE, str(store)]
    run(command)
    run(bare)
    whole, engine = [], []
    for _ in range(rounds):
        whole.append(run(command)[0])
        engine.append(json.loads(run(bare)[1].strip().splitlines()[-1])["seconds"])
    return statistics.median(engine) / statistics.median(whole)


def cold_plans(folder: Path) -> tuple[dict[str, float], float]:
    """5: the first plan in an empty numba cache, geometric and learned, and ``import numba``."""
    figures = {}
    for label, extra in (("geometric", ["--cost", "geometric"]), ("learned", [])):
        cache = folder / f"numba-cache-{label}"
        cache.mkdir()
        env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
        figures[f"cold first plan, {label}"] = run([*CLI, *PLAN, *extra], env)[0]
    numba_s = run([sys.executable, "-c", "import numba"])[0]
    return figures, numba_s


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument("--skip-cold", action="store_true", help="leave out the cold start (5)")
    args = parser.parse_args()

    began = time.perf_counter()
    figures: dict[str, float] = {}
    notes = {}
    with tempfile.TemporaryDirectory(prefix="vikpath-guard-") as name:
        folder = Path(name)
        parts = [("api", lambda: figures.update(api_ratios(n_maps=100, n_batch=400, passes=5))),
                 ("warm plan", lambda: figures.update(
                     {"warm vikpath plan, learned / geometric": warm_plan_ratio(rounds=3)})),
                 ("probmap", lambda: figures.update(
                     {"vikpath probmap / bare numpy engine": probmap_ratio(folder, n_maps=2048, rounds=2)}))]
        if not args.skip_cold:
            parts.append(("cold start", lambda: notes.update(zip(("cold", "import numba s"), cold_plans(folder)))))
        for part, measure in parts:
            part_began = time.perf_counter()
            measure()
            notes[f"{part} s"] = time.perf_counter() - part_began
        figures.update(notes.pop("cold", {}))

    failed = 0
    load = os.getloadavg()[0]
    print(f"speed guard ({os.cpu_count()} CPUs, load average {load:.1f}; fails beyond {MARGIN}x a target)")
    for name, value in figures.items():
        target, direction, unit = TARGETS[name]
        limit = limit_of(target, direction)
        bad = value > limit if direction == "at most" else value < limit
        failed += bad
        sign = "<=" if direction == "at most" else ">="
        print(f"{'FAIL' if bad else 'ok  '} {name:<44} {value:7.2f}{unit}  target {sign} {target:g}{unit}, "
              f"fails {'above' if direction == 'at most' else 'below'} {limit:.2f}{unit}")
    for name, value in NOTES.items():
        print(f"     ({name}: {value:.2f}x)")
    if "import numba s" in notes:
        print(f"     (peer of the cold start: python -c 'import numba' {notes['import numba s']:.2f} s)")
    spent = ", ".join(f"{name[:-2]} {seconds:.0f} s" for name, seconds in notes.items()
                      if name.endswith(" s") and name != "import numba s")
    print(f"guard: {len(figures) - failed} of {len(figures)} within their limits "
          f"in {time.perf_counter() - began:.0f} s ({spent})")
    if args.json:
        args.json.write_text(json.dumps({"figures": figures, "notes": {**notes, **NOTES}, "margin": MARGIN}, indent=2))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
