"""Windowed P of large maps: fidelity, seams and cost of each overlap/margin.

    python benchmarks/bench_windows.py [--data ../shared/data/movingai] [--game-crops 4]
                                       [--repeats 3] [--model MODEL.pt] [--json FILE]

On each 256x256 MovingAI street map (``DATA/street/*.map``, the primary set)
and, as a second set, on a few 256x256 crops of the game maps
(``DATA/game/*/*.map``), P of the bundled model (or ``--model``) is computed
in several ways and compared with the target the model was trained to
reproduce, R(I) (``vikpath.costs.costmaps.proximity_target``):

- ``whole``: one forward pass over the whole map (attention over all
  patches, positional embedding resized), P = normalise(A);
- ``raw``: ``vikpath.model.windows.blended_scores`` of 64x64 windows, raw A
  blended, then normalised over the map (what ``predict_prob_maps`` does),
  for overlap 8, 16, 24, 32 and margin 0, overlap/8, overlap/4,
  overlap/2 - 1;
- ``norm``: the same windows, each window's A min-max normalised to [0, 1]
  before blending, for the best ``raw`` setting and for (16, 4);
- ``tiles``: hard tiling, non-overlapping 64x64 tiles, raw A placed side by
  side and normalised over the map: what seams cost without any blending.

For each: MSE over all cells of all maps and PSNR = 10 log10(1 / MSE)
against R(I) (per map and in total), MSE against whole-map P, the seam
ratios (mean |P[:, c+1] - P[:, c]| over the column pairs that straddle a
window boundary, divided by the same mean over all other column pairs; the
same for rows; 1 = no visible seam; also phase-matched, see ``SeamSums``),
forward passes per map, and time per map (wall and CPU, best of
``--repeats``). A window's boundaries are the pairs of cells where its
blend weight leaves 0 or reaches 1 (the two ends of its ramp); the tiles'
are the tile borders. ``whole`` has none: its seam ratios are measured at
the 64-cell tile borders, as a reference. Tables are printed in Markdown,
sorted by PSNR against R(I). Without the street maps the benchmark says so
and stops. The data files are read where they are and never copied.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from vikpath.costs.costmaps import proximity_target  # noqa: E402
from vikpath.io.maps import load_map  # noqa: E402
from vikpath.model.inference import load_model, normalise  # noqa: E402
from vikpath.model.windows import axis_weights, blended_scores, default_overlap, window_starts  # noqa: E402

WINDOW = 64
SIDE = 256
OVERLAPS = (8, 16, 24, 32)
DEFAULT = (16, 4)


@dataclass(frozen=True)
class Setting:
    blend: str  # "whole", "raw", "norm" or "tiles"
    overlap: int = 0
    margin: int = 0

    @property
    def name(self) -> str:
        if self.blend in ("whole", "tiles"):
            return self.blend
        return f"{self.blend} {self.overlap}/{self.margin}"


def margins(overlap: int) -> list[int]:
    """0, overlap/8, overlap/4 and overlap/2 - 1, those with 2 * margin < overlap."""
    candidates = (0, overlap // 8, overlap // 4, overlap // 2 - 1)
    return sorted({m for m in candidates if 0 <= 2 * m < overlap})


# --- the maps ---------------------------------------------------------------

def street_maps(data: Path) -> dict[str, np.ndarray]:
    maps = {}
    for path in sorted((data / "street").glob("*.map")):
        occupancy = load_map(str(path))
        if occupancy.shape == (SIDE, SIDE):
            maps[path.stem] = occupancy
    return maps


def game_crops(data: Path, count: int) -> dict[str, np.ndarray]:
    """One SIDE x SIDE crop from each of the first ``count`` game maps that
    are at least that large: of the crops at multiples of 64 cells, the one
    with the most obstacle/free neighbour pairs (the most structure)."""
    crops = {}
    for path in sorted((data / "game").glob("*/*.map")):
        if len(crops) == count:
            break
        occupancy = load_map(str(path))
        height, width = occupancy.shape
        if height < SIDE or width < SIDE:
            continue
        best, best_edges = None, -1
        for top in range(0, height - SIDE + 1, 64):
            for left in range(0, width - SIDE + 1, 64):
                crop = occupancy[top:top + SIDE, left:left + SIDE]
                edges = int((np.diff(crop, axis=0) != 0).sum() + (np.diff(crop, axis=1) != 0).sum())
                if edges > best_edges:
                    best, best_edges = (top, left), edges
        top, left = best
        crops[f"{path.stem}@{top},{left}"] = occupancy[top:top + SIDE, left:left + SIDE].copy()
    return crops


# --- P in each setting ------------------------------------------------------

def prob_map(model, occupancy: np.ndarray, setting: Setting) -> np.ndarray:
    delta = model.config.delta
    if setting.blend == "whole":
        return normalise(model.scores(occupancy[None].astype(np.float32)), delta)[0]
    if setting.blend == "tiles":
        return normalise(tiled_scores(model, occupancy), delta)
    if setting.blend == "raw":
        score_windows = model.scores
    else:  # "norm": each window's A to [0, 1] before the blend
        def score_windows(stack, visible):
            return normalise(model.scores(stack), delta)
    scores = blended_scores(score_windows, occupancy, WINDOW, overlap=setting.overlap, margin=setting.margin)
    return normalise(scores, delta)


def tile_starts(length: int) -> list[int]:
    return list(range(0, length, WINDOW))


def tiled_scores(model, occupancy: np.ndarray) -> np.ndarray:
    """Raw A of non-overlapping WINDOW x WINDOW tiles, side by side, the
    tiles of one shape in one batch as ``blended_scores`` does (a last tile
    shorter than WINDOW is padded by the network)."""
    height, width = occupancy.shape
    scores = np.empty((height, width), dtype=np.float32)
    by_shape: dict[tuple[int, int], list[tuple[slice, slice]]] = {}
    for top in tile_starts(height):
        for left in tile_starts(width):
            place = (slice(top, top + WINDOW), slice(left, left + WINDOW))
            by_shape.setdefault(occupancy[place].shape, []).append(place)
    for places in by_shape.values():
        stack = np.stack([occupancy[place] for place in places]).astype(np.float32)
        for place, tile_scores in zip(places, model.scores(stack)):
            scores[place] = tile_scores
    return scores


def forward_passes(shape: tuple[int, int], setting: Setting) -> int:
    if setting.blend == "whole":
        return 1
    if setting.blend == "tiles":
        return len(tile_starts(shape[0])) * len(tile_starts(shape[1]))
    overlap = default_overlap(WINDOW) if setting.overlap is None else setting.overlap
    return len(window_starts(shape[0], WINDOW, overlap)) * len(window_starts(shape[1], WINDOW, overlap))


# --- seams ------------------------------------------------------------------

def boundary_pairs(length: int, setting: Setting) -> np.ndarray:
    """Bool (length - 1,): True where the pair of cells (i, i + 1) along an
    axis straddles a window boundary, i.e. where some window's blend weight
    (0 outside the window) leaves 0 or reaches 1 between i and i + 1; for
    ``tiles`` and ``whole`` the tile borders."""
    pairs = np.zeros(length - 1, dtype=bool)
    if setting.blend in ("whole", "tiles"):
        pairs[np.array(tile_starts(length)[1:]) - 1] = True
        return pairs
    for start, weights in zip(window_starts(length, WINDOW, setting.overlap),
                              axis_weights(length, WINDOW, setting.overlap, setting.margin)):
        full = np.zeros(length)
        full[start:start + len(weights)] = weights
        zero, one = full == 0, full == 1
        pairs |= (zero[1:] != zero[:-1]) | (one[1:] != one[:-1])
    return pairs


class SeamSums:
    """|P[i + 1] - P[i]| summed over all maps of a set, per axis (0: rows,
    1: columns), per patch phase (i mod patch size) and per kind of pair (at
    a window boundary or not).

    The network's output has a pattern of its own on the patch grid (|dP| is
    about a third lower between the 4th and 5th cell of each 8-cell patch
    than elsewhere), and a margin puts every boundary at one phase of that
    grid. So besides the plain ratio (boundary pairs against all other
    pairs), ``matched_ratio`` compares the boundary pairs with the other
    pairs at the same phase: exact here, where every window starts at a
    multiple of the patch size.
    """

    def __init__(self, patch: int):
        self.patch = patch
        self.sums = {axis: np.zeros((2, patch)) for axis in (0, 1)}  # [at boundary?][phase]
        self.counts = {axis: np.zeros((2, patch)) for axis in (0, 1)}

    def add(self, prob: np.ndarray, setting: Setting) -> None:
        for axis in (0, 1):
            steps = np.abs(np.diff(prob.astype(np.float64), axis=axis))
            steps = steps.sum(axis=1 - axis)  # one sum per pair position along ``axis``
            lines = prob.shape[1 - axis]
            at = boundary_pairs(prob.shape[axis], setting)
            phase = np.arange(len(at)) % self.patch
            for kind, where in ((1, at), (0, ~at)):
                np.add.at(self.sums[axis][kind], phase[where], steps[where])
                np.add.at(self.counts[axis][kind], phase[where], lines)

    def ratio(self, axis: int) -> float:
        sums, counts = self.sums[axis].sum(axis=1), self.counts[axis].sum(axis=1)
        return float((sums[1] / counts[1]) / (sums[0] / counts[0]))

    def matched_ratio(self, axis: int) -> float:
        sums, counts = self.sums[axis], self.counts[axis]
        elsewhere = sums[0] / np.maximum(counts[0], 1)  # mean |dP| off the boundaries, per phase
        return float(sums[1].sum() / (counts[1] * elsewhere).sum())


# --- one setting on one set of maps -----------------------------------------

def psnr(mse: float) -> float:
    return float(10 * np.log10(1 / mse)) if mse > 0 else float("inf")


def measure(model, maps: dict[str, np.ndarray], targets: dict, wholes: dict, setting: Setting) -> dict:
    """Every figure of one setting but its time."""
    squared, squared_whole, cells = 0.0, 0.0, 0
    per_map, seams = {}, SeamSums(model.config.patch_size)
    for name, occupancy in maps.items():
        prob = prob_map(model, occupancy, setting)
        error = (prob.astype(np.float64) - targets[name]) ** 2
        squared += error.sum()
        squared_whole += ((prob.astype(np.float64) - wholes[name]) ** 2).sum()
        cells += error.size
        per_map[name] = {"mse": float(error.mean()), "psnr": psnr(float(error.mean()))}
        seams.add(prob, setting)
    mse = squared / cells
    shapes = {occupancy.shape for occupancy in maps.values()}
    return {"setting": setting.name, "blend": setting.blend, "overlap": setting.overlap, "margin": setting.margin,
            "forward_passes_per_map": {f"{h}x{w}": forward_passes((h, w), setting) for h, w in sorted(shapes)},
            "mse": mse, "psnr": psnr(mse), "mse_vs_whole": squared_whole / cells,
            "seam_cols": seams.ratio(1), "seam_rows": seams.ratio(0),
            "seam_cols_phase_matched": seams.matched_ratio(1), "seam_rows_phase_matched": seams.matched_ratio(0),
            "per_map": per_map}


def times(model, maps: dict[str, np.ndarray], settings: list[Setting], repeats: int) -> dict[Setting, tuple]:
    """(wall, CPU) ms per map of each setting, each the best of ``repeats``;
    the settings take turns within each repeat, so a busy machine slows them
    alike. CPU time (all threads of this process) is the steadier figure
    where other work shares the machine."""
    best = {setting: (float("inf"), float("inf")) for setting in settings}
    for _ in range(repeats):
        for setting in settings:
            wall, cpu = time.perf_counter(), time.process_time()
            for occupancy in maps.values():
                prob_map(model, occupancy, setting)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            best[setting] = tuple(min(old, 1000 * new / len(maps)) for old, new in zip(best[setting], (wall, cpu)))
    return best


def run_set(model, maps: dict[str, np.ndarray], raw_settings: list[Setting], repeats: int,
            norm_settings=None) -> list[dict]:
    """Every setting on ``maps``; ``norm_settings`` None: chosen here, the
    best raw setting by PSNR and DEFAULT."""
    targets = {name: proximity_target(occupancy).astype(np.float64) for name, occupancy in maps.items()}
    wholes = {name: prob_map(model, occupancy, Setting("whole")).astype(np.float64)
              for name, occupancy in maps.items()}  # also the warm-up, not timed
    prob_map(model, next(iter(maps.values())), Setting("raw", *DEFAULT))
    settings = [Setting("whole")] + raw_settings + [Setting("tiles")]
    rows = {setting: measure(model, maps, targets, wholes, setting) for setting in settings}
    if norm_settings is None:
        best = max((setting for setting in raw_settings), key=lambda setting: rows[setting]["psnr"])
        norm_settings = sorted({Setting("norm", best.overlap, best.margin), Setting("norm", *DEFAULT)},
                               key=lambda s: (s.overlap, s.margin))
    rows.update({setting: measure(model, maps, targets, wholes, setting) for setting in norm_settings})
    for setting, (wall, cpu) in times(model, maps, list(rows), repeats).items():
        rows[setting].update(wall_ms_per_map=wall, cpu_ms_per_map=cpu)
    return sorted(rows.values(), key=lambda row: -row["psnr"])


# --- output -----------------------------------------------------------------

def table(rows: list[dict], names: list[str]) -> str:
    short = [name.split("_")[0].split("@")[0] for name in names]
    head = ("| setting | passes/map | PSNR vs R (dB) | MSE vs R | per map PSNR (" + " / ".join(short)
            + ") | MSE vs whole | seam cols | seam rows | seam cols, phase-matched | seam rows, phase-matched "
            "| wall ms/map | CPU ms/map |")
    lines = [head, "|" + "---|" * 12]
    for row in rows:
        passes = ", ".join(str(n) for n in row["forward_passes_per_map"].values())
        per_map = " / ".join(f"{row['per_map'][name]['psnr']:.2f}" for name in names)
        lines.append(f"| {row['setting']} | {passes} | {row['psnr']:.2f} | {row['mse']:.5f} | {per_map} "
                     f"| {row['mse_vs_whole']:.5f} | {row['seam_cols']:.2f} | {row['seam_rows']:.2f} "
                     f"| {row['seam_cols_phase_matched']:.2f} | {row['seam_rows_phase_matched']:.2f} "
                     f"| {row['wall_ms_per_map']:.0f} | {row['cpu_ms_per_map']:.0f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data" / "movingai",
                        help="folder with street/*.map and game/*/*.map (default: ../shared/data/movingai)")
    parser.add_argument("--game-crops", type=int, default=4,
                        help="256x256 game-map crops for the second set (0: none)")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per map and setting (best is kept)")
    parser.add_argument("--model", type=Path, help="model file (default: the bundled model)")
    parser.add_argument("--json", type=Path, help="write every figure to this file")
    args = parser.parse_args()
    street = street_maps(args.data) if (args.data / "street").is_dir() else {}
    if not street:
        print(f"skipped: no {SIDE}x{SIDE} MovingAI street maps in {args.data / 'street'} "
              "(give the MovingAI folder with --data)")
        return
    model = load_model(args.model)
    raw_settings = [Setting("raw", overlap, margin) for overlap in OVERLAPS for margin in margins(overlap)]
    report = {"model": model.info.get("model_path") if model.info else str(args.model), "engine": model.engine,
              "window": WINDOW, "machine": platform.processor() or platform.machine(),
              "cpus": os.cpu_count(), "python": platform.python_version(),
              "load_average_at_start": os.getloadavg()[0], "sets": {}}

    rows = run_set(model, street, raw_settings, args.repeats)
    names = list(street)
    print(f"## {len(street)} MovingAI street maps {SIDE}x{SIDE} ({', '.join(names)}), window {WINDOW}, "
          f"{model.engine} engine\n")
    print(table(rows, names))
    report["sets"]["street"] = {"maps": names, "rows": rows}

    crops = game_crops(args.data, args.game_crops) if args.game_crops > 0 and (args.data / "game").is_dir() else {}
    if crops:
        norm_settings = sorted({Setting(row["blend"], row["overlap"], row["margin"])
                                for row in rows if row["blend"] == "norm"}, key=lambda s: (s.overlap, s.margin))
        crop_rows = run_set(model, crops, raw_settings, args.repeats, norm_settings)
        print(f"\n## {len(crops)} game-map crops {SIDE}x{SIDE} ({', '.join(crops)}), norm settings as above\n")
        print(table(crop_rows, list(crops)))
        report["sets"]["game_crops"] = {"maps": list(crops), "rows": crop_rows}
    print("\nseam cols/rows: mean |dP| across window boundaries / elsewhere (1 = no seam); phase-matched: "
          f"against the other pairs at the same position in the model's {model.config.patch_size}-cell patch; "
          "whole: at the 64-cell tile borders. ms/map: best of "
          f"{args.repeats}, {report['cpus']} CPUs, CPU = all threads of the process; 1-min load average "
          f"{report['load_average_at_start']:.2f} at the start, {os.getloadavg()[0]:.2f} at the end.")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
