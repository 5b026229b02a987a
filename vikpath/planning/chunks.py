"""The chunk engine: many queries at once, on every core, for
:func:`vikpath.plan_many` (:mod:`vikpath.planning.api`) and
:meth:`Planner.plan_many <vikpath.planning.planner.Planner.plan_many>`. It is
handed a search layout (:class:`ChunkSearch`), the maps of each chunk and
a function that plans one query alone; it never imports the Planner.

The queries are split into contiguous chunks, and each chunk is one call of
a compiled kernel (:func:`_plan_chunk`) that does, query after query, what
:func:`vikpath.plan` does: check the map and P and lay out the padded grid
(once per map; on one map the :class:`~vikpath.planning.planner.Planner`'s own grid,
laid out once for every chunk and thread), check the start and goal,
search, trace the path, and measure it. The kernel releases the GIL, so a thread pool runs chunks on
every core at once, each thread with its own search workspace; Python only
hands out the chunks and turns each chunk's arrays into
:class:`~vikpath.planning.result.PlanResult` objects (with one compiled call per
chunk rather than a few per query, the GIL no longer serialises the
threads). Each query's search is timed inside the kernel
(:func:`vikpath.search.clock.monotonic_ns`).

A query the kernel finds wrong (its start on an obstacle, its goal off the
map, its map not 0/1, its P outside [0, 1]) runs again through
:class:`~vikpath.planning.planner.Planner`, which names what is wrong: it becomes
that query's error result (:attr:`PlanResult.error
<vikpath.planning.result.PlanResult.error>`, with the message :func:`vikpath.plan`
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

from ..core.errors import InputError, one_line
from ..search.astar import search_query, search_states, state_slots
from ..search.grid import STEP_LENGTHS, TURN_ANGLE, TURN_BOUND, move_tables, prepare_into, zero_cost
from ..search.query import NO_VALUES, plan_query
from ..search.workspace import default_workspace
from .result import PlanResult, query_result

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
    :func:`~vikpath.search.query.plan_query`, or
    :func:`~vikpath.search.astar.search_query` without the metrics).

    ``passable``, ``enter_cost`` (padding ring zero) and ``column_sq`` are
    scratch of one map's shape, or with ``prepared`` map 0's own padded grid
    and column distances (a :class:`~vikpath.planning.planner.Planner`'s, read only:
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


class ChunkSearch(NamedTuple):
    """How every query of one batch is searched and measured."""

    w_h: float
    w_o: float
    w_s: float
    w_bound: float  # the turn bound's weight in h: w_s, or 0 for the paper's h0
    connectivity: int
    prune_dominated: bool
    border_obstacle: bool
    shape: tuple[int, int]  # (height, width) of every map


def check_points(name: str, values, n: int | None) -> np.ndarray:
    array = np.asarray(values)
    if array.ndim != 2 or array.shape[1] != 2 or (n is not None and len(array) != n):
        wanted = "(N, 2)" if n is None else f"({n}, 2)"
        raise InputError(f"{name} must be an {wanted} array of (x, y), got shape {array.shape}")
    return array


def integer_points(points: np.ndarray) -> np.ndarray:
    """``points`` as int64 for the kernel, with -1 (off the map: the query is
    then run again by :class:`Planner`, which names the fault) wherever a
    value is not a plain integer."""
    if points.dtype.kind in "iu":
        return points.astype(np.int64)  # values past int64 wrap negative: off the map
    if points.dtype.kind == "f":
        whole = np.isfinite(points) & (np.abs(points) < 2.0 ** 62) & (points == np.round(points))
        return np.where(whole, points, -1).astype(np.int64)
    return np.full(points.shape, -1, dtype=np.int64)  # bools, objects, strings: Planner decides


def error_result(message: str, settings: dict) -> PlanResult:
    inf = float("inf")
    return PlanResult(False, None, inf, inf, 0, 0.0, {}, dict(settings), error=one_line(message))


def points_of(starts: np.ndarray, goals: np.ndarray):
    def points(i: int) -> tuple[tuple, tuple]:
        # Python scalars, so that a bad point is named as vikpath.plan names it
        return tuple(starts[i].tolist()), tuple(goals[i].tolist())

    return points


def chunk_runner(search: ChunkSearch, *, chunk_maps, start_xy, goal_xy, prepared, with_metrics, plan_alone,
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
    offsets, move_rows, move_cols, corner_b = move_tables(connectivity, width + 2)
    n_cells = (height + 2) * (width + 2)
    if zero is None:
        zero = zero_cost(n_cells)

    def rerun(i: int) -> PlanResult:
        """Query i through Planner: its error result (the kernel found it wrong)."""
        try:
            return plan_alone(i)
        except InputError as error:
            return error_result(str(error), settings)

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
            answers.append(query_result(expanded[k], cost[k], paths[a:b], latency_ns[k], length[k], values[k],
                                         reference_expanded[k], shortest[k], with_metrics, prob_map_ms,
                                         settings.copy()))
        return answers

    return run


def run_chunks(run, n: int, workers: int, cells: int) -> Iterator[list[PlanResult]]:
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

