"""Model benchmark: inference throughput and latency, training throughput and
peak memory, for the figures in benchmarks/RESULTS.md (## Model).

    python benchmarks/bench_model.py [--model MODEL.pt] [--data datasets/mp.h5]
                                     [--threads 2] [--json results.json]

Inference uses the bundled model unless --model is given, on the first maps
of the data's test split (random maps if the file is absent). Training is
timed in a fresh child process per preset, so each peak memory figure is that
preset's alone (peak resident set on CPU, peak allocated on a GPU).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def benchmark_maps(data: Path, count: int) -> tuple[np.ndarray, np.ndarray | None, str]:
    """(maps, tasks or None, description): MP test maps, or random maps."""
    if data.is_file():
        from vikpath.io.store import read_maps, read_tasks

        maps = read_maps(data, "test")[:count]
        try:
            tasks = read_tasks(data, "test")
        except Exception:
            tasks = None
        return maps, tasks, f"{len(maps)} test maps of {data}"
    rng = np.random.default_rng(39)
    return (rng.random((count, 64, 64)) < 0.2).astype(np.uint8), None, f"{count} random 64x64 maps"


def inference(model_path, maps: np.ndarray, tasks, repeats: int = 3, engine: str | None = None) -> dict:
    """Throughput and latency of one engine (None: the CPU default, numpy;
    "torch": the torch network; benchmarks/bench_inference.py has the
    whole-command figures)."""
    import vikpath
    from vikpath.model.inference import load_model, predict_prob_maps

    started = time.perf_counter()
    model = load_model(model_path, engine=engine)
    predict_prob_maps(model, maps[0])
    start_up = time.perf_counter() - started
    if model.engine == "torch":
        import torch

        threads = torch.get_num_threads()
    else:
        from vikpath.model.numpy_network import _workers

        threads = _workers()
    result = {"start_up_s": start_up, "engine": model.engine, "threads": threads}
    for batch in (64, 256):
        predict_prob_maps(model, maps[:batch], batch_size=batch)
        best = min(_timed(lambda: predict_prob_maps(model, maps, batch_size=batch)) for _ in range(repeats))
        result[f"batched_{batch}_maps_per_s"] = len(maps) / best
    singles = [_timed(lambda i=i: predict_prob_maps(model, maps[i % len(maps)])) for i in range(200)]
    result["single_map_ms_median"] = 1e3 * statistics.median(singles)
    result["single_map_ms_p90"] = 1e3 * sorted(singles)[int(0.9 * len(singles))]
    if tasks is not None and len(tasks):
        plans = []
        for row in tasks[:200]:
            index, sx, sy, gx, gy = (int(v) for v in row)
            occupancy = maps[index % len(maps)] if index < len(maps) else None
            if occupancy is None:
                continue

            def one():
                prob = predict_prob_maps(model, occupancy)
                vikpath.plan(occupancy, (sx, sy), (gx, gy), prob_map=prob)

            one()
            plans.append(_timed(one))
        if plans:
            result["plan_with_model_ms_median"] = 1e3 * statistics.median(plans)
            result["plan_with_model_count"] = len(plans)
    return result


def _timed(function) -> float:
    began = time.perf_counter()
    function()
    return time.perf_counter() - began


TRAIN_CHILD = r"""
import json, resource, sys, time
import numpy as np, torch
from contextlib import nullcontext
from vikpath.model import training
from vikpath.model.network import ProbabilityMapNetwork
from vikpath.model.presets import PRESETS
preset, steps, device, threads = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4])
torch.set_num_threads(threads)
p = PRESETS[preset]
device = torch.device(device)
torch.manual_seed(39)
net = ProbabilityMapNetwork(p.model).to(device)
opt = torch.optim.AdamW(net.parameters(), lr=1e-4)
rng = np.random.default_rng(39)
maps = (rng.random((p.train.batch_size, 64, 64)) < 0.2).astype(np.uint8)
amp = device.type == "cuda"
dtype = torch.bfloat16 if amp and torch.cuda.is_bf16_supported() else torch.float16
autocast = lambda: torch.autocast(device.type, dtype=dtype, enabled=amp)
kit = training.Teachers()
def step():
    o, v, t = training.make_batch(maps, rng, p.train, device)
    loss = training.compute_losses(net, o, v, t, p.train, kit, autocast)["total"]
    opt.zero_grad(); loss.backward(); opt.step()
step()
if device.type == "cuda":
    torch.cuda.synchronize(); torch.cuda.reset_peak_memory_stats()
began = time.perf_counter()
for _ in range(steps):
    step()
if device.type == "cuda":
    torch.cuda.synchronize()
seconds = time.perf_counter() - began
peak = (torch.cuda.max_memory_allocated() / 2**20 if device.type == "cuda"
        else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
print(json.dumps({"preset": preset, "device": device.type, "batch": p.train.batch_size, "steps": steps,
                  "maps_per_s": steps * p.train.batch_size / seconds, "peak_memory_mb": peak,
                  "parameters": sum(x.numel() for x in net.parameters())}))
"""


def training_throughput(preset: str, steps: int, device: str, threads: int) -> dict:
    out = subprocess.run([sys.executable, "-c", TRAIN_CHILD, preset, str(steps), device, str(threads)],
                         capture_output=True, text=True, cwd=REPO, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="model file (default: the bundled model)")
    parser.add_argument("--data", default=str(REPO / "datasets" / "mp.h5"))
    parser.add_argument("--maps", type=int, default=2048)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--json", default=None)
    parser.add_argument("--skip-training", action="store_true")
    args = parser.parse_args()

    import torch

    torch.set_num_threads(args.threads)
    maps, tasks, described = benchmark_maps(Path(args.data), args.maps)
    report = {"maps": described, "load_average_before": os.getloadavg(),
              "inference": inference(args.model, maps, tasks),
              "inference_torch_engine": inference(args.model, maps, tasks, engine="torch")}
    if not args.skip_training:
        runs = [("tiny", 20, "cpu"), ("paper", 3, "cpu")]
        if torch.cuda.is_available():
            runs += [("tiny", 50, "cuda"), ("paper", 50, "cuda")]
        report["training"] = [training_throughput(name, steps, device, args.threads) for name, steps, device in runs]
    report["load_average_after"] = os.getloadavg()
    text = json.dumps(report, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")


if __name__ == "__main__":
    main()
