"""One planned query in one compiled call: :func:`plan_query`.

:meth:`vikpath.Planner.plan`, the one-call :func:`vikpath.plan` and the
chunks of :func:`vikpath.plan_many` all answer a query the same way, on a
map already laid out for the kernels (:mod:`vikpath.search.grid`): the
search and its path, timed (:func:`vikpath.search.astar.search_query`),
then, with the metrics, the path metrics and the standard A* they compare
with (:func:`plan_query`). Doing it in one compiled call spares the Python
between the steps (a dispatch of two dozen arguments costs ~3 µs, a tenth
of a 64x64 search), and it releases the GIL throughout.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .astar import search_query
from .grid import column_distances_into
from .path_metrics import path_values_kernel

#: What :func:`plan_query` returns for the metrics of a query with no path.
NO_VALUES = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # one per metrics.PATH_METRICS


# Not search_query with a flag: with the metrics' code in the same compiled
# function the search itself ran 4-8% slower (measured on the 64x64 bench
# maps), so a query without metrics calls search_query alone.
@njit(cache=True, nogil=True)
def plan_query(passable, enter_cost, height, width, offsets, move_rows, move_cols, corner_b, step_length,
               turn_angle, turn_bound, n_slots, start, goal, w_h, w_s, w_bound, directional,
               prune_dominated, column_sq, columns_ready, border_obstacle, prob_map, zero_cost, g,
               parent, stamp, generation, heap_items, heap_keys, heap_position):
    """:func:`~vikpath.search.astar.search_query`, then, when a path is
    found, its metrics and the standard A* they compare with (cell states,
    ``w_h = 1``, ``zero_cost`` as the entry cost: the exploration reduction
    and the length ratio).

    ``column_sq``: the map's column distances
    (:func:`vikpath.search.grid.column_distances`), made here first unless
    ``columns_ready``. Returns ``(expanded, cost, path, latency_ns, length,
    values, reference_expanded, shortest, generation)``: ``values`` the
    :data:`~vikpath.search.path_metrics.PATH_METRICS`, ``reference_expanded`` and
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
    values = path_values_kernel(path, column_sq, border_obstacle, prob_map)
    # The reference through the same search_query, not a second compiled
    # caller of the search (see search_query). np.int64 and np.bool_: literal
    # constants would compile search_query again for Literal argument types.
    reference_expanded, _, _, _, shortest, generation = search_query(
        passable, zero_cost, height, width, offsets, move_rows, move_cols, corner_b, step_length, turn_angle,
        turn_bound, np.int64(1), start, goal, 1.0, 0.0, 0.0, np.bool_(False), np.bool_(True), g, parent,
        stamp, generation, heap_items, heap_keys, heap_position)
    return expanded, cost, path, latency_ns, length, values, reference_expanded, shortest, generation
