"""Jump Point Search on 4-connected grids, with a safety term in the priority.

This is the search half of the ``jps-safe`` baseline (docs/baselines.md);
the inflation of obstacles is done by the caller, which hands in a grid whose
``passable`` already has the inflated cells blocked.

4-connected JPS (as in PathFinding.js's "never move diagonally" finder):

- a *horizontal* jump runs along a row and stops at the goal or at a cell
  with a forced neighbour: a free cell above (below) it whose counterpart
  above (below) the previous cell is blocked;
- a *vertical* jump runs along a column and stops at the goal, at a forced
  neighbour (left/right, mirrored), or at any cell from which a horizontal
  jump (either way) finds a jump point, because that is where the path may
  have to turn;
- at a jump point every direction but straight back is tried.

All steps cost 1, so ``g`` is the Manhattan length travelled. The priority of
a jump point ``n`` is ``g + h + k_s·max(0, r_s - d(n))`` with ``h`` Manhattan
and ``d`` the obstacle distance: the extra term pushes jump points close to
obstacles back in the queue. It is not part of ``g``, so returned costs stay
path lengths (optimal ones when ``k_s = 0``).

States are cells (one slot each) and reuse the shared heap and workspace.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..search.astar import trace_path
from ..search.grid import SearchGrid
from ..search.heap import heap_pop, heap_push_or_decrease, heap_start
from ..search.workspace import SearchWorkspace, default_workspace


@dataclass(frozen=True)
class JumpOutcome:
    """What :func:`jump_point_search` returns: like
    :class:`vikpath.search.astar.SearchOutcome`, plus ``scanned``, the cells
    the jumps stepped over (``expanded`` counts jump points taken off the
    open list)."""

    found: bool
    path: np.ndarray | None
    cost: float
    expanded: int
    scanned: int


@njit(cache=True)
def _jump_horizontal(passable, cell, step, row_stride, goal):
    """Jump from ``cell`` along ``step`` (+1 or -1); returns (jump point or -1, cells scanned)."""
    scanned = 0
    previous = cell
    current = cell + step
    while passable[current]:
        scanned += 1
        if current == goal:
            return current, scanned
        if ((passable[current - row_stride] and not passable[previous - row_stride])
                or (passable[current + row_stride] and not passable[previous + row_stride])):
            return current, scanned
        previous = current
        current += step
    return -1, scanned


@njit(cache=True)
def _jump_vertical(passable, cell, step, row_stride, goal):
    """Jump from ``cell`` along ``step`` (+/- row_stride); returns (jump point or -1, cells scanned)."""
    scanned = 0
    previous = cell
    current = cell + step
    while passable[current]:
        scanned += 1
        if current == goal:
            return current, scanned
        if ((passable[current - 1] and not passable[previous - 1])
                or (passable[current + 1] and not passable[previous + 1])):
            return current, scanned
        for side in (1, -1):
            found, side_scanned = _jump_horizontal(passable, current, side, row_stride, goal)
            scanned += side_scanned
            if found >= 0:
                return current, scanned
        previous = current
        current += step
    return -1, scanned


@njit(cache=True, inline="always")
def _manhattan(a, b, row_stride):
    row_a = a // row_stride
    row_b = b // row_stride
    return float(abs(row_a - row_b) + abs((a - row_a * row_stride) - (b - row_b * row_stride)))


@njit(cache=True, _nrt=False)  # allocates nothing; see astar._search_kernel for why
def _jps_kernel(passable, distance, row_stride, steps, start, goal, safety_radius, safety_weight,
                g, parent, stamp, generation, heap_items, heap_keys, heap_position):
    """Returns ``(goal_cell or -1, jump points expanded, cells scanned)``.
    ``steps``: the flat offsets of the moves E, S, W, N."""
    stamp[start] = generation
    g[start] = 0.0
    parent[start] = -1
    size = heap_start(heap_items, heap_keys, heap_position, start, _manhattan(start, goal, row_stride))
    expanded = 0
    scanned = 0
    while size > 0:
        cell, size = heap_pop(heap_items, heap_keys, heap_position, size)
        expanded += 1
        if cell == goal:
            return cell, expanded, scanned
        back = 0
        if parent[cell] >= 0:  # the step that led here, reversed: not worth jumping back
            delta = parent[cell] - cell
            if abs(delta) < row_stride:
                back = 1 if delta > 0 else -1
            else:
                back = row_stride if delta > 0 else -row_stride
        for k in range(4):
            step = steps[k]
            if step == back:
                continue
            if k % 2 == 0:
                jump, jump_scanned = _jump_horizontal(passable, cell, step, row_stride, goal)
            else:
                jump, jump_scanned = _jump_vertical(passable, cell, step, row_stride, goal)
            scanned += jump_scanned
            if jump < 0:
                continue
            tentative = g[cell] + _manhattan(cell, jump, row_stride)
            if stamp[jump] != generation:
                stamp[jump] = generation
                g[jump] = np.inf
                heap_position[jump] = -1
            if tentative < g[jump]:
                g[jump] = tentative
                parent[jump] = cell
                safety = safety_weight * max(0.0, safety_radius - distance[jump])
                f = tentative + _manhattan(jump, goal, row_stride) + safety
                size = heap_push_or_decrease(heap_items, heap_keys, heap_position, size,
                                             heap_position[jump] >= 0, jump, f)
    return -1, expanded, scanned


@njit(cache=True)
def _fill_segments(jump_points):
    """Every ``(x, y)`` from the first jump point to the last, along the
    straight (axis-aligned) segments between consecutive ones."""
    n = jump_points.shape[0]
    total = 1
    for i in range(n - 1):
        total += (abs(jump_points[i + 1, 0] - jump_points[i, 0])
                  + abs(jump_points[i + 1, 1] - jump_points[i, 1]))
    path = np.empty((total, 2), dtype=np.int64)
    path[0] = jump_points[0]
    k = 1
    for i in range(n - 1):
        x, y = jump_points[i, 0], jump_points[i, 1]
        dx = np.sign(jump_points[i + 1, 0] - x)
        dy = np.sign(jump_points[i + 1, 1] - y)
        while x != jump_points[i + 1, 0] or y != jump_points[i + 1, 1]:
            x += dx
            y += dy
            path[k, 0] = x
            path[k, 1] = y
            k += 1
    return path


def padded_distance(grid: SearchGrid, distance: np.ndarray) -> np.ndarray:
    """``distance`` (H, W) laid out like ``grid.passable`` (the padding reads 0)."""
    padded = np.zeros((grid.height + 2, grid.row_stride), dtype=np.float64)
    padded[1:-1, 1:-1] = distance
    return padded.ravel()


def jump_point_search(grid: SearchGrid, distance_flat: np.ndarray, start: tuple[int, int],
                      goal: tuple[int, int], *, safety_radius: float = 2.0,
                      safety_weight: float = 1.0,
                      workspace: SearchWorkspace | None = None) -> JumpOutcome:
    """4-connected JPS on ``grid`` from ``start`` to ``goal`` (``(x, y)``, trusted).

    ``distance_flat`` is :func:`padded_distance` of the obstacle distance; the
    priority adds ``safety_weight·max(0, safety_radius - d)`` at each jump
    point. ``grid.connectivity`` must be 4; ``enter_cost`` is ignored.
    """
    if grid.connectivity != 4:
        raise ValueError("jump_point_search works on 4-connected grids only")
    ws = workspace if workspace is not None else default_workspace()
    generation = ws.begin(grid.passable.shape[0])
    goal_cell, expanded, scanned = _jps_kernel(
        grid.passable, distance_flat, grid.row_stride, grid.offsets, grid.cell(start), grid.cell(goal),
        float(safety_radius), float(safety_weight), ws.g, ws.parent, ws.stamp, generation,
        ws.heap_items, ws.heap_keys, ws.heap_position)
    if goal_cell < 0:
        return JumpOutcome(False, None, float("inf"), int(expanded), int(scanned))
    jump_points = trace_path(ws.parent, goal_cell, 1, grid.row_stride)
    return JumpOutcome(True, _fill_segments(jump_points), float(ws.g[goal_cell]), int(expanded),
                       int(scanned))
