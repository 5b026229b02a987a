"""Many queries at once, on every core: :func:`plan_many` and
:meth:`Planner.plan_many <vikpath.planner.Planner.plan_many>`.

The queries are split into contiguous chunks, and each chunk is one call of
a compiled kernel (:func:`_plan_chunk`) that does, query after query, what
:func:`vikpath.plan` does: check the map and P and lay out the padded grid
(once per map; on one map the :class:`~vikpath.planner.Planner`'s own grid,
laid out once for every chunk and thread), check the start and goal,
search, trace the path, and measure it. The kernel releases the GIL, so a thread pool runs chunks on
every core at once, each thread with its own search workspace; Python only
hands out the chunks and turns each chunk's arrays into
:class:`~vikpath.planner.PlanResult` objects (with one compiled call per
chunk rather than a few per query, the GIL no longer serialises the
threads). Each query's search is timed inside the kernel
(:func:`vikpath.search.clock.monotonic_ns`).

A query the kernel finds wrong (its start on an obstacle, its goal off the
map, its map not 0/1, its P outside [0, 1]) runs again through
:class:`~vikpath.planner.Planner`, which names what is wrong: it becomes
that query's error result (:attr:`PlanResult.error
<vikpath.planner.PlanResult.error>`, with the message :func:`vikpath.plan`
would raise) and the others go on.
"""

from __future__ import annotations

import itertools
import os
import threading
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
from numba import njit

from .costmaps import check_border, cost_stack
from .errors import InputError
from .memory import check_plan_memory
from .observed import check_visible
from .occupancy import KERNEL_DTYPES, validate_occupancy
from .planner import (DEFAULT_CONNECTIVITY, DEFAULT_W_H, DEFAULT_W_O, DEFAULT_W_S, GEOMETRIC, TARGET,
                      LEARNED_BORDER_WIDTH, Planner, PlanResult, _query_result, check_connectivity, check_weight,
                      plan_settings, prob_array, prob_source)
from .query_kernel import NO_VALUES, plan_query
from .search.astar import search_query, search_states, state_slots
from .search.grid import STEP_LENGTHS, TURN_ANGLE, TURN_BOUND, _move_tables, prepare_into, zero_cost
from .search.workspace import default_workspace
from .values import check_int

#: Chunks per worker: enough that a slow chunk does not leave a core idle at
#: the end, few enough that handing them out costs nothing.
CHUNKS_PER_WORKER = 8
#: At most this many queries a chunk, so that a long batch's first results
#: come early (a query stream writes them while the threads plan on).
MAX_CHUNK_QUERIES = 64
#: At least this many map cells a chunk (queries x cells a map; 8 queries of
#: 64x64), so that handing a chunk to a thread (~0.1 ms) costs little beside
#: planning it: a batch too small for two such chunks runs in the calling thread.
MIN_CHUNK_CELLS = 1 << 15

# What the kernel says of a query: it ran, or what it found wrong (then
# Planner runs it again and names the fault).
_RAN, _BAD_MAP, _BAD_PROB, _BAD_START, _BAD_GOAL = 0, 1, 2, 3, 4


@njit(cache=True, inline="always")
def _padded_cell(x, y, height, width):
    """The padded flat cell of map point ``(x, y)``, or -1 outside the map."""
    if x < 0 or x >= width or y < 0 or y >= height:
        return -1
    return (y + 1) * (width + 2) + x + 1


