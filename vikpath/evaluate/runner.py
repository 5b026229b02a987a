"""``vikpath eval``: check the inputs, pick P, split the work, run it on
every core, and collect one row per (query, planner) plus the settings that
produced them.

Order of events in :func:`run_evaluation`:

1. read the split's maps and tasks, check every task (bad ones are named);
2. keep this shard's tasks (``--shard I/N``: the I-th of N contiguous blocks);
3. get the learned P: a P store, a model, the bundled model, or none (then
   the planners that need it are skipped when they came from a group like
   ``all``, and refused when named);
4. cut the tasks into chunks and run :func:`vikpath.evaluate.queries.evaluate_chunk`
   on a process pool, with a progress bar;
5. with ``figure_count`` N, the workers also send back the paths of the
   first N tasks (and only those), kept with their maps and P as
   :class:`~vikpath.evaluate.figures.FigureQuery` for ``--figures``.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..baselines.planners import LearnedBaseline, make_planner
from ..core.defaults import default_workers
from ..core.errors import InputError
from ..core.numbers import parse_int
from ..core.version import __version__
from ..io.store import file_sha256, read_attributes, read_maps, read_tasks
from .exploration import MIN_SENSOR_RADIUS
from .figures import FigureQuery
from .learned_p import model_prob_maps
from .queries import Chunk, evaluate_chunk


@dataclass
class EvaluationResult:
    """Per-query rows (dicts with :data:`~vikpath.evaluate.queries.ROW_COLUMNS`)
    and the settings every output records."""

    rows: list[dict]
    settings: dict
    warnings: list[str] = field(default_factory=list)
    #: The first ``figure_count`` queries with every planner's path (task order).
    figure_queries: list[FigureQuery] = field(default_factory=list)


@dataclass(frozen=True)
class ShardSpec:
    """``--shard I/N``: the I-th (0-based) of N contiguous blocks of tasks."""

    index: int
    count: int

    @classmethod
    def parse(cls, text: str) -> ShardSpec:
        left, sep, right = text.partition("/")
        try:
            index, count = parse_int(left, "--shard"), parse_int(right, "--shard")
        except InputError:
            index = count = -1
        if not sep or count < 1 or not 0 <= index < count:
            raise InputError(f"bad --shard {text!r}: expected I/N with 0 <= I < N, e.g. 0/4")
        return cls(index, count)

    def select(self, n_tasks: int) -> np.ndarray:
        return np.array_split(np.arange(n_tasks), self.count)[self.index]

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"


def load_split_tasks(data_path, split: str) -> tuple[np.ndarray, np.ndarray]:
    """The maps and the checked tasks (int64) of one split of a map store."""
    maps = read_maps(data_path, split)
    tasks = read_tasks(data_path, split).astype(np.int64)
    if len(tasks) == 0:
        raise InputError(f"{data_path}: split {split!r} holds no tasks")
    check_tasks(tasks, maps, f"{data_path} split {split!r}")
    return maps, tasks


def check_tasks(tasks: np.ndarray, maps: np.ndarray, where: str) -> None:
    """Every task's map index in range and start and goal on free cells, or
    :class:`InputError` naming the first bad task."""
    n, height, width = maps.shape
    bad = np.flatnonzero((tasks[:, 0] < 0) | (tasks[:, 0] >= n))
    if bad.size:
        raise InputError(f"{where}: task {bad[0]} has map_index {tasks[bad[0], 0]}, "
                         f"the split holds {n} maps")
    for label, cx, cy in (("start", 1, 2), ("goal", 3, 4)):
        x, y = tasks[:, cx], tasks[:, cy]
        outside = np.flatnonzero((x < 0) | (x >= width) | (y < 0) | (y >= height))
        if outside.size:
            k = outside[0]
            raise InputError(f"{where}: task {k} {label} ({x[k]}, {y[k]}) is outside the "
                             f"{width}x{height} maps")
        blocked = np.flatnonzero(maps[tasks[:, 0], y, x] != 0)
        if blocked.size:
            k = blocked[0]
            raise InputError(f"{where}: task {k} {label} ({x[k]}, {y[k]}) is on an obstacle "
                             f"of map {tasks[k, 0]}")


def load_prob_store(path, split: str, maps: np.ndarray) -> np.ndarray:
    """The split's P from a P store, checked against the maps."""
    from ..io.store import read_prob_maps

    prob = read_prob_maps(path, split)
    if prob.shape != maps.shape:
        raise InputError(f"{path}: split {split!r} P has shape {prob.shape}, "
                         f"the maps have shape {maps.shape}")
    if not np.all(np.isfinite(prob)) or prob.min() < 0 or prob.max() > 1:
        raise InputError(f"{path}: P values must be finite and in [0, 1]")
    return prob.astype(np.float32)


