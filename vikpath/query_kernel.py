"""One planned query in one compiled call: :func:`search_query`, :func:`plan_query`.

:meth:`vikpath.Planner.plan`, the one-call :func:`vikpath.plan` and the
chunks of :func:`vikpath.plan_many` all answer a query the same way, on a
map already laid out for the kernels (:mod:`vikpath.search.grid`): the
search and its path, timed (:func:`search_query`), then, with the metrics,
the path metrics and the standard A* they compare with
(:func:`plan_query`, through :func:`vikpath.metrics.query_metrics_kernel`).
Doing it in one compiled call spares the Python between the steps (a
dispatch of two dozen arguments costs ~3 µs, a tenth of a 64x64 search),
and it releases the GIL throughout.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .metrics import path_length, query_metrics_kernel
from .search.astar import _search_and_trace
from .search.clock import monotonic_ns
from .search.grid import column_distances_into
from .search.workspace import GENERATION_LIMIT

#: What :func:`plan_query` returns for the metrics of a query with no path.
NO_VALUES = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit(cache=True, nogil=True, inline="always")
def next_generation(generation, stamp):
    """The workspace's next generation, from compiled code (as
    :meth:`SearchWorkspace.begin <vikpath.search.workspace.SearchWorkspace.begin>`
    does it in Python): the stamps are cleared when the counter would overflow."""
    generation += 1
    if generation == GENERATION_LIMIT:
        stamp[:] = 0
        generation = 1
    return generation


@njit(cache=True, nogil=True)
def search_query(passable, enter_cost, height, width, offsets, move_rows, move_cols, corner_b, step_length,
                 turn_angle, turn_bound, n_slots, start, goal, w_h, w_s, w_bound, directional,
                 prune_dominated, g, parent, stamp, generation, heap_items, heap_keys, heap_position):
    """Search from padded cell ``start`` to ``goal`` (both free, trusted),
    timed. The search's arguments are :func:`vikpath.search.astar.search`'s
    (``w_bound``: the turn bound's weight, ``w_s`` or 0); ``generation``:
    the workspace's current one (the caller has made room for the search's
    states), the search takes the next. Returns ``(expanded, cost, path,
    latency_ns, length, generation)``: ``latency_ns`` the search and its path
    alone (-1 where the platform has no clock, see
    :mod:`vikpath.search.clock`), ``length`` the path's (inf when none was
    found), the workspace's last generation.
    """
    generation = next_generation(generation, stamp)
    began = monotonic_ns()
    expanded, cost, path = _search_and_trace(
        passable, enter_cost, width + 2, offsets, move_rows, move_cols, move_cols, corner_b, step_length,
        turn_angle, turn_bound, start, goal, w_h, w_s, w_bound, directional, prune_dominated, g, parent,
        stamp, generation, heap_items, heap_keys, heap_position, n_slots)
    ended = monotonic_ns()
    latency_ns = ended - began if began >= 0 else -1
    length = path_length(path) if path.shape[0] > 0 else np.inf
    return expanded, cost, path, latency_ns, length, generation


# Not search_query with a flag: with the metrics' code in the same compiled
# function the search itself ran 4-8% slower (measured on the 64x64 bench
# maps), so a query without metrics calls search_query alone.
@njit(cache=True, nogil=True)
def plan_query(passable, enter_cost, height, width, offsets, move_rows, move_cols, corner_b, step_length,
               turn_angle, turn_bound, n_slots, start, goal, w_h, w_s, w_bound, directional,
               prune_dominated, column_sq, columns_ready, border_obstacle, prob_map, zero_cost, g,
               parent, stamp, generation, heap_items, heap_keys, heap_position):
    """:func:`search_query`, then, when a path is found, its metrics.

    ``column_sq``: the map's column distances
    (:func:`vikpath.search.grid.column_distances`), made here first unless
    ``columns_ready``. Returns ``(expanded, cost, path, latency_ns, length,
    values, reference_expanded, shortest, generation)``: ``values`` the six
    :data:`~vikpath.metrics.PATH_METRICS`, ``reference_expanded`` and
    ``shortest`` the standard A*'s expansions and path length (zeros, 0 and
    inf when no path was found).
    """
    expanded, cost, path, latency_ns, length, generation = search_query(
        passable, enter_cost, height, width, offsets, move_rows, move_cols, corner_b, step_length,
        turn_angle, turn_bound, n_slots, start, goal, w_h, w_s, w_bound, directional, prune_dominated,
        g, parent, stamp, generation, heap_items, heap_keys, heap_position)
    if path.shape[0] == 0:
        return expanded, cost, path, latency_ns, length, NO_VALUES, 0, np.inf, generation
    if not columns_ready:
        column_distances_into(passable, height, width, border_obstacle, column_sq)
    generation = next_generation(generation, stamp)
    values, reference_expanded, shortest = query_metrics_kernel(
        path, column_sq, border_obstacle, prob_map, passable, zero_cost, width + 2, offsets, move_rows,
        move_cols, move_cols, corner_b, step_length, turn_angle, turn_bound, start, goal, g, parent,
        stamp, generation, heap_items, heap_keys, heap_position)
    return expanded, cost, path, latency_ns, length, values, reference_expanded, shortest, generation