@njit(cache=True, nogil=True)
def _plan_chunk(occupancy, prob_map, map_of, start_xy, goal_xy, w_h, w_o, w_s, w_bound, directional,
                prune_dominated, with_metrics, border_obstacle, offsets, move_rows, move_cols, corner_b,
                step_length, turn_angle, turn_bound, n_slots, prepared, passable, enter_cost, column_sq,
                zero, g, parent, stamp, generation, heap_items, heap_keys, heap_position):
    """Query i from ``start_xy[i]`` to ``goal_xy[i]`` on map ``map_of[i]`` of
    the ``occupancy`` and ``prob_map`` stacks, for every i, as
    :func:`vikpath.plan` does it (maps in any numeric dtype, checked here;
    ``map_of`` runs of equal values share one preparation; each query is
    :func:`~vikpath.query_kernel.plan_query`, or
    :func:`~vikpath.search.astar.search_query` without the metrics).

    ``passable``, ``enter_cost`` (padding ring zero) and ``column_sq`` are
    scratch of one map's shape, or with ``prepared`` map 0's own padded grid
    and column distances (a :class:`~vikpath.planner.Planner`'s, read only:
    every ``map_of`` is then 0); the rest are the search workspace's arrays.
    ``w_bound`` and ``prune_dominated`` are :func:`~vikpath.search.astar.search_query`'s.
    Returns ``(status, expanded, cost, length, latency_ns, path_bounds,
    values, reference_expanded, shortest, paths, generation)``: per query,
    ``paths[path_bounds[i, 0]:path_bounds[i, 1]]`` is its path (empty when
    none was found), ``values`` its six path metrics (``with_metrics``);
    ``generation`` is the workspace's last one.
    """
    n = start_xy.shape[0]
    height, width = occupancy.shape[1], occupancy.shape[2]
    status = np.zeros(n, dtype=np.int8)
    expanded = np.zeros(n, dtype=np.int64)
    cost = np.full(n, np.inf)
    length = np.full(n, np.inf)
    latency_ns = np.zeros(n, dtype=np.int64)
    path_bounds = np.zeros((n, 2), dtype=np.int64)
    n_metrics = len(NO_VALUES)
    values = np.zeros((n, n_metrics))
    reference_expanded = np.zeros(n, dtype=np.int64)
    shortest = np.full(n, np.inf)
    paths = np.empty((max(1024, min(n * (width + height), 1 << 20)), 2), dtype=np.int64)
    n_points = 0
    current = 0 if prepared else -1  # map 0 is laid out already
    map_status = _RAN
    columns_ready = prepared
    for i in range(n):
        m = map_of[i]
        if m != current:
            current = m
            bad, bad_prob = prepare_into(occupancy[m], prob_map[m], w_o, passable, enter_cost)
            map_status = _BAD_MAP if bad else (_BAD_PROB if bad_prob else _RAN)
            columns_ready = False
        path_bounds[i, 0] = path_bounds[i, 1] = n_points
        if map_status != _RAN:
            status[i] = map_status
            continue
        start = _padded_cell(start_xy[i, 0], start_xy[i, 1], height, width)
        if start < 0 or passable[start] == 0:
            status[i] = _BAD_START
            continue
        goal = _padded_cell(goal_xy[i, 0], goal_xy[i, 1], height, width)
        if goal < 0 or passable[goal] == 0:
            status[i] = _BAD_GOAL
            continue
        if with_metrics:
            (expanded[i], cost[i], path, latency_ns[i], length[i], measured, reference_expanded[i],
             shortest[i], generation) = plan_query(
                passable, enter_cost, height, width, offsets, move_rows, move_cols, corner_b, step_length,
                turn_angle, turn_bound, n_slots, start, goal, w_h, w_s, w_bound, directional, prune_dominated,
                column_sq, columns_ready, border_obstacle, prob_map[m], zero, g, parent, stamp, generation,
                heap_items, heap_keys, heap_position)
            if path.shape[0] > 0:
                columns_ready = True  # plan_query made them for the path it measured
                for k in range(n_metrics):
                    values[i, k] = measured[k]
        else:
            expanded[i], cost[i], path, latency_ns[i], length[i], generation = search_query(
                passable, enter_cost, height, width, offsets, move_rows, move_cols, corner_b, step_length,
                turn_angle, turn_bound, n_slots, start, goal, w_h, w_s, w_bound, directional, prune_dominated, g,
                parent, stamp, generation, heap_items, heap_keys, heap_position)
        points = path.shape[0]
        if points == 0:
            continue
        if n_points + points > paths.shape[0]:
            grown = np.empty((2 * (n_points + points), 2), dtype=np.int64)
            grown[:n_points] = paths[:n_points]
            paths = grown
        paths[n_points:n_points + points] = path
        n_points += points
        path_bounds[i, 1] = n_points
    return (status, expanded, cost, length, latency_ns, path_bounds, values, reference_expanded,
            shortest, paths[:n_points], generation)


class _Search(NamedTuple):
    """How every query of one batch is searched and measured."""

    w_h: float
    w_o: float
    w_s: float
    w_bound: float  # the turn bound's weight in h: w_s, or 0 for the paper's h0
    connectivity: int
    prune_dominated: bool
    border_obstacle: bool
    shape: tuple[int, int]  # (height, width) of every map


def _points(name: str, values, n: int | None) -> np.ndarray:
    array = np.asarray(values)
    if array.ndim != 2 or array.shape[1] != 2 or (n is not None and len(array) != n):
        wanted = "(N, 2)" if n is None else f"({n}, 2)"
        raise InputError(f"{name} must be an {wanted} array of (x, y), got shape {array.shape}")
    return array