def hidden_masks(maps: np.ndarray, tasks: np.ndarray, ratio: tuple[float, float], *, seed: int = 39) -> np.ndarray:
    """``--hide``: a visibility mask per map (uint8, 1 = observed), group masks
    as in training (:func:`vikpath.model.masking.group_mask`) hiding a share
    of the cells drawn from ``ratio``; every task's start and goal stay
    observed. Map i's mask is drawn from (seed, i) alone, so shards, limits
    and planners all see the same masks."""
    from ..model.masking import group_mask

    _, height, width = maps.shape
    masks = np.stack([group_mask(height, width, np.random.default_rng([seed, index]), ratio=ratio)
                      for index in range(len(maps))])
    masks[tasks[:, 0], tasks[:, 2], tasks[:, 1]] = 1
    masks[tasks[:, 0], tasks[:, 4], tasks[:, 3]] = 1
    return masks


def bundled_model_available() -> bool:
    """Whether the package ships a Vision Kansformer (then it is the default P)."""
    try:
        from ..model.inference import bundled_model_path
    except ImportError:
        return False
    return bundled_model_path().is_file()


def _chunks(task_ids, tasks, maps, prob, planner_specs, n_chunks,
            keep_paths: frozenset = frozenset(), border: str = "free", visible=None, blind=None,
            explore=None) -> list[Chunk]:
    """Contiguous runs of tasks, each with only the maps it needs."""
    chunks = []
    for part in np.array_split(np.arange(len(task_ids)), n_chunks):
        if part.size == 0:
            continue
        map_ids, local = np.unique(tasks[part, 0], return_inverse=True)
        local_tasks = tasks[part].copy()
        local_tasks[:, 0] = local
        chunks.append(Chunk(task_ids[part], local_tasks, maps[map_ids], map_ids,
                            None if prob is None else prob[map_ids], planner_specs,
                            keep_paths & frozenset(int(t) for t in task_ids[part]), border,
                            None if visible is None else visible[map_ids],
                            None if blind is None else blind[map_ids], explore))
    return chunks


def _warm_up(planner_specs) -> None:
    """Compile (or load from cache) every kernel once in this process, so
    forked workers inherit them instead of each loading them."""
    occupancy = np.zeros((3, 3), dtype=np.uint8)
    prob = np.zeros((1, 3, 3), dtype=np.float32)
    evaluate_chunk(Chunk(np.array([0]), np.array([[0, 0, 0, 2, 2]]), occupancy[None],
                         np.array([0]), prob, planner_specs))


