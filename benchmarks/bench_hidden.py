"""Partly observed maps: what the learned P infers where the map is not
observed, against every P of the observed map (docs/observed.md).

For each map store (e.g. the City and Game crops of ``vikpath prepare city``
and ``vikpath prepare game``), its first ``--queries`` test tasks and their
maps, with the masks ``vikpath eval --hide`` draws (seeded group masks
hiding ``--hide`` of each map's cells, start and goal observed):

1. P against the whole map's R(I): PSNR in dB (the mean over the maps of
   each map's PSNR), for
   - ``learned, told``: ``predict_prob_maps(visible=)``, what ``vikpath plan
     --visible`` / ``--unknown infer`` use;
   - ``learned, told, raw``: the same network output before the clip to
     what the observed cells prove (``bounded_by_known``);
   - ``learned, not told``: the model on the observed map as if it were whole;
   - ``R(I) of the observed map`` and ``geometric P of the observed map``;
   and the fully observed maps' learned P, for reference.
2. ``vikpath eval --hide`` with VikPath on each P (the ``hidden`` group) and
   standard A*: paths through a hidden obstacle (%), success, length ratio
   to the whole map's shortest path, clearance on the whole map; and the
   told P's share of paths through a hidden obstacle as a ratio of the best
   P of the observed map, in the same run; and, driving each path with a
   range sensor of ``--sensor`` cells and replanning (``--sensor``), the
   goals reached, the driven length ratio and the replans.

``--figure PNG`` also draws a wall of a map with a stretch of it hidden:
the map, what is observed, and P told and not told.

    python benchmarks/bench_hidden.py city.h5 game.h5 --queries 300
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vikpath.costs.costmaps import geometric_prob_map, proximity_target  # noqa: E402
from vikpath.evaluate.aggregate import summarize  # noqa: E402
from vikpath.evaluate.runner import hidden_masks, load_split_tasks, run_evaluation  # noqa: E402
from vikpath.model.inference import load_model, normalise, predict_prob_maps  # noqa: E402


def psnr(prob: np.ndarray, truth: np.ndarray) -> float:
    error = ((prob - truth) ** 2).reshape(len(prob), -1).mean(axis=1)
    return float(np.mean(10 * np.log10(1 / np.maximum(error, 1e-10))))


def prob_rows(model, maps: np.ndarray, visible: np.ndarray) -> dict[str, float]:
    truth = np.stack([proximity_target(m) for m in maps])
    observed = maps * visible
    raw = normalise(model.scores(observed.astype(np.float32), visible.astype(np.float32)), model.config.delta)
    return {
        "learned, told": psnr(predict_prob_maps(model, maps, visible=visible), truth),
        "learned, told, raw (no clip)": psnr(raw, truth),
        "learned, not told": psnr(predict_prob_maps(model, observed), truth),
        "R(I) of the observed map": psnr(np.stack([proximity_target(m) for m in observed]), truth),
        "geometric P of the observed map": psnr(np.stack([geometric_prob_map(m) for m in observed]), truth),
        "learned, fully observed maps": psnr(predict_prob_maps(model, maps), truth),
    }


def plan_rows(store: str, queries: int, hide: tuple[float, float], model_path, sensor: float) -> dict:
    result = run_evaluation(store, planner_names=["vikpath", "vikpath-blind", "vikpath-target",
                                                  "vikpath-geometric", "astar"],
                            hide=hide, limit=queries, progress=False, model_path=model_path,
                            use_model=model_path is not None, sensor=sensor)
    return summarize(result.rows)


def draw_figure(model, path: Path) -> None:
    """A wall with an 8-cell stretch hidden, and what each P makes of it."""
    from PIL import Image, ImageDraw

    occupancy = np.zeros((64, 64), dtype=np.uint8)
    occupancy[30:33, :] = 1
    occupancy[10:54, 12:14] = 1
    visible = np.ones_like(occupancy)
    visible[28:36, 28:36] = 0
    visible[18:26, 8:18] = 0
    observed = occupancy * visible
    told = predict_prob_maps(model, occupancy, visible=visible)
    blind = predict_prob_maps(model, observed)
    scale = 5

    def panel(grey: np.ndarray, hidden: np.ndarray | None = None) -> Image.Image:
        rgb = np.repeat((grey * 255).astype(np.uint8)[:, :, None], 3, axis=2)
        if hidden is not None:
            rgb[hidden] = (rgb[hidden] * 0.5 + np.array([0, 40, 120])).astype(np.uint8)
        return Image.fromarray(rgb).resize((64 * scale, 64 * scale), Image.NEAREST)

    hidden = visible == 0
    panels = [("whole map", panel(occupancy.astype(float))),
              ("observed (blue: unknown)", panel(observed.astype(float), hidden)),
              ("learned P, told the mask", panel(told)),
              ("learned P, not told", panel(blind))]
    sheet = Image.new("RGB", (len(panels) * (64 * scale + 10), 64 * scale + 24), "white")
    draw = ImageDraw.Draw(sheet)
    for index, (title, image) in enumerate(panels):
        left = index * (64 * scale + 10)
        sheet.paste(image, (left, 24))
        draw.text((left + 4, 5), title, fill="black")
    sheet.save(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("stores", nargs="+", help="map stores with a test split (e.g. city.h5 game.h5)")
    parser.add_argument("--queries", type=int, default=300, help="first N test tasks of each store (default 300)")
    parser.add_argument("--hide", type=float, nargs=2, default=(0.25, 0.30), metavar=("LOW", "HIGH"),
                        help="share of each map's cells hidden (default 0.25 0.30)")
    parser.add_argument("--model", default=None, help="model file (default: the bundled model)")
    parser.add_argument("--sensor", type=float, default=4.0, help="the drives' sensor radius in cells (default 4)")
    parser.add_argument("--figure", type=Path, default=None, help="also draw the hidden-wall figure here")
    args = parser.parse_args()
    model = load_model(args.model)
    report = {}
    for store in args.stores:
        maps, tasks = load_split_tasks(store, "test")
        used = np.unique(tasks[:args.queries, 0])
        visible = hidden_masks(maps, tasks, tuple(args.hide))[used]  # eval's masks: every task's points observed
        report[store] = {"psnr_db": prob_rows(model, maps[used].astype(np.uint8), visible),
                         "hidden_share": float(1 - visible.mean()),
                         "plans": plan_rows(store, args.queries, tuple(args.hide), args.model, args.sensor)}
        plans = report[store]["plans"]
        best_observed = min(plans[name]["through_hidden"] for name in ("vikpath-blind", "vikpath-target",
                                                                       "vikpath-geometric"))
        report[store]["through_hidden_ratio"] = plans["vikpath"]["through_hidden"] / best_observed
        print(f"\n{store}: {len(used)} maps, {report[store]['hidden_share']:.1%} of the cells hidden")
        for name, value in report[store]["psnr_db"].items():
            print(f"  P vs R(I) of the whole map  {name:34s} {value:6.2f} dB")
        print(f"  {'planner':18s} {'through hidden %':>16s} {'success %':>9s} {'length ratio':>12s} "
              f"{'clearance':>9s} {'turns':>6s} {'reached %':>9s} {'driven ratio':>12s} {'replans':>7s}")
        for name, entry in plans.items():
            print(f"  {name:18s} {entry['through_hidden']:16.2f} {entry['success_rate']:9.2f} "
                  f"{entry['length_ratio']:12.4f} {entry['average_obstacle_distance']:9.3f} {entry['turns']:6.2f} "
                  f"{entry['reached']:9.2f} {entry['driven_ratio']:12.4f} {entry['replans']:7.2f}")
        print(f"  paths through a hidden obstacle, told / best P of the observed map: "
              f"{report[store]['through_hidden_ratio']:.3f}")
    if args.figure is not None:
        draw_figure(model, args.figure)
        print(f"\nwrote {args.figure}")
    print(json.dumps(report, indent=1, default=float))


if __name__ == "__main__":
    main()
