"""Torch-free CPU inference of the learned P: whole commands and the P step.

    python benchmarks/bench_inference.py [--json FILE] [--quick]

Each figure is printed beside a peer measured in the same run, and its target:

1. ``vikpath plan examples/forest_64.png --start 2,2 --goal 61,61`` (the
   bundled model's P, numpy engine), whole process: wall time (best and
   median of 5) and peak resident set; peer: the same with ``--cost
   geometric``. And, in child processes, whether torch is in ``sys.modules``
   after a default plan through ``vikpath.cli.main`` and through
   ``vikpath.plan``. Targets: <= 1.0 s, <= 300 MB, no torch.
2. The same on a 2048x2048 map (random rectangles, ~20% obstacles, seed 39;
   start and goal the free cells nearest two opposite corners in the largest
   4-connected free region), learned P against ``--cost geometric``.
   Targets: <= 10 s, <= 1 GB.
3. The P step alone, in-process: ``predict_prob_maps(load_model(None), map)``
   after one warm-up call, on 256^2 ... 2048^2 crops of that map: seconds
   and seconds per million cells (about constant if the cost is linear in
   area); peer: ``load_model(None, engine="torch")`` on 256^2 and 512^2.
4. ``vikpath probmap`` on a store of 2,048 random 64x64 maps (seed 39),
   whole command including start-up: maps/s (target >= 800). ``probmap`` has
   no option to pick the engine, so the torch peer is a Python process doing
   the same work (read the store, ``load_model(None, engine="torch")``,
   ``predict_prob_maps``, write the P store), labelled so; the numpy engine
   runs that same script too, and both report the prediction alone.

Every command runs in a fresh child process (``sys.executable -m
vikpath.cli``), after one untimed warm-up run that fills numba's cache; peak
memory is the child's ``ru_maxrss`` from ``os.wait4``. The engines of 3 and
4 run in separate children so that torch's and numba's thread pools never
share a process. ``--quick`` shrinks every size and repeat count for a
smoke run (its figures are not comparable with the targets).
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
from importlib import metadata
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
FOREST = REPO / "examples" / "forest_64.png"
SEED = 39
MB = 1024.0  # ru_maxrss is in KB on Linux


# ---------------------------------------------------------------- children

def run_child(command: list[str]) -> dict:
    """Run ``command`` in a child: wall seconds, peak RSS (MB), exit code, stdout, stderr."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        began = time.perf_counter()
        child = subprocess.Popen(command, cwd=REPO, stdout=out, stderr=err,
                                 stdin=subprocess.DEVNULL)
        _, status, usage = os.wait4(child.pid, 0)
        wall = time.perf_counter() - began
        child.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return {"wall_s": wall, "peak_rss_mb": usage.ru_maxrss / MB, "rc": child.returncode,
                "stdout": out.read().decode(errors="replace"), "stderr": err.read().decode(errors="replace")}


def checked(result: dict, what: str, allowed=(0,)) -> dict:
    if result["rc"] not in allowed:
        raise RuntimeError(f"{what} exited {result['rc']}:\n{result['stderr'][-2000:]}")
    return result


def last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


def time_command(command: list[str], runs: int, what: str) -> dict:
    """One untimed warm-up run, then ``runs`` timed runs of ``command``."""
    warm = checked(run_child(command), what)
    timed = [checked(run_child(command), what) for _ in range(runs)]
    walls = [r["wall_s"] for r in timed]
    report = {"command": " ".join(command[2:] if command[1] == "-m" else command),
              "warm_up_s": warm["wall_s"], "runs_s": walls, "best_s": min(walls),
              "median_s": statistics.median(walls),
              "peak_rss_mb": max(r["peak_rss_mb"] for r in timed)}
    try:
        output = json.loads(timed[-1]["stdout"])
    except ValueError:
        return report
    report["found"] = output.get("found")
    outputs = [json.loads(r["stdout"]) for r in timed]
    report["prob_map_ms"] = statistics.median(o["metrics"]["prob_map_ms"] for o in outputs)
    report["search_ms"] = statistics.median(o["metrics"]["search_latency_ms"] for o in outputs)
    report["expanded"] = output.get("expanded")
    report["cost_setting"] = str(output.get("settings", {}).get("cost", ""))[:60]
    return report