def run_evaluation(data_path, *, split: str = "test", planner_names: list[str],
                   explicit_names: set[str] | None = None, overrides: dict | None = None,
                   probmap_path=None, model_path=None, use_model: bool = False,
                   shard: ShardSpec | None = None, workers: int | None = None,
                   limit: int | None = None, progress: bool = True,
                   figure_count: int = 0, border: str = "free", hide: tuple[float, float] | None = None,
                   seed: int = 39, sensor: float | None = None) -> EvaluationResult:
    """Evaluate ``planner_names`` on the ``split`` tasks of the map store ``data_path``.

    ``explicit_names``: planners the user named (not via a group); those are
    an error, not a skip, when they need a learned P and there is none.
    ``use_model``: take P from ``model_path`` (``None`` = bundled model).
    ``figure_count``: keep the paths of the first that many evaluated tasks
    in ``figure_queries`` (the other paths are not kept).
    ``border``: what lies outside the maps, ``free`` (the paper's convention)
    or ``obstacle`` (for the obstacle distance, the metrics, the geometric P,
    R(I) and a P the model computes here; a P store is used as it is).
    ``hide`` (LOW, HIGH): partly observed maps. Each map hides a share of
    its cells drawn from [LOW, HIGH] (:func:`hidden_masks`, seeded by
    ``seed``); every planner plans on the observed map, the learned P is
    inferred told which cells are hidden (``vikpath-blind``: not told), and
    the paths are scored on the whole map, with ``through_hidden``.
    ``sensor`` (cells; needs ``hide``): each answer is also driven,
    replanning as a robot with a range sensor of that radius sees the map
    (:mod:`vikpath.evaluate.exploration`): ``reached``, ``driven_ratio``
    and ``replans``.
    """
    from ..costs.costmaps import check_border

    check_border(border)
    overrides = overrides or {}
    explicit_names = set(planner_names) if explicit_names is None else explicit_names
    planners = [make_planner(name, **overrides.get(name, {})) for name in planner_names]
    for name in overrides:
        if name not in planner_names:
            raise InputError(f"--set names planner {name!r}, which is not in --planners")

    maps, tasks = load_split_tasks(data_path, split)
    task_ids = np.arange(len(tasks))
    if shard is not None:
        task_ids = shard.select(len(tasks))
    if limit is not None:
        if limit < 1:
            raise InputError(f"--limit must be >= 1, got {limit}")
        task_ids = task_ids[:limit]
    if len(task_ids) == 0:
        raise InputError(f"shard {shard} of {len(tasks)} tasks is empty; use fewer shards")

    settings: dict = {"vikpath_version": __version__, "data": str(data_path),
                      "data_sha256": file_sha256(data_path), "split": split,
                      "n_tasks_in_split": int(len(tasks)), "n_tasks": int(len(task_ids)),
                      "shard": None if shard is None else str(shard),
                      "first_task": int(task_ids[0]), "last_task": int(task_ids[-1]),
                      "border": border}
    warnings: list[str] = []
    for planner in list(planners):  # e.g. a learned baseline whose weights are not there
        reason = planner.unavailable_reason()
        if reason is None:
            continue
        if planner.name in explicit_names:
            raise InputError(f"planner {planner.name!r} cannot run: {reason}")
        warnings.append(f"skipped {planner.name}: {reason}")
        planners.remove(planner)
    visible = blind = None
    if sensor is not None and (hide is None or not MIN_SENSOR_RADIUS <= sensor <= max(maps.shape[1:])):
        raise InputError("--sensor needs --hide (it drives on the partly observed maps)" if hide is None else
                         f"--sensor must be a radius in cells in [{MIN_SENSOR_RADIUS:g}, {max(maps.shape[1:])}] "
                         f"(the robot must see the next cell before it moves there), got {sensor:g}")
    if hide is not None:
        low, high = hide
        if not 0.0 <= low <= high < 1.0:
            given = f"{low:g}" if low == high else f"{low:g},{high:g}"  # --hide 0.3 is (0.3, 0.3)
            raise InputError(f"--hide must be a share of the cells in [0, 1), or LOW,HIGH with LOW <= HIGH, "
                             f"got {given}")
        if probmap_path is not None:
            raise InputError("--hide infers P from the observed maps: it takes --model (or the bundled "
                             "model), not a --probmap made of the whole maps")
        visible = hidden_masks(maps, tasks, hide, seed=seed)
        settings["hide"] = {"ratio": [low, high], "seed": seed, "masks": "group rectangles, sides 4-16 cells",
                            "hidden_share": float(1.0 - visible.mean()), "sensor_cells": sensor}
    needed = any(p.needs_learned_p for p in planners)
    prob, p_settings = _learned_p(probmap_path, model_path, use_model, split, maps, needed=needed,
                                  border=border, visible=visible)
    if visible is not None and prob is not None and any(p.params.get("p") == "blind" for p in planners):
        blind, _ = model_prob_maps(model_path, maps * visible, border=border)
    settings["learned_p"] = p_settings
    if prob is None:
        missing = [p.name for p in planners if p.needs_learned_p]
        named = [name for name in missing if name in explicit_names]
        if named:
            raise InputError(f"planner {named[0]!r} needs a learned P: pass --probmap P.h5 or "
                             "--model MODEL.pt (no bundled model is available yet)")
        if missing:
            warnings.append(f"skipped {', '.join(missing)}: no learned P "
                            "(pass --probmap or --model)")
            planners = [p for p in planners if not p.needs_learned_p]
    if not planners:
        raise InputError("no planner left to run")
    settings["cost_metric_p"] = ("geometric (no learned P)" if prob is None
                                 else "learned" if p_settings["source"] in ("probmap", "model")
                                 else p_settings["source"])
    settings["planners"] = {p.name: p.params for p in planners}
    settings["planner_weights"] = {p.name: {"file": str(p.weights_file()),
                                            "sha256": file_sha256(p.weights_file())}
                                   for p in planners if isinstance(p, LearnedBaseline)}
    settings["skipped"] = warnings

    planner_specs = tuple((p.name, p.params) for p in planners)
    workers = workers or default_workers()
    settings["workers"] = workers
    n_chunks = 1 if workers == 1 else min(len(task_ids), workers * 16)
    figure_ids = [int(t) for t in task_ids[:max(figure_count, 0)]]
    explore = None if sensor is None else (float(sensor), model_path, prob is not None)
    chunks = _chunks(task_ids, tasks[task_ids], maps, prob, planner_specs, n_chunks,
                     frozenset(figure_ids), border, visible, blind, explore)
    rows = _run_chunks(chunks, workers, progress, len(task_ids), planner_specs)
    paths = {(row["task"], row["planner"]): row.pop("path") for row in rows if "path" in row}
    figures = [_figure_query(task, tasks[task], maps, prob, [p.name for p in planners], paths, border, visible)
               for task in figure_ids]
    return EvaluationResult(rows, settings, warnings, figures)


