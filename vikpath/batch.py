"""Many queries at once, on every core: :func:`plan_many`.

The search, the per-map preparation and the metrics are numba kernels that
release the GIL (``nogil=True``), so a thread pool runs them side by side;
each thread has its own search workspace. Queries are split into contiguous
chunks, one thread per chunk at a time, and the results come back in query
order. A query that cannot run (its start on an obstacle, its goal off the
map, its map not 0/1...) becomes that query's error result
(:attr:`PlanResult.error <vikpath.planner.PlanResult.error>`, with the
message :func:`vikpath.plan` would raise) and the others go on.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .costmaps import check_border
from .errors import InputError
from .occupancy import validate_occupancy
from .planner import (DEFAULT_CONNECTIVITY, DEFAULT_W_H, DEFAULT_W_O, DEFAULT_W_S, GEOMETRIC, TARGET,
                      LEARNED_BORDER_WIDTH, Planner, PlanResult, _check_weight, plan_settings)
from .search.workspace import SearchWorkspace

#: Chunks per worker: enough that a slow chunk does not leave a core idle at
#: the end, few enough that handing them out costs nothing.
CHUNKS_PER_WORKER = 8


def _points(name: str, values, n: int | None) -> np.ndarray:
    array = np.asarray(values)
    if array.ndim != 2 or array.shape[1] != 2 or (n is not None and len(array) != n):
        wanted = "(N, 2)" if n is None else f"({n}, 2)"
        raise InputError(f"{name} must be an {wanted} array of (x, y), got shape {array.shape}")
    return array


def _error_result(message: str, settings: dict) -> PlanResult:
    inf = float("inf")
    return PlanResult(False, None, inf, inf, 0, 0.0, {}, dict(settings), error=" ".join(message.split()))


def _learned_stack(occupancy: np.ndarray, model, border: str) -> tuple[np.ndarray, str, float, list]:
    """The learned P of every valid map of a stack in one batch: ``(P, label,
    ms per map, errors)`` with ``errors[i]`` the message for a bad map i (its
    P is then zeros and unused)."""
    from .model.inference import load_model, model_attributes, predict_prob_maps
    import time
    from pathlib import Path

    errors: list[str | None] = []
    maps = np.zeros(occupancy.shape, dtype=np.uint8)
    for i, one in enumerate(occupancy):
        try:
            maps[i] = validate_occupancy(one)
            errors.append(None)
        except InputError as error:
            errors.append(str(error))
    network = load_model(model)
    good = [i for i, error in enumerate(errors) if error is None]
    prob = np.zeros(occupancy.shape, dtype=np.float64)
    began = time.perf_counter()
    if good:
        batch = maps[good]
        if check_border(border):
            pad = LEARNED_BORDER_WIDTH
            batch = np.pad(batch, ((0, 0), (pad, pad), (pad, pad)), constant_values=1)
            prob[good] = predict_prob_maps(network, batch)[:, pad:-pad, pad:-pad]
        else:
            prob[good] = predict_prob_maps(network, batch)
    elapsed_ms = (time.perf_counter() - began) * 1e3 / max(len(good), 1)
    info = model_attributes(network)
    label = f"model {Path(info.get('model_path', 'model')).name} sha256:{info['model_sha256'][:12]}"
    return prob, label, elapsed_ms, errors


def plan_many(occupancy, starts, goals, *, prob_map=None, model=None, w_h: float = DEFAULT_W_H,
              w_o: float = DEFAULT_W_O, w_s: float = DEFAULT_W_S,
              connectivity: int = DEFAULT_CONNECTIVITY, with_metrics: bool = True,
              workers: int | None = None, border: str = "free") -> list[PlanResult]:
    """Plan query i from ``starts[i]`` to ``goals[i]`` for every i, on every core.

    ``occupancy``: one (H, W) map (every query on it: it and P are prepared
    once) or an (N, H, W) stack (query i on map i). ``starts``, ``goals``:
    (N, 2) arrays of ``(x, y)``. ``prob_map``: as in :func:`vikpath.plan`
    (``None`` for the learned P, computed for the whole stack in one batch;
    ``"geometric"``; ``"target"``; or an array shaped like ``occupancy``).
    ``workers``: threads (default: up to 2 cores; 1 runs in this thread).
    The other options are :func:`vikpath.plan`'s.

    Returns one :class:`~vikpath.planner.PlanResult` per query, in query
    order, each equal to what :func:`vikpath.plan` gives for it (timings
    aside). A query :func:`vikpath.plan` would refuse with an
    :class:`InputError` gets a result with that message in ``error``;
    arguments that concern every query (the shapes, the weights,
    ``connectivity``, ``border``, a single map or its P) raise it.
    """
    occupancy = np.asarray(occupancy)
    if occupancy.ndim not in (2, 3):
        raise InputError(f"occupancy must be one (H, W) map or an (N, H, W) stack, got shape {occupancy.shape}")
    stack = occupancy.ndim == 3
    starts = _points("starts", starts, len(occupancy) if stack else None)
    goals = _points("goals", goals, len(starts))
    if connectivity not in (4, 8):
        raise InputError(f"connectivity must be 4 or 8, got {connectivity!r}")
    for name, value in (("w_h", w_h), ("w_o", w_o), ("w_s", w_s)):
        _check_weight(name, value)
    check_border(border)
    if workers is None:
        workers = min(2, os.cpu_count() or 1)
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")
    if model is not None and prob_map is not None:
        raise InputError("give either prob_map or model, not both")
    if isinstance(prob_map, str) and prob_map not in (GEOMETRIC, TARGET):
        raise InputError(f"prob_map must be an array, None, {GEOMETRIC!r} or {TARGET!r}, got {prob_map!r}")
    options = dict(w_h=w_h, w_o=w_o, w_s=w_s, connectivity=connectivity, border=border)
    n = len(starts)
    if n == 0:
        return []
    # Python scalars, so that a bad point is named as vikpath.plan names it
    starts = [tuple(point) for point in starts.tolist()]
    goals = [tuple(point) for point in goals.tolist()]

    local = threading.local()

    def workspace() -> SearchWorkspace:
        if not hasattr(local, "workspace"):
            local.workspace = SearchWorkspace()
        return local.workspace

    if not stack:
        planner = Planner(occupancy, prob_map=prob_map, model=model, **options)
        settings = planner.settings

        def run(indices) -> list[PlanResult]:
            ws = workspace()
            answers = []
            for i in indices:
                try:
                    answers.append(planner.plan(starts[i], goals[i], with_metrics=with_metrics, workspace=ws))
                except InputError as error:
                    answers.append(_error_result(str(error), settings))
            return answers
    else:
        learned = None
        if isinstance(prob_map, str) or prob_map is None:
            per_map = [prob_map] * n
            if prob_map is None:
                learned = _learned_stack(occupancy, model, border)
                per_map = learned[0]
        else:
            per_map = np.asarray(prob_map)
            if per_map.shape != occupancy.shape:
                raise InputError(f"prob_map has shape {per_map.shape}, the maps have shape {occupancy.shape}")
        label = learned[1] if learned else (prob_map if isinstance(prob_map, str) else "prob_map")
        settings = plan_settings(float(w_h), float(w_o), float(w_s), connectivity, label, border)

        def run(indices) -> list[PlanResult]:
            ws = workspace()
            answers = []
            for i in indices:
                try:
                    if learned is not None and learned[3][i] is not None:
                        raise InputError(learned[3][i])
                    planner = Planner(occupancy[i], prob_map=per_map[i], workspace=ws, **options)
                    if learned is not None:
                        planner.cost_source = learned[1]
                        planner.prob_map_ms = learned[2]
                        planner._settings["cost"] = learned[1]
                    answers.append(planner.plan(starts[i], goals[i], with_metrics=with_metrics))
                except InputError as error:
                    answers.append(_error_result(str(error), settings))
            return answers

    if workers == 1 or n == 1:
        return run(range(n))
    chunks = [chunk for chunk in np.array_split(np.arange(n), workers * CHUNKS_PER_WORKER) if chunk.size]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        results = []
        for answers in pool.map(run, chunks):  # map keeps chunk order
            results.extend(answers)
    return results