def _integer_points(points: np.ndarray) -> np.ndarray:
    """``points`` as int64 for the kernel, with -1 (off the map: the query is
    then run again by :class:`Planner`, which names the fault) wherever a
    value is not a plain integer."""
    if points.dtype.kind in "iu":
        return points.astype(np.int64)  # values past int64 wrap negative: off the map
    if points.dtype.kind == "f":
        whole = np.isfinite(points) & (np.abs(points) < 2.0 ** 62) & (points == np.round(points))
        return np.where(whole, points, -1).astype(np.int64)
    return np.full(points.shape, -1, dtype=np.int64)  # bools, objects, strings: Planner decides


def _error_result(message: str, settings: dict) -> PlanResult:
    inf = float("inf")
    return PlanResult(False, None, inf, inf, 0, 0.0, {}, dict(settings), error=" ".join(message.split()))


def _learned_stack(occupancy: np.ndarray, model, border: str, visible: np.ndarray | None = None
                   ) -> tuple[np.ndarray, str, float, list]:
    """The learned P of every valid map of a stack in one batch: ``(P, label,
    ms per map, errors)`` with ``errors[i]`` the message for a bad map i (its
    P is then zeros and unused); ``visible``: the maps' visibility masks."""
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
        masks = None if visible is None else visible[good]
        if check_border(border):
            pad = LEARNED_BORDER_WIDTH
            batch = np.pad(batch, ((0, 0), (pad, pad), (pad, pad)), constant_values=1)
            masks = None if masks is None else np.pad(masks, ((0, 0), (pad, pad), (pad, pad)), constant_values=1)
            prob[good] = predict_prob_maps(network, batch, visible=masks)[:, pad:-pad, pad:-pad]
        else:
            prob[good] = predict_prob_maps(network, batch, visible=masks)
    elapsed_ms = (time.perf_counter() - began) * 1e3 / max(len(good), 1)
    info = model_attributes(network)
    label = f"model {Path(info.get('model_path', 'model')).name} sha256:{info['model_sha256'][:12]}"
    return prob, label, elapsed_ms, errors


def _validated_workers(workers) -> int:
    if workers is None:
        return min(2, os.cpu_count() or 1)
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")
    return workers