def _figure_query(task, task_row, maps, prob, names, paths, border: str = "free", visible=None) -> FigureQuery:
    """One figure query: its map, the P the evaluation used (the geometric P
    when it had no learned P, as the planners' metrics), and every path."""
    from ..costs.costmaps import geometric_prob_map

    m, sx, sy, gx, gy = (int(v) for v in task_row)
    p = geometric_prob_map(maps[m], border=border) if prob is None else prob[m].astype(np.float64)
    return FigureQuery(task=task, map_index=m, occupancy=maps[m], prob_map=p, start=(sx, sy),
                       goal=(gx, gy), paths={name: paths[(task, name)] for name in names},
                       visible=None if visible is None else visible[m])


def _learned_p(probmap_path, model_path, use_model, split, maps, *, needed: bool, border: str = "free",
               visible=None):
    if probmap_path is not None and use_model:
        raise InputError("give either --probmap or --model, not both")
    if probmap_path == "geometric":  # a stand-in for the learned P, labelled as such
        from ..costs.costmaps import geometric_prob_map

        prob = np.stack([geometric_prob_map(m, border=border) for m in maps]).astype(np.float32)
        return prob, {"source": "geometric stand-in (not a learned P)", "file": None,
                      "sha256": None, "p_inference_ms_per_map": None}
    if probmap_path is not None:
        prob = load_prob_store(probmap_path, split, maps)
        made_by = read_attributes(probmap_path)  # vikpath probmap records its model there
        return prob, {"source": "probmap", "file": str(probmap_path),
                      "sha256": file_sha256(probmap_path),
                      "model_sha256": made_by.get("model_sha256"), "model_path": made_by.get("model_path"),
                      "p_inference_ms_per_map": None}
    if use_model or (needed and bundled_model_available()):
        prob, timing = model_prob_maps(model_path, maps if visible is None else maps * visible, border=border,
                                       visible=visible)
        return prob, {"source": "model", "file": str(model_path) if model_path else "bundled",
                      "sha256": file_sha256(model_path) if model_path else None, **timing}
    return None, {"source": "none"}


def _run_chunks(chunks, workers, progress, n_tasks, planner_specs) -> list[dict]:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    bar = Progress(TextColumn("evaluating"), BarColumn(), MofNCompleteColumn(), TextColumn("queries"),
                   TimeRemainingColumn(), console=Console(stderr=True), disable=not progress,
                   transient=True)
    rows: list[dict] = []
    with bar:
        job = bar.add_task("eval", total=n_tasks)
        if workers == 1:
            for chunk in chunks:
                rows.extend(evaluate_chunk(chunk))
                bar.advance(job, len(chunk.task_ids))
        else:
            _warm_up(planner_specs)
            context = multiprocessing.get_context("fork")
            with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
                # map() keeps chunk order, so rows come back in task order.
                for chunk, chunk_rows in zip(chunks, pool.map(evaluate_chunk, chunks)):
                    rows.extend(chunk_rows)
                    bar.advance(job, len(chunk.task_ids))
    return rows
