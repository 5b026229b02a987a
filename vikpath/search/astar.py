"""The obstacle- and smoothness-aware weighted A* (paper Section 3.3, Algorithm 1).

One kernel serves three planners:

- VikPath: state ``(incoming move, cell)``, i.e. the paper's X = (Q_p, Q),
  move cost ``d_step + w_o·P(Q_n) + w_s·turn angle``;
- weighted A* (cell state, no turning term), ``f = g + w_h·h``;
- standard A* (the same with ``w_h = 1`` and no entry cost).

The priority is ``f = g + w_h·h`` with ``h = h0``, Manhattan (4-connected)
or octile (8-connected), in the cell-state search. A state already expanded
is reopened when a cheaper path to it turns up, as in Algorithm 1; with
``w_h = 1`` the heuristic is consistent and that never happens, so the
returned cost is optimal.

Three exact speed-ups for the directional search, none of which changes the
optimal cost (the tests check each against Dijkstra on the full state graph):

- *Turn-aware heuristic* (``turn_aware_heuristic=True``, the default):
  ``h = h0 + w_s·T`` with T the least total turning any path needs from the
  state's heading to the goal's direction (``grid.TURN_BOUND``): a heading
  away from the goal must turn before it gets there. T never overestimates,
  and the sum stays consistent, since each move's turning cost is at least
  the drop in T. ``False`` gives the paper's h0.
- *Dominance pruning* (``prune_dominated=True``, the default): a new state
  (m, Q) with cost g is not generated when another state (m', Q) at the same
  cell already has g' + w_s·angle(m', m) <= g. Whatever move leaves Q next,
  the turning angle obeys angle(m', next) <= angle(m', m) + angle(m, next),
  so every continuation of (m, Q) costs at least as much as the same
  continuation of (m', Q): dropping (m, Q) never loses a cheaper path. A
  U-turn is always dominated this way (it returns to the cell it came from,
  where the state it left is cheaper even after turning) and is not tried
  at all. ``prune_dominated=False`` runs Algorithm 1 as printed.
- The open list's stack (:mod:`vikpath.search.heap`) for states whose f ties
  with the state being expanded, used whenever ``w_h <= 1``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .clock import monotonic_ns
from .grid import STEP_LENGTHS, TURN_ANGLE, SearchGrid, open_move
from .heap import open_pop, open_push, open_start
from .indexing import unsigned
from .workspace import SearchWorkspace, default_workspace, next_generation

_SQRT2_MINUS_1 = np.sqrt(2.0) - 1.0
#: The parent byte of a start state (:func:`trace_moves`).
NO_PARENT = 255


class SearchOutcome(NamedTuple):
    """What a search returns. ``path`` is an (N, 2) int array of ``(x, y)``
    from start to goal, or ``None`` when the goal cannot be reached (then
    ``cost`` is ``inf``)."""

    found: bool
    path: np.ndarray | None
    cost: float
    expanded: int


@njit(cache=True, inline="always")
def offset_heuristic(d_row, d_col, octile):
    """h0 for a goal ``d_row`` rows and ``d_col`` columns away: Manhattan, or octile."""
    dr = abs(d_row)
    dc = abs(d_col)
    if octile:
        return max(dr, dc) + _SQRT2_MINUS_1 * min(dr, dc)
    return float(dr + dc)


@njit(cache=True)
def grid_heuristic(cell, goal_row, goal_col, row_stride, octile):
    """h0 from padded flat ``cell`` to the goal: Manhattan, or octile."""
    row = cell // row_stride
    return offset_heuristic(goal_row - row, goal_col - (cell - row * row_stride), octile)


@njit(cache=True, inline="always")
def goal_sector(d_row, d_col):
    """Where a goal ``d_row`` rows and ``d_col`` columns away lies, as a column
    of the ``TURN_BOUND`` tables: the signs of the two offsets, and whether
    |d_col| is below, equal to or above |d_row|."""
    relation = 0 if abs(d_col) < abs(d_row) else (1 if abs(d_col) == abs(d_row) else 2)
    return (np.sign(d_row) + 1) * 9 + (np.sign(d_col) + 1) * 3 + relation


# No NRT (numba's reference counting) in the kernel: it allocates nothing, and
# with NRT on, every heap call increfs and decrefs each array it is given,
# several atomic calls per expansion (measured: 1.8x slower).
#
# Compile time. numba-IR inlining (inline="always") copies and re-types a
# helper's IR at every call site in every copy of the search: with every
# helper so marked, 12 s of a 19 s compile on a cold start. What is
# IR-inlined now is what measurably pays: the heap's push and pop (left to
# LLVM, _sift_down stays a call with two dozen arguments and the search ran
# 5-15% slower), and the per-neighbour leaves _touch, open_move and the
# heuristic (the full search 2-4% faster for 0.7 s of compile). _dominated
# and grid_heuristic are plain functions that LLVM inlines: IR-inlining them
# too cost another 2-4 s for no difference beyond the run-to-run noise
# (bench_api, bench_planner's 64x64 rows, alternated runs). unsigned is
# numpy's uint64 cast itself (see indexing.py), nothing to inline.
@njit(cache=True, nogil=True, _nrt=False)
def _search_kernel(passable, enter_cost, row_stride, offsets, move_rows, move_cols, corner_a, corner_b,
                   step_length, turn_angle, turn_bound, start, goal, w_h, w_s, w_bound, directional,
                   prune_dominated, g, parent, stamp, generation, heap_items, heap_keys, heap_position):
    """Returns ``(goal_state, expanded)``; goal_state is -1 when none is reached.

    State index: ``cell * n_slots + slot``. Directional: slot = the move that
    entered the cell (``n_slots = n_moves``), and the start, which has no
    predecessor, is the state past every cell's (``passable.size *
    n_slots``: the workspace holds one more state than the cells'). Cell-only:
    one slot, the start is its cell. ``parent`` (uint8) holds for each state
    the parent's heading (directional; ``n_moves`` for the start) or the
    move that entered the cell (cell-only), :data:`NO_PARENT` at the start:
    with the state's own move that names the parent (:func:`trace_moves`).
    ``w_bound`` weighs the turn bound in h (``w_s``, or 0 for the paper's h0).
    """
    # One copy of the search per state layout and connectivity: with
    # ``directional`` and the number of moves constants, the compiler drops
    # the other layout's branches and the corner tests of 4-connected grids,
    # unrolls the neighbour and dominance loops, and turns the division of a
    # state by its constant number of slots into a multiplication (measured:
    # 5-7% faster for the layout, 6-8% more for the connectivity, in both
    # modes; dividing by a run-time value had cost 10% of the plain search).
    # The number of moves is the length of the ``step_length`` tuple, known
    # from its type: each connectivity is a compiled version of its own, made
    # when first used, with its two layouts.
    n_moves = len(step_length)
    if directional:
        return _search(passable, enter_cost, row_stride, offsets, move_rows, move_cols, corner_a,
                       corner_b, step_length, turn_angle, turn_bound, start, goal, w_h, w_s, w_bound,
                       prune_dominated, g, parent, stamp, generation, heap_items, heap_keys,
                       heap_position, True, n_moves)
    return _search(passable, enter_cost, row_stride, offsets, move_rows, move_cols, corner_a,
                   corner_b, step_length, turn_angle, turn_bound, start, goal, w_h, w_s, w_bound,
                   prune_dominated, g, parent, stamp, generation, heap_items, heap_keys,
                   heap_position, False, n_moves)


@njit(cache=True, inline="always")
def _search(passable, enter_cost, row_stride, offsets, move_rows, move_cols, corner_a, corner_b,
            step_length, turn_angle, turn_bound, start, goal, w_h, w_s, w_bound, prune_dominated,
            g, parent, stamp, generation, heap_items, heap_keys, heap_position, directional, n_moves):
    n_slots = n_moves if directional else 1
    start_slot = n_moves  # the start's heading: none (a row of the turn bound table of its own)
    goal_row = goal // row_stride
    goal_col = goal - goal_row * row_stride
    octile = n_moves == 8

    # The start state: in the directional search an index of its own past
    # every cell's states (no cell needs a slot for "no predecessor" but the
    # start's), in the cell-only search the start cell.
    first = passable.shape[0] * n_slots if directional else start
    _touch(start, n_slots, g, stamp, generation, heap_position)
    g[unsigned(first)] = 0.0
    parent[unsigned(first)] = NO_PARENT
    start_row = start // row_stride
    d_row, d_col = goal_row - start_row, goal_col - (start - start_row * row_stride)
    h_start = offset_heuristic(d_row, d_col, octile)
    if directional:
        h_start += w_bound * turn_bound[start_slot, goal_sector(d_row, d_col)]
    size, depth = open_start(heap_items, heap_keys, heap_position, first, w_h * h_start)
    consistent = w_h <= 1.0  # then f never falls along a path, and the open list's stack is safe
    expanded = 0
    while size > 0 or depth > 0:
        state, f_here, size, depth = open_pop(heap_items, heap_keys, heap_position, size, depth)
        expanded += 1
        if directional and state == first:
            cell = start
            slot = start_slot
        else:
            cell = state // n_slots
            slot = state - cell * n_slots
        if cell == goal:
            return state, expanded
        g_here = g[unsigned(state)]
        row = cell // row_stride
        goal_d_row = goal_row - row
        goal_d_col = goal_col - (cell - row * row_stride)
        for move in range(n_moves):
            if not open_move(passable, cell, move, offsets, corner_a, corner_b):
                continue
            nbr = cell + offsets[move]
            tentative = g_here + step_length[move] + enter_cost[unsigned(nbr)]
            if directional:
                # A U-turn leads back to the cell this state came from, where the
                # state it came from is cheaper even after turning: dominated.
                if prune_dominated and move == slot ^ 2:
                    continue
                if slot != start_slot:
                    tentative += w_s * turn_angle[slot, move]
            # A cell first reached in this query gets g = inf in all its states.
            reached = _touch(nbr, n_slots, g, stamp, generation, heap_position)
            nbr_state = nbr * n_slots + move if directional else nbr
            # (a cell reached for the first time has no state to dominate this one)
            if directional and prune_dominated and reached and _dominated(
                    nbr * n_slots, move, tentative, n_moves, w_s, turn_angle, g):
                continue
            if tentative < g[unsigned(nbr_state)]:
                g[unsigned(nbr_state)] = tentative
                # the parent as one byte: the move into the state's cell leads
                # back to the parent's cell, and this is the parent's heading
                # (directional) or that move (cell-only)
                parent[unsigned(nbr_state)] = slot if directional else move
                d_row = goal_d_row - move_rows[move]
                d_col = goal_d_col - move_cols[move]
                h = offset_heuristic(d_row, d_col, octile)
                if directional:
                    h += w_bound * turn_bound[move, goal_sector(d_row, d_col)]
                f = tentative + w_h * h
                size, depth = open_push(heap_items, heap_keys, heap_position, size, depth,
                                        nbr_state, f, f_here if consistent else -np.inf)
    return -1, expanded


@njit(cache=True, inline="always")
def _touch(cell, n_slots, g, stamp, generation, heap_position):
    """Stamp ``cell`` with this query's generation, its states' ``g`` at inf
    and in no open list, unless it is stamped already. One stamp per cell,
    not per state: a state's ``g`` is then read with no check of its own.
    Returns whether the cell had been reached before in this query."""
    if stamp[unsigned(cell)] != generation:
        stamp[unsigned(cell)] = generation
        first = cell * n_slots
        for slot in range(n_slots):
            g[unsigned(first + slot)] = np.inf
            heap_position[unsigned(first + slot)] = -1
        return False
    return True


@njit(cache=True)
def _dominated(first_state, move, cost, n_moves, w_s, turn_angle, g):
    """Whether another incoming move at the same cell reaches it at ``cost`` or
    less, counting the turn onto ``move`` (see the module doc). The state
    itself is counted too (its turn onto ``move`` is 0): if it reaches the
    cell at ``cost`` or less the new path is no improvement either, so the
    answer is the same. A min over the moves, without branches."""
    best = np.inf
    for other in range(n_moves):
        best = min(best, g[unsigned(first_state + other)] + w_s * turn_angle[other, move])
    return best <= cost


@njit(cache=True, nogil=True)
def trace_path(parent, goal_state, n_slots, row_stride):
    """The path as (N, 2) ``(x, y)`` from start to goal, following ``parent``
    back from ``goal_state`` (padded flat cells -> map coordinates). Shared by
    every kernel that keeps a ``parent`` array of states."""
    length = 0
    state = goal_state
    while state >= 0:
        length += 1
        state = parent[state]
    path = np.empty((length, 2), dtype=np.int64)
    state = goal_state
    for i in range(length - 1, -1, -1):
        row, col = divmod(state // n_slots, row_stride)
        path[i, 0] = col - 1
        path[i, 1] = row - 1
        state = parent[state]
    return path


@njit(cache=True, inline="always")
def _state_cell(state, start_state, start, n_slots):
    """The padded cell of a state of :func:`_search_kernel`."""
    return start if state == start_state else state // n_slots


@njit(cache=True, inline="always")
def _previous_state(parent, state, start_state, n_slots, offsets):
    """The parent of a state of :func:`_search_kernel` from its parent byte."""
    if n_slots == 1:  # cell-only: the byte is the move that entered the cell
        return state - offsets[parent[state]]
    cell = state // n_slots
    heading = parent[state]
    if heading == n_slots:  # entered from the start
        return start_state
    return (cell - offsets[state - cell * n_slots]) * n_slots + heading


@njit(cache=True, nogil=True)
def trace_moves(parent, goal_state, start_state, start, n_slots, offsets, row_stride):
    """The path as (N, 2) ``(x, y)`` from start to goal of a search of
    :func:`_search_kernel`, whose ``parent`` holds a byte a state (see
    there): followed back from ``goal_state`` to ``start_state`` (the state
    past every cell's when directional, ``n_slots`` > 1; else the start
    cell), the state of padded cell ``start``."""
    length = 1
    state = goal_state
    while state != start_state:
        state = _previous_state(parent, state, start_state, n_slots, offsets)
        length += 1
    path = np.empty((length, 2), dtype=np.int64)
    state = goal_state
    for i in range(length - 1, -1, -1):
        row, col = divmod(_state_cell(state, start_state, start, n_slots), row_stride)
        path[i, 0] = col - 1
        path[i, 1] = row - 1
        if i > 0:
            state = _previous_state(parent, state, start_state, n_slots, offsets)
    return path


@njit(cache=True, nogil=True)
def path_length(path):
    """Sum of the segment lengths of an (N, 2) path, start to goal."""
    length = 0.0
    for i in range(path.shape[0] - 1):
        dx = float(path[i + 1, 0] - path[i, 0])
        dy = float(path[i + 1, 1] - path[i, 1])
        length += math.sqrt(dx * dx + dy * dy)
    return length


def state_slots(connectivity: int, directional: bool) -> int:
    """States per cell: one per incoming move in the directional search, one
    in the cell-only search (the layout of :func:`_search_kernel`)."""
    return connectivity if directional else 1


def search_states(n_cells: int, connectivity: int, directional: bool) -> int:
    """The states a workspace holds for a search of :func:`_search_kernel` on
    ``n_cells`` padded cells: every cell's, and the directional search's start."""
    return n_cells * state_slots(connectivity, directional) + 1


_kernels_loaded = False


def load_kernels() -> None:
    """Make numba load (or compile) the search kernels now, with one tiny
    search in each mode, so that the first timed query does not pay for it."""
    global _kernels_loaded
    if not _kernels_loaded:
        from .grid import prepare_grid

        grid = prepare_grid(np.zeros((1, 2), dtype=np.uint8))
        for directional in (False, True):
            search(grid, (0, 0), (1, 0), directional=directional, workspace=SearchWorkspace())
        _kernels_loaded = True


def search(grid: SearchGrid, start: tuple[int, int], goal: tuple[int, int], *,
           w_h: float = 1.0, w_s: float = 0.0, directional: bool | None = None,
           prune_dominated: bool = True, turn_aware_heuristic: bool = True,
           workspace: SearchWorkspace | None = None) -> SearchOutcome:
    """Weighted A* on ``grid`` from ``start`` to ``goal`` (both ``(x, y)``, trusted).

    ``directional`` (default: ``w_s > 0``) searches over (incoming move, cell)
    states, which the turning penalty needs; with ``w_s = 0`` the predecessor
    no longer changes any cost, so the cell-only search finds the same optimum
    with fewer states. ``prune_dominated`` and ``turn_aware_heuristic``: see
    the module doc (they matter for the directional search only).
    """
    if directional is None:
        directional = w_s > 0.0
    n_slots = state_slots(grid.connectivity, directional)
    ws = workspace if workspace is not None else default_workspace()
    generation = ws.begin(search_states(grid.passable.shape[0], grid.connectivity, directional))
    expanded, cost, path, _, _, ws.generation = search_query(
        grid.passable, grid.enter_cost, grid.height, grid.width, grid.offsets, grid.move_rows, grid.move_cols,
        grid.corner_b, STEP_LENGTHS[grid.connectivity], TURN_ANGLE, grid.turn_bound, n_slots, grid.cell(start),
        grid.cell(goal),
        float(w_h), float(w_s), float(w_s) if turn_aware_heuristic else 0.0, directional, prune_dominated,
        ws.g, ws.parent_move, ws.stamp, generation, ws.heap_items, ws.heap_keys, ws.heap_position)
    if path.shape[0] == 0:
        return SearchOutcome(False, None, float("inf"), int(expanded))
    return SearchOutcome(True, path, cost, int(expanded))


# Every compiled caller of the search goes through this one function: numba
# links a callee's code into each caller's own module and optimises it there
# again, and the search's copies (a layout each, per connectivity) are the
# bulk of what there is to compile: each further caller of _search_kernel
# cost ~1 s on a cold start.
@njit(cache=True, nogil=True)
def search_query(passable, enter_cost, height, width, offsets, move_rows, move_cols, corner_b, step_length,
                 turn_angle, turn_bound, n_slots, start, goal, w_h, w_s, w_bound, directional,
                 prune_dominated, g, parent, stamp, generation, heap_items, heap_keys, heap_position):
    """Search from padded cell ``start`` to ``goal`` (both free, trusted),
    trace the path and time both. The arguments are :func:`_search_kernel`'s
    (the row stride is ``width + 2``; a diagonal's horizontal corner offset
    is its column step, ``move_cols``); ``generation``: the workspace's
    current one (the caller has made room for the search's states), the
    search takes the next. Returns ``(expanded, cost, path, latency_ns,
    length, generation)``: ``path`` (N, 2) ``(x, y)``, empty (0, 2) and
    ``cost`` inf when the goal is not reached; ``latency_ns`` the search and
    its path alone (-1 where the platform has no clock, see
    :mod:`vikpath.search.clock`); ``length`` the path's (inf when none was
    found); the workspace's last generation.
    """
    generation = next_generation(generation, stamp)
    began = monotonic_ns()
    row_stride = width + 2
    goal_state, expanded = _search_kernel(
        passable, enter_cost, row_stride, offsets, move_rows, move_cols, move_cols, corner_b,
        step_length, turn_angle, turn_bound, start, goal, w_h, w_s, w_bound, directional,
        prune_dominated, g, parent, stamp, generation, heap_items, heap_keys, heap_position)
    if goal_state < 0:
        path = np.empty((0, 2), dtype=np.int64)
        cost = np.inf
    else:
        start_state = passable.shape[0] * n_slots if directional else start
        path = trace_moves(parent, goal_state, start_state, start, n_slots, offsets, row_stride)
        cost = g[goal_state]
    ended = monotonic_ns()
    latency_ns = ended - began if began >= 0 else -1
    length = path_length(path) if path.shape[0] > 0 else np.inf
    return expanded, cost, path, latency_ns, length, generation
