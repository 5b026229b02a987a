"""Goal-facing neighbourhood, dynamically weighted A* (the ``fdw-astar`` baseline).

A reconstruction of Han et al. 2023's five-neighbourhood dynamic weighted A*
(we have not found their exact formulas; docs/baselines.md):

- *goal-facing neighbourhood*: from a cell, only the moves whose direction
  has a non-negative dot product with the vector to the goal are tried (on
  an 8-connected grid with the goal straight along a move direction that is
  the five-neighbourhood; on a 4-connected grid two or three moves). When
  none of those is open, all moves are tried, so dead ends can be left;
- *dynamic weight*: ``f = g + w(n)·h(n)`` with ``w(n) = 1 + ε·h(n)/h(start)``:
  greedy far from the goal, plain A* near it.

The pruning can still strand the search (every goal-facing move of every open
cell leads into explored ground); :func:`dynamic_weighted_search` then runs
the unpruned search with the same weights, and says it did.

Cell states, unit-or-sqrt(2) steps plus ``grid.enter_cost``; the open list,
workspace, heuristic and path trace are the shared ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..search.astar import grid_heuristic, trace_path
from ..search.grid import STEP_LENGTH, SearchGrid, open_move
from ..search.heap import open_pop, open_push, open_start
from ..search.workspace import SearchWorkspace, default_workspace


@dataclass(frozen=True)
class DynamicWeightedOutcome:
    """Like :class:`vikpath.search.astar.SearchOutcome`; ``expanded`` adds up
    both runs when ``fell_back`` (the pruned search failed and the unpruned
    one was run)."""

    found: bool
    path: np.ndarray | None
    cost: float
    expanded: int
    fell_back: bool


@njit(cache=True, _nrt=False)  # allocates nothing; see astar._search_kernel for why
def _fdw_kernel(passable, enter_cost, row_stride, offsets, corner_a, corner_b, move_dx, move_dy,
                step_length, start, goal, epsilon, goal_facing_only, use,
                g, parent, stamp, generation, heap_items, heap_keys, heap_position):
    """Returns ``(goal cell or -1, expanded)``. ``use``: scratch, one bool per move."""
    n_moves = offsets.shape[0]
    octile = n_moves == 8
    goal_row = goal // row_stride
    goal_col = goal - goal_row * row_stride
    h_start = grid_heuristic(start, goal_row, goal_col, row_stride, octile)
    scale = epsilon / h_start if h_start > 0 else 0.0

    stamp[start] = generation
    g[start] = 0.0
    parent[start] = -1
    heap_position[start] = -1
    size, depth = open_start(heap_items, heap_keys, heap_position, start,
                             (1.0 + scale * h_start) * h_start)
    consistent = epsilon == 0.0  # a dynamic weight makes f fall towards the goal
    expanded = 0
    while size > 0 or depth > 0:
        cell, f_here, size, depth = open_pop(heap_items, heap_keys, heap_position, size, depth)
        expanded += 1
        if cell == goal:
            return cell, expanded
        row = cell // row_stride
        to_goal_x = goal_col - (cell - row * row_stride)
        to_goal_y = goal_row - row
        any_facing = False
        for move in range(n_moves):
            facing = move_dx[move] * to_goal_x + move_dy[move] * to_goal_y >= 0
            use[move] = (facing or not goal_facing_only) and open_move(
                passable, cell, move, offsets, corner_a, corner_b)
            any_facing = any_facing or use[move]
        if not any_facing:  # a dead end towards the goal: allow every open move
            for move in range(n_moves):
                use[move] = open_move(passable, cell, move, offsets, corner_a, corner_b)
        for move in range(n_moves):
            if not use[move]:
                continue
            nbr = cell + offsets[move]
            tentative = g[cell] + step_length[move] + enter_cost[nbr]
            if stamp[nbr] != generation:
                stamp[nbr] = generation
                g[nbr] = np.inf
                heap_position[nbr] = -1
            if tentative < g[nbr]:
                g[nbr] = tentative
                parent[nbr] = cell
                h = grid_heuristic(nbr, goal_row, goal_col, row_stride, octile)
                f = tentative + (1.0 + scale * h) * h
                size, depth = open_push(heap_items, heap_keys, heap_position, size, depth,
                                        nbr, f, f_here if consistent else -np.inf)
    return -1, expanded


def dynamic_weighted_search(grid: SearchGrid, start: tuple[int, int], goal: tuple[int, int], *,
                            epsilon: float = 1.0, goal_facing_only: bool = True,
                            workspace: SearchWorkspace | None = None) -> DynamicWeightedOutcome:
    """FDW-A* on ``grid`` from ``start`` to ``goal`` (``(x, y)``, trusted)."""
    ws = workspace if workspace is not None else default_workspace()
    total_expanded = 0
    passes = (True, False) if goal_facing_only else (False,)
    for pruned in passes:
        generation = ws.begin(grid.passable.shape[0])
        goal_cell, expanded = _fdw_kernel(
            grid.passable, grid.enter_cost, grid.row_stride, grid.offsets, grid.corner_a,
            grid.corner_b, grid.move_cols, grid.move_rows, STEP_LENGTH, grid.cell(start),
            grid.cell(goal), float(epsilon), pruned, np.zeros(grid.n_moves, dtype=np.bool_),
            ws.g, ws.parent, ws.stamp, generation,
            ws.heap_items, ws.heap_keys, ws.heap_position)
        total_expanded += int(expanded)
        if goal_cell >= 0:
            path = trace_path(ws.parent, goal_cell, 1, grid.row_stride)
            return DynamicWeightedOutcome(True, path, float(ws.g[goal_cell]),
                                          total_expanded, fell_back=goal_facing_only and not pruned)
    return DynamicWeightedOutcome(False, None, float("inf"), total_expanded,
                                  fell_back=goal_facing_only)