def plan_many(occupancy, starts, goals, *, prob_map=None, model=None, w_h: float = DEFAULT_W_H,
              w_o: float = DEFAULT_W_O, w_s: float = DEFAULT_W_S,
              connectivity: int = DEFAULT_CONNECTIVITY, with_metrics: bool = True,
              workers: int | None = None, border: str = "free",
              max_memory: int | None = None, robot_radius: float | None = None,
              clearance: float | None = None, visible=None) -> list[PlanResult]:
    """Plan query i from ``starts[i]`` to ``goals[i]`` for every i, on every core.

    ``occupancy``: one (H, W) map (every query on it: it and P are prepared
    once, as by :meth:`Planner.plan_many <vikpath.planner.Planner.plan_many>`)
    or an (N, H, W) stack (query i on map i). ``starts``, ``goals``:
    (N, 2) arrays of ``(x, y)``. ``prob_map``: as in :func:`vikpath.plan`
    (``None`` for the learned P, computed for the whole stack in one batch;
    ``"geometric"``; ``"target"``; or an array shaped like ``occupancy``).
    ``workers``: threads (default: up to 2 cores; 1 runs in this thread).
    ``max_memory``: bytes for the searches, one per thread (default: what
    is available; see :class:`~vikpath.planner.Planner`); ``robot_radius``
    and ``clearance`` as there. ``visible``: the visibility mask of a
    partly observed map, shaped like ``occupancy`` (one per map of a stack;
    :mod:`vikpath.observed`). The other options are :func:`vikpath.plan`'s.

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
    if occupancy.shape[-1] == 0 or occupancy.shape[-2] == 0:
        raise InputError(f"occupancy is empty (shape {occupancy.shape})")
    starts = _points("starts", starts, len(occupancy) if stack else None)
    goals = _points("goals", goals, len(starts))
    connectivity = check_connectivity(connectivity)
    w_h, w_o, w_s = (check_weight(name, value) for name, value in (("w_h", w_h), ("w_o", w_o), ("w_s", w_s)))
    check_border(border)
    workers = _validated_workers(workers)
    if model is not None and prob_map is not None:
        raise InputError("give either prob_map or model, not both")
    if isinstance(prob_map, str) and prob_map not in (GEOMETRIC, TARGET):
        raise InputError(f"prob_map must be an array, None, {GEOMETRIC!r} or {TARGET!r}, got {prob_map!r}")
    if max_memory is not None:
        max_memory = check_int(max_memory, "max_memory", low=1)
    options = dict(w_h=w_h, w_o=w_o, w_s=w_s, connectivity=connectivity, border=border, max_memory=max_memory,
                   robot_radius=robot_radius, clearance=clearance)
    if visible is not None:
        visible = check_visible(visible, occupancy.shape)
    if len(starts) == 0:
        return []
    check_plan_memory(*occupancy.shape[-2:], connectivity=connectivity, directional=w_s > 0.0,
                      cost=prob_source(prob_map),
                      with_metrics=with_metrics, max_memory=max_memory, copies=min(workers, len(starts)))
    if not stack:
        planner = Planner(occupancy, prob_map=prob_map, model=model, visible=visible, **options)
        chunks = _planner_chunks(planner, starts, goals, with_metrics, workers)
    else:
        chunks = _stack_chunks(occupancy, starts, goals, prob_map, model, options, with_metrics, workers, visible)
    return [result for chunk in chunks for result in chunk]


def planner_chunks(planner: Planner, starts, goals, *, with_metrics: bool = True,
                   workers: int | None = None) -> Iterator[list[PlanResult]]:
    """:meth:`Planner.plan_many <vikpath.planner.Planner.plan_many>`, lazily:
    the results chunk by chunk, in query order, each chunk as soon as it is
    done, while the threads plan the chunks after it
    (:mod:`vikpath.query_stream` writes each chunk's answers as they come)."""
    starts = _points("starts", starts, None)
    goals = _points("goals", goals, len(starts))
    return _planner_chunks(planner, starts, goals, with_metrics, _validated_workers(workers))


def _points_of(starts: np.ndarray, goals: np.ndarray):
    def points(i: int) -> tuple[tuple, tuple]:
        # Python scalars, so that a bad point is named as vikpath.plan names it
        return tuple(starts[i].tolist()), tuple(goals[i].tolist())

    return points


def _planner_chunks(planner: Planner, starts: np.ndarray, goals: np.ndarray, with_metrics: bool,
                    workers: int) -> Iterator[list[PlanResult]]:
    """The queries on ``planner``'s own padded grid (laid out once, shared by
    the threads read only), in query order."""
    n = len(starts)
    points = _points_of(starts, goals)
    grid = planner._grid
    column_sq = np.zeros((1, 1), dtype=np.float32)  # unused without the metrics (the dtype of column_dtype)
    if with_metrics:
        column_sq = planner._column_distances()

    def plan_alone(i: int) -> PlanResult:
        # this thread's workspace, not one the Planner may have been given: threads run this at once
        return planner.plan(*points(i), with_metrics=with_metrics, workspace=default_workspace())

    search = _Search(planner.w_h, planner.w_o, planner.w_s, planner._search_settings[2], planner.connectivity,
                     planner.prune_dominated, planner._walled, planner.occupancy.shape)
    run = _chunk_runner(
        search, chunk_maps=lambda first, stop: (planner.occupancy[None], planner.prob_map[None],
                                                np.zeros(stop - first, dtype=np.int64)),
        start_xy=_integer_points(starts), goal_xy=_integer_points(goals),
        prepared=(grid.passable, grid.enter_cost, column_sq), zero=planner._metrics_map[2],
        with_metrics=with_metrics, plan_alone=plan_alone, settings=planner._settings,
        prob_map_ms=planner.prob_map_ms)
    return _run_chunks(run, n, workers, planner.occupancy.size)


def _stack_chunks(occupancy: np.ndarray, starts: np.ndarray, goals: np.ndarray, prob_map, model,
                  options: dict, with_metrics: bool, workers: int,
                  visible: np.ndarray | None = None) -> Iterator[list[PlanResult]]:
    """Query i on map i of the stack, in query order."""
    border = options["border"]
    points = _points_of(starts, goals)
    learned, probs, prob_map_ms = None, None, 0.0
    if prob_map is None:
        learned = _learned_stack(occupancy, model, border, visible)
        probs, label, prob_map_ms = learned[0], learned[1], learned[2]
    elif isinstance(prob_map, str):
        label = prob_map  # computed chunk by chunk, on the threads
    else:
        probs = np.ascontiguousarray(prob_array(prob_map))
        if probs.shape != occupancy.shape:
            raise InputError(f"prob_map has shape {probs.shape}, the maps have shape {occupancy.shape}")
        label = "prob_map"
    w_h, w_o, w_s = float(options["w_h"]), float(options["w_o"]), float(options["w_s"])
    settings = plan_settings(w_h, w_o, w_s, options["connectivity"], label, border)
    maps = occupancy.view(np.uint8) if occupancy.dtype == np.bool_ else occupancy
    if maps.dtype not in KERNEL_DTYPES or options.get("robot_radius") or options.get("clearance") is not None \
            or visible is not None:
        # (with a robot radius, a clearance or a mask each map's own Planner lays out its grid and P)
        maps = None  # not for the kernel: every query goes through Planner, which refuses or converts it
    else:
        maps = np.ascontiguousarray(maps)

    def plan_alone(i: int) -> PlanResult:
        if learned is not None and learned[3][i] is not None:
            raise InputError(learned[3][i])
        planner = Planner(occupancy[i], prob_map=prob_map if probs is None else probs[i],
                          visible=None if visible is None else visible[i], **options)
        planner.prob_map_ms = prob_map_ms
        planner._settings["cost"] = label
        return planner.plan(*points(i), with_metrics=with_metrics)

    def chunk_maps(first: int, stop: int):
        chunk = maps[first:stop]
        chunk_probs = probs[first:stop] if probs is not None else cost_stack(chunk, prob_map, border=border)
        return chunk, chunk_probs, np.arange(stop - first)

    search = _Search(w_h, w_o, w_s, w_s, options["connectivity"], True, border == "obstacle", occupancy.shape[-2:])
    run = _chunk_runner(
        search, chunk_maps=None if maps is None else chunk_maps, start_xy=_integer_points(starts),
        goal_xy=_integer_points(goals), prepared=None, with_metrics=with_metrics, plan_alone=plan_alone,
        settings=settings, prob_map_ms=prob_map_ms)
    return _run_chunks(run, len(starts), workers, occupancy[0].size)


def _chunk_runner(search: _Search, *, chunk_maps, start_xy, goal_xy, prepared, with_metrics, plan_alone,
                  settings, prob_map_ms, zero=None):
    """The function that plans queries ``first`` to ``stop`` (one
    :func:`_plan_chunk` call, then its :class:`PlanResult` objects), on any
    thread (each with its own workspace).

    ``chunk_maps(first, stop)``: the chunk's ``(maps, probs, map_of)``, or
    ``None`` when no map is for the kernel (every query then goes to
    ``plan_alone``). ``prepared``: a Planner's ``(passable, enter_cost,
    column_sq)``, or ``None`` for maps each thread lays out in its scratch;
    ``zero``: its padded array of zeros (:func:`~vikpath.search.grid.zero_cost`),
    made here when not given. ``plan_alone(i)``: query i through :class:`Planner`, for a query the
    kernel found wrong (it raises the error that names the fault).
    """
    w_h, w_o, w_s, w_bound, connectivity, prune_dominated, border_obstacle, (height, width) = search
    directional = w_s > 0.0
    n_slots = state_slots(connectivity, directional)
    offsets, move_rows, move_cols, corner_b = _move_tables(connectivity, width + 2)
    n_cells = (height + 2) * (width + 2)
    if zero is None:
        zero = zero_cost(n_cells)

    def rerun(i: int) -> PlanResult:
        """Query i through Planner: its error result (the kernel found it wrong)."""
        try:
            return plan_alone(i)
        except InputError as error:
            return _error_result(str(error), settings)

    def run(bounds: tuple[int, int]) -> list[PlanResult]:
        first, stop = bounds
        if chunk_maps is None:
            return [rerun(i) for i in range(first, stop)]
        ws = default_workspace()  # one per thread
        generation = ws.begin(search_states(n_cells, connectivity, directional))
        passable, enter_cost, column_sq = prepared or ws.map_buffers(height, width)
        maps, probs, map_of = chunk_maps(first, stop)
        (status, expanded, cost, length, latency_ns, path_bounds, values, reference_expanded, shortest,
         paths, ws.generation) = _plan_chunk(
            maps, probs, map_of, start_xy[first:stop], goal_xy[first:stop], w_h, w_o, w_s, w_bound,
            directional, prune_dominated, with_metrics, border_obstacle, offsets, move_rows, move_cols,
            corner_b, STEP_LENGTHS[connectivity], TURN_ANGLE, TURN_BOUND[connectivity], n_slots,
            prepared is not None, passable, enter_cost, column_sq, zero, ws.g, ws.parent_move, ws.stamp,
            generation, ws.heap_items, ws.heap_keys, ws.heap_position)
        # Python numbers, as Planner.plan returns them
        expanded, cost, length, latency_ns = expanded.tolist(), cost.tolist(), length.tolist(), latency_ns.tolist()
        values, reference_expanded, shortest = values.tolist(), reference_expanded.tolist(), shortest.tolist()
        answers = []
        for k, (ran, (a, b)) in enumerate(zip(status.tolist(), path_bounds.tolist())):
            if ran != _RAN:
                answers.append(rerun(first + k))
                continue
            answers.append(_query_result(expanded[k], cost[k], paths[a:b], latency_ns[k], length[k], values[k],
                                         reference_expanded[k], shortest[k], with_metrics, prob_map_ms,
                                         settings.copy()))
        return answers

    return run


def _run_chunks(run, n: int, workers: int, cells: int) -> Iterator[list[PlanResult]]:
    """``run`` over contiguous chunks of the ``n`` queries on maps of
    ``cells`` cells, on ``workers`` threads, this one among them: the
    chunks' results in query order, lazily (see :class:`_SharedChunks`)."""
    if n == 0:
        return
    wanted = 1 if workers == 1 else min(workers * CHUNKS_PER_WORKER, n // max(1, MIN_CHUNK_CELLS // cells))
    n_chunks = min(n, max(wanted, 1, -(-n // MAX_CHUNK_QUERIES)))
    chunks = [(k * n // n_chunks, (k + 1) * n // n_chunks) for k in range(n_chunks)]
    if workers == 1 or n_chunks == 1:
        yield from map(run, chunks)
    else:
        yield from _SharedChunks(run, chunks, helpers=workers - 1)


class _SharedChunks:
    """Chunks planned by the thread that iterates over them and by
    ``helpers`` threads of the kept pool, each thread taking the next chunk
    nobody has taken; iterating gives their results in chunk order.

    Taking a chunk is one ``next`` on a shared counter (atomic under the
    GIL), so only the helpers' start costs a thread hand-off (~0.1 ms here),
    not every chunk. While the next result in order is not ready, the
    iterating thread plans chunks further on; once none is left, it waits.
    A chunk's exception is raised where its results would come.
    """

    def __init__(self, run, chunks: list[tuple[int, int]], *, helpers: int) -> None:
        self._run = run
        self._chunks = chunks
        self._taken = itertools.count()
        self._results: list = [None] * len(chunks)  # (True, results) or (False, exception)
        self._ready = [threading.Event() for _ in chunks]
        self._stopped = False
        pool = _thread_pool(helpers)
        for _ in range(helpers):
            pool.submit(self._help)

    def _take_one(self) -> bool:
        """Plan the next chunk nobody has taken; False when none is left."""
        k = next(self._taken)
        if k >= len(self._chunks) or self._stopped:
            return False
        try:
            self._results[k] = (True, self._run(self._chunks[k]))
        except Exception as error:  # raised in its place (KeyboardInterrupt is not an Exception)
            self._results[k] = (False, error)
        self._ready[k].set()
        return True

    def _help(self) -> None:
        while self._take_one():
            pass

    def __iter__(self) -> Iterator[list[PlanResult]]:
        try:
            for k, ready in enumerate(self._ready):
                while not ready.is_set():
                    if not self._take_one():
                        ready.wait()  # a helper has it
                ok, value = self._results[k]
                self._results[k] = None
                if not ok:
                    raise value
                yield value
        finally:
            self._stopped = True  # the caller stopped early: the helpers take no more


_pools: dict[int, ThreadPoolExecutor] = {}
if hasattr(os, "register_at_fork"):  # (not on Windows, which has no fork)
    os.register_at_fork(after_in_child=_pools.clear)  # a forked child inherits the pools, not their threads


def _thread_pool(workers: int) -> ThreadPoolExecutor:
    """The process's pool of ``workers`` threads, made on first use and kept:
    its threads keep their search workspaces (:func:`default_workspace`)
    between calls, where new threads would pay each time for new ones."""
    pool = _pools.get(workers)
    if pool is None:
        pool = _pools.setdefault(workers, ThreadPoolExecutor(max_workers=workers, thread_name_prefix="vikpath"))
    return pool