def median_wall(command: list[str], runs: int) -> float:
    return statistics.median(checked(run_child(command), command[-1])["wall_s"] for _ in range(runs))


def cli(*arguments: str) -> list[str]:
    return [sys.executable, "-m", "vikpath.cli", *arguments]


# ---------------------------------------------------------------- machine

class CpuMonitor:
    """CPU time the *other* processes on the machine used over an interval:
    all busy time in /proc/stat less this process's and its waited-for
    children's (every child here is waited for), in cores."""

    def __init__(self):
        self.mark = self._sample()

    @staticmethod
    def _sample():
        import resource

        with open("/proc/stat") as handle:
            fields = [int(v) for v in handle.readline().split()[1:]]
        busy = (sum(fields[:8]) - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")  # less idle, iowait
        ours = sum(u.ru_utime + u.ru_stime for u in (resource.getrusage(resource.RUSAGE_SELF),
                                                       resource.getrusage(resource.RUSAGE_CHILDREN)))
        return time.perf_counter(), busy, ours

    def lap(self) -> dict:
        now = self._sample()
        (t0, busy0, ours0), (t1, busy1, ours1) = self.mark, now
        self.mark = now
        wall = t1 - t0
        return {"wall_s": wall, "our_cores": (ours1 - ours0) / wall,
                "other_processes_cores": max(0.0, (busy1 - busy0) - (ours1 - ours0)) / wall,
                "load_average": os.getloadavg()}


def library_digest() -> str:
    """A hash of vikpath's Python sources: others may edit them while this runs."""
    import hashlib

    digest = hashlib.sha256()
    for path in sorted((REPO / "vikpath").rglob("*.py")):
        digest.update(str(path.relative_to(REPO)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def machine_facts(runs: int) -> dict:
    def version(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return None

    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                                text=True).stdout.strip()
        dirty = subprocess.run(["git", "--no-optional-locks", "status", "--porcelain", "--untracked-files=no"],
                               cwd=REPO, capture_output=True, text=True).stdout.strip()
    except OSError:
        commit, dirty = "", ""
    return {"python": platform.python_version(), "machine": platform.machine(),
            "cpu_count": os.cpu_count(), "cpus_usable": len(os.sched_getaffinity(0)),
            "numpy": np.__version__, "numba": version("numba"), "torch": version("torch"),
            "commit": commit, "tracked_files_modified": bool(dirty),
            "python_c_pass_s": median_wall([sys.executable, "-c", "pass"], runs),
            "python_import_numba_s": median_wall([sys.executable, "-c", "import numba"], runs),
            "load_average_before": os.getloadavg()}


# ---------------------------------------------------------------- 1: plan on forest_64

TORCH_CHECK_CLI = r"""
import json, sys
sys.argv = ["vikpath"] + json.loads(sys.argv[1])
import vikpath.cli
code = 0
try:
    vikpath.cli.main()
except SystemExit as stop:
    code = stop.code
print(json.dumps({"torch_imported": "torch" in sys.modules, "exit": code}), file=sys.stderr)
"""

TORCH_CHECK_API = r"""
import json, sys
import vikpath
from vikpath.io.maps import load_map
occupancy = load_map(sys.argv[1])
result = vikpath.plan(occupancy, (2, 2), (61, 61))
print(json.dumps({"torch_imported": "torch" in sys.modules, "found": bool(result.found)}))
"""


def torch_imported_cli(arguments: list[str]) -> dict:
    result = run_child([sys.executable, "-c", TORCH_CHECK_CLI, json.dumps(arguments)])
    return last_json(result["stderr"])


def plan_forest(runs: int) -> dict:
    base = ["plan", str(FOREST), "--start", "2,2", "--goal", "61,61"]
    report = {"learned": time_command(cli(*base), runs, "plan (learned P)"),
              "geometric": time_command(cli(*base, "--cost", "geometric"), runs, "plan (geometric P)")}
    report["torch_after_cli_main"] = torch_imported_cli(base)
    report["torch_after_cli_main_geometric"] = torch_imported_cli([*base, "--cost", "geometric"])
    api = checked(run_child([sys.executable, "-c", TORCH_CHECK_API, str(FOREST)]), "vikpath.plan check")
    report["torch_after_vikpath_plan"] = last_json(api["stdout"])
    return report


# ---------------------------------------------------------------- 2: a big map

def make_big_map(side: int, seed: int = SEED, fraction: float = 0.20):
    """(occupancy, start (x, y), goal (x, y)): random rectangles until about
    ``fraction`` of the cells are obstacles; start and goal are the free cells
    nearest the top-left and bottom-right corners within the largest
    4-connected free region."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    occupancy = np.zeros((side, side), dtype=bool)
    longest = max(4, side // 32)
    while occupancy.mean() < fraction:
        for _ in range(64):
            h, w = rng.integers(2, longest + 1, size=2)
            r, c = rng.integers(0, side - h + 1), rng.integers(0, side - w + 1)
            occupancy[r:r + h, c:c + w] = True
    labels, count = ndimage.label(~occupancy)  # 4-connected by default
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    rows, cols = np.nonzero(labels == int(sizes.argmax()))
    corner = rows + cols
    start = (int(cols[corner.argmin()]), int(rows[corner.argmin()]))
    goal = (int(cols[corner.argmax()]), int(rows[corner.argmax()]))
    assert not occupancy[start[1], start[0]] and not occupancy[goal[1], goal[0]]
    return occupancy.astype(np.uint8), start, goal


def plan_big(path: Path, start, goal, runs: int) -> dict:
    base = ["plan", str(path), "--start", f"{start[0]},{start[1]}", "--goal", f"{goal[0]},{goal[1]}"]
    return {"learned": time_command(cli(*base), runs, "plan big (learned P)"),
            "geometric": time_command(cli(*base, "--cost", "geometric"), runs, "plan big (geometric P)")}


# ---------------------------------------------------------------- 3: the P step alone

P_STEP_CHILD = r"""
import json, sys, time
import numpy as np
from vikpath.model.inference import load_model, predict_prob_maps
engine, source, sizes, out_dir = sys.argv[1], sys.argv[2], json.loads(sys.argv[3]), sys.argv[4]
big = np.load(source)
began = time.perf_counter()
model = load_model(None, engine=None if engine == "default" else engine)
load_s = time.perf_counter() - began
smallest = min(sizes)
began = time.perf_counter()
predict_prob_maps(model, big[:smallest, :smallest])  # the warm-up call
warm_up_s = time.perf_counter() - began
if model.engine == "torch":
    import torch
    threads = torch.get_num_threads()
else:
    from vikpath.model.numpy_network import _workers
    threads = _workers()   # one thread per core, each on its own chunk of maps
rows = []
for side in sizes:
    occupancy = np.ascontiguousarray(big[:side, :side])
    repeats = 3 if side <= 1024 else 2
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        prob = predict_prob_maps(model, occupancy)
        times.append(time.perf_counter() - began)
    np.save(f"{out_dir}/P_{model.engine}_{side}.npy", prob)
    rows.append({"side": side, "best_s": min(times), "median_s": sorted(times)[len(times) // 2],
                 "runs_s": times, "s_per_mcell": min(times) / (side * side / 1e6)})
print(json.dumps({"engine": model.engine, "threads": threads, "load_s": load_s,
                  "warm_up_s": warm_up_s, "warm_up_side": smallest, "sizes": rows}))
"""


def p_step(source: Path, out_dir: Path, numpy_sizes: list[int], torch_sizes: list[int]) -> dict:
    report = {}
    for engine, sizes in (("default", numpy_sizes), ("torch", torch_sizes)):
        result = checked(run_child([sys.executable, "-c", P_STEP_CHILD, engine, str(source),
                                    json.dumps(sizes), str(out_dir)]), f"P step ({engine})")
        report[engine] = last_json(result["stdout"])
        report[engine]["peak_rss_mb"] = result["peak_rss_mb"]
    differences = {}
    for side in torch_sizes:
        a, b = (out_dir / f"P_numpy_{side}.npy"), (out_dir / f"P_torch_{side}.npy")
        if a.is_file() and b.is_file():
            differences[str(side)] = float(np.abs(np.load(a) - np.load(b)).max())
    report["max_abs_difference_numpy_vs_torch"] = differences
    return report


# ---------------------------------------------------------------- 4: probmap on a store

STORE_CHILD = r"""
import json, sys, time
from vikpath.io.store import read_maps, write_prob_store
from vikpath.model.inference import load_model, predict_prob_maps
engine, source, out = sys.argv[1], sys.argv[2], sys.argv[3]
maps = read_maps(source, "test")
model = load_model(None, engine=engine)
began = time.perf_counter()
prob = predict_prob_maps(model, maps, batch_size=64)
predict_s = time.perf_counter() - began
write_prob_store(out, {"test": prob})
print(json.dumps({"engine": model.engine, "maps": len(maps), "predict_s": predict_s,
                  "torch_imported": "torch" in sys.modules}))
"""


def probmap_store(store: Path, out_dir: Path, count: int, runs: int) -> dict:
    out = out_dir / "P.h5"
    report = {"maps": count,
              "cli": time_command(cli("probmap", str(store), "--out", str(out)), runs, "vikpath probmap")}
    report["cli"]["maps_per_s_best"] = count / report["cli"]["best_s"]
    report["cli"]["maps_per_s_median"] = count / report["cli"]["median_s"]
    report["cli_torch_imported"] = torch_imported_cli(["probmap", str(store), "--out", str(out)])["torch_imported"]
    for engine in ("numpy", "torch"):
        command = [sys.executable, "-c", STORE_CHILD, engine, str(store), str(out)]
        checked(run_child(command), f"store script ({engine})")  # warm-up
        timed = [checked(run_child(command), f"store script ({engine})") for _ in range(runs)]
        inner = [last_json(r["stdout"]) for r in timed]
        walls = [r["wall_s"] for r in timed]
        predict = [i["predict_s"] for i in inner]
        report[f"python_{engine}"] = {
            "runs_s": walls, "best_s": min(walls), "median_s": statistics.median(walls),
            "maps_per_s_best": count / min(walls), "maps_per_s_median": count / statistics.median(walls),
            "predict_maps_per_s_best": count / min(predict),
            "predict_maps_per_s_median": count / statistics.median(predict),
            "peak_rss_mb": max(r["peak_rss_mb"] for r in timed), "engine": inner[-1]["engine"],
            "torch_imported": inner[-1]["torch_imported"]}
    return report


# ---------------------------------------------------------------- table

def verdict(value: float, limit: float, *, at_most: bool = True) -> str:
    ok = value <= limit if at_most else value >= limit
    return "yes" if ok else "**no**"


def table(report: dict, quick: bool) -> str:
    m = report["machine"]
    lines = [f"Machine: {m['cpu_count']} CPUs ({m['cpus_usable']} usable), Python {m['python']}, numpy {m['numpy']}, "
             f"numba {m['numba']}, torch {m['torch']}; commit {m['commit']}"
             f"{' (tracked files modified)' if m['tracked_files_modified'] else ''}; "
             f"`python -c pass` {m['python_c_pass_s']:.3f} s, `python -c 'import numba'` "
             f"{m['python_import_numba_s']:.3f} s (medians); load average before "
             f"{'/'.join(f'{x:.2f}' for x in m['load_average_before'])}, after "
             f"{'/'.join(f'{x:.2f}' for x in report['load_average_after'])}"
             + ("; **--quick: smaller sizes, fewer runs; the targets are for the full run**" if quick else ""),
             "",
             "Other processes' CPU use during sections 1-4: "
             + ", ".join(f"{report['contention'][k]['other_processes_cores']:.2f}"
                         for k in ("1", "2", "3", "4")) + " cores (of " + str(m["cpu_count"]) + "; "
             + "0 = the machine was ours)"
             + ("" if report["library_digest"]["before"] == report["library_digest"]["after"] else
                "; **vikpath's sources changed during the run** (digest "
                f"{report['library_digest']['before']} -> {report['library_digest']['after']})"),
             "",
             "| # | figure | vikpath (learned P, numpy engine) | peer | target | met |",
             "|---|---|---|---|---|---|"]

    def row(*cells):
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")

    f = report["plan_forest"]
    le, ge = f["learned"], f["geometric"]
    runs = len(le["runs_s"])
    row(1, f"`vikpath plan forest_64.png` whole process, wall (best / median of {runs})",
        f"{le['best_s']:.3f} / {le['median_s']:.3f} s", f"`--cost geometric`: {ge['best_s']:.3f} / {ge['median_s']:.3f} s",
        "≤ 1.0 s", verdict(le["median_s"], 1.0) + " (median)")
    row(1, "… peak RSS", f"{le['peak_rss_mb']:.0f} MB", f"{ge['peak_rss_mb']:.0f} MB", "≤ 300 MB",
        verdict(le["peak_rss_mb"], 300))
    row(1, "… P step (`metrics.prob_map_ms`) / search (`search_latency_ms`), medians; states expanded",
        f"{le['prob_map_ms']:.1f} / {le['search_ms']:.1f} ms; {le['expanded']:,}",
        f"{ge['prob_map_ms']:.1f} / {ge['search_ms']:.1f} ms; {ge['expanded']:,}", "—", "")
    tc, tg, ta = f["torch_after_cli_main"], f["torch_after_cli_main_geometric"], f["torch_after_vikpath_plan"]
    row(1, "`'torch' in sys.modules` after a default plan: `vikpath.cli.main` / `vikpath.plan`",
        f"{tc['torch_imported']} / {ta['torch_imported']}", f"geometric, cli.main: {tg['torch_imported']}",
        "False", "yes" if not (tc["torch_imported"] or ta["torch_imported"]) else "**no**")

    b = report["plan_big"]
    le, ge = b["learned"], b["geometric"]
    side = report["big_map"]["side"]
    runs = len(le["runs_s"])
    row(2, f"`vikpath plan` {side}² map ({report['big_map']['obstacle_fraction']:.1%} obstacles), wall "
           f"(best / median of {runs})",
        f"{le['best_s']:.2f} / {le['median_s']:.2f} s", f"`--cost geometric`: {ge['best_s']:.2f} / {ge['median_s']:.2f} s",
        "≤ 10 s", verdict(le["median_s"], 10.0) + " (median)")
    row(2, "… peak RSS", f"{le['peak_rss_mb']:.0f} MB", f"{ge['peak_rss_mb']:.0f} MB", "≤ 1 GB (1024 MB)",
        verdict(le["peak_rss_mb"], 1024))
    row(2, "… P step / search, medians; states expanded; path found",
        f"{le['prob_map_ms']:.0f} / {le['search_ms']:.0f} ms; {le['expanded']:,}; {le['found']}",
        f"{ge['prob_map_ms']:.0f} / {ge['search_ms']:.0f} ms; {ge['expanded']:,}; {ge['found']}", "—", "")

    p = report["p_step"]
    numpy_rows = {r["side"]: r for r in p["default"]["sizes"]}
    torch_rows = {r["side"]: r for r in p["torch"]["sizes"]}
    per_mcell = [r["s_per_mcell"] for r in numpy_rows.values()]
    spread = max(per_mcell) / min(per_mcell)
    for side, r in numpy_rows.items():
        peer = torch_rows.get(side)
        peer_text = (f"torch engine: {peer['best_s']:.3f} s, {peer['s_per_mcell']:.3f} s/Mcell"
                     f" (max abs ΔP {p['max_abs_difference_numpy_vs_torch'].get(str(side), float('nan')):.1e})"
                     if peer else "—")
        row(3, f"P step alone, {side}² (best of {len(r['runs_s'])})", f"{r['best_s']:.3f} s, {r['s_per_mcell']:.3f} s/Mcell",
            peer_text, "s/Mcell ~constant (linear in area)", "")
    row(3, "… s/Mcell spread, largest / smallest", f"{spread:.2f}×", "", "~1×",
        "yes" if spread <= 1.5 else "**no**")
    row(3, "… engine, threads, warm-up call", f"{p['default']['engine']}, {p['default']['threads']} threads, "
        f"{p['default']['warm_up_s']:.2f} s on {p['default']['warm_up_side']}²",
        f"{p['torch']['engine']}, {p['torch']['threads']} torch threads, {p['torch']['warm_up_s']:.2f} s", "", "")

    s = report["probmap"]
    c, pn, pt = s["cli"], s["python_numpy"], s["python_torch"]
    runs = len(c["runs_s"])
    row(4, f"`vikpath probmap` {s['maps']} maps 64², whole command, maps/s (best / median of {runs})",
        f"{c['maps_per_s_best']:.0f} / {c['maps_per_s_median']:.0f} ({c['median_s']:.2f} s, {c['peak_rss_mb']:.0f} MB)",
        f"torch engine, same work as a Python script (no CLI option): {pt['maps_per_s_best']:.0f} / "
        f"{pt['maps_per_s_median']:.0f} ({pt['median_s']:.2f} s, {pt['peak_rss_mb']:.0f} MB)",
        "≥ 800 maps/s", verdict(c["maps_per_s_median"], 800, at_most=False) + " (median)")
    row(4, "… numpy engine, the same Python script, whole process, maps/s (best / median)",
        f"{pn['maps_per_s_best']:.0f} / {pn['maps_per_s_median']:.0f}", "", "", "")
    row(4, "… `predict_prob_maps` alone (its first call in the process: no warm-up), maps/s (best / median)",
        f"{pn['predict_maps_per_s_best']:.0f} / {pn['predict_maps_per_s_median']:.0f}",
        f"torch engine: {pt['predict_maps_per_s_best']:.0f} / {pt['predict_maps_per_s_median']:.0f}", "", "")
    row(4, "… `'torch' in sys.modules` after `vikpath probmap` / the numpy script",
        f"{s['cli_torch_imported']} / {pn['torch_imported']}", "", "(no torch on the CPU)",
        "yes" if not s["cli_torch_imported"] else "**no**")
    return "\n".join(lines)


# ---------------------------------------------------------------- main

def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument("--quick", action="store_true", help="small sizes, few runs (a smoke run)")
    args = parser.parse_args()

    if args.quick:
        plan_runs, big_side, big_runs, numpy_sizes, torch_sizes, store_maps, store_runs, fact_runs = \
            2, 512, 1, [256, 512], [256], 256, 1, 3
    else:
        plan_runs, big_side, big_runs, numpy_sizes, torch_sizes, store_maps, store_runs, fact_runs = \
            5, 2048, 3, [256, 512, 1024, 2048], [256, 512], 2048, 3, 5

    began = time.perf_counter()
    digest_before = library_digest()
    report = {"quick": args.quick, "machine": machine_facts(fact_runs), "contention": {}}
    monitor = CpuMonitor()
    with tempfile.TemporaryDirectory(prefix="bench_inference.") as temp:
        temp = Path(temp)
        print("1/4 plan on forest_64 ...", file=sys.stderr, flush=True)
        report["plan_forest"] = plan_forest(plan_runs)
        report["contention"]["1"] = monitor.lap()

        print(f"2/4 plan on a {big_side}² map ...", file=sys.stderr, flush=True)
        occupancy, start, goal = make_big_map(big_side)
        big = temp / "big.npy"
        np.save(big, occupancy)
        report["big_map"] = {"side": big_side, "seed": SEED, "obstacle_fraction": float(occupancy.mean()),
                             "start": start, "goal": goal}
        monitor.lap()  # the map's generation is not a section
        report["plan_big"] = plan_big(big, start, goal, big_runs)
        report["contention"]["2"] = monitor.lap()

        print("3/4 the P step alone ...", file=sys.stderr, flush=True)
        report["p_step"] = p_step(big, temp, numpy_sizes, torch_sizes)  # crops of the big map
        report["contention"]["3"] = monitor.lap()

        print("4/4 probmap on a store ...", file=sys.stderr, flush=True)
        from vikpath.io.store import write_map_store

        rng = np.random.default_rng(SEED)
        maps = (rng.random((store_maps, 64, 64)) < 0.2).astype(np.uint8)
        store = temp / "maps.h5"
        write_map_store(store, {"test": {"maps": maps}})
        monitor.lap()
        report["probmap"] = probmap_store(store, temp, store_maps, store_runs)
        report["contention"]["4"] = monitor.lap()
    report["load_average_after"] = os.getloadavg()
    report["library_digest"] = {"before": digest_before, "after": library_digest()}
    report["benchmark_s"] = time.perf_counter() - began
    text = table(report, args.quick)
    print(text)
    print(f"\n(benchmark took {report['benchmark_s']:.0f} s)")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
