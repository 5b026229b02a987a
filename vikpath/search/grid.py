"""A map prepared for the search kernels, and the move tables they share.

Kernels work on a flat copy of the map padded by one obstacle cell on every
side, so a neighbour is ``cell + offset`` with no bounds checks. Cells are flat
indices into that padded grid; :meth:`SearchGrid.cell` and
:meth:`SearchGrid.xy` convert from and to ``(x, y)`` (x = column, y = row).

Moves, in this order (dx, dy): E, S, W, N, then for 8-connectivity SE, SW,
NW, NE. A diagonal move is allowed only when both orthogonal cells it passes
between are free: no cutting a corner of an obstacle, and no squeezing between
two obstacles that touch at a corner.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numba import njit

from .indexing import unsigned

MOVES = np.array(
    [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)],
    dtype=np.int64,
)  # (dx, dy)


def _turn_angles(moves: np.ndarray) -> np.ndarray:
    """``angles[a, b]``: the turning angle (radians) from move a into move b."""
    unit = moves / np.linalg.norm(moves, axis=1, keepdims=True)
    angles = np.arccos(np.clip(unit @ unit.T, -1.0, 1.0))
    # Grid moves turn by multiples of pi/4; snapping removes arccos's rounding
    # (going straight on a diagonal would otherwise "turn" by 2e-8 rad).
    return np.round(angles / (np.pi / 4)) * (np.pi / 4)


STEP_LENGTH = np.linalg.norm(MOVES, axis=1)  # 1 or sqrt(2)
#: The step lengths of a connectivity's moves as a tuple, the form the A*
#: kernels take them in: a tuple's length is part of its numba type, so the
#: search is compiled once per connectivity, when that connectivity is first
#: used (a cold start compiles the 4-connected search alone), with the move
#: count a constant in the inner loop.
STEP_LENGTHS = {connectivity: tuple(float(step) for step in STEP_LENGTH[:connectivity]) for connectivity in (4, 8)}
TURN_ANGLE = _turn_angles(MOVES)


def _turn_bound_table(connectivity: int) -> np.ndarray:
    """``table[slot, sector]``: a lower bound on the total turning angle of any
    path that leaves a cell heading ``slot`` (a move index, or ``connectivity``
    for the start, which has no heading) and reaches a goal lying in
    ``sector`` from it (see :func:`vikpath.search.astar.goal_sector`).

    A path reaches the goal only if the goal's direction lies in the cone of
    the moves it uses. When the goal lies exactly along a move d, the path
    uses d or moves on both sides of d, and turning from the heading m onto
    them costs at least angle(m, d). When it lies strictly between two
    neighbouring moves d1 and d2, the path needs moves on both sides, at
    least min(angle(m, d1), angle(m, d2)) + angle(d1, d2). Turning the other
    way round the circle costs more than pi, above both bounds.
    """
    moves = MOVES[:connectivity]
    angles = TURN_ANGLE[:connectivity, :connectivity]
    table = np.zeros((connectivity + 1, 27))
    for sector in range(27):
        sy, sx, relation = sector // 9 - 1, (sector // 3) % 3 - 1, sector % 3
        if sx == 0 and sy == 0:
            continue  # at the goal: no more turning
        # A representative offset: |dx| < |dy|, |dx| = |dy| or |dx| > |dy|.
        ax, ay = ((1, 2), (1, 1), (2, 1))[relation]
        offset = np.array([sx * ax, sy * ay])
        along = [d for d, move in enumerate(moves)
                 if move[0] * offset[1] == move[1] * offset[0] and move @ offset > 0]
        if along:
            table[:connectivity, sector] = angles[:, along[0]]
            continue
        # The two neighbouring moves whose cone holds the goal direction.
        side = np.sign(moves[:, 0] * offset[1] - moves[:, 1] * offset[0])  # cross product
        cosine = moves @ offset / np.linalg.norm(moves, axis=1)
        d1 = max(np.flatnonzero(side < 0), key=lambda d: cosine[d])
        d2 = max(np.flatnonzero(side > 0), key=lambda d: cosine[d])
        table[:connectivity, sector] = np.minimum(angles[:, d1], angles[:, d2]) + angles[d1, d2]
        table[connectivity, sector] = angles[d1, d2]
    return table


TURN_BOUND = {4: _turn_bound_table(4), 8: _turn_bound_table(8)}


@njit(cache=True, inline="always")
def open_move(passable, cell, move, offsets, corner_a, corner_b):
    """Whether ``move`` from ``cell`` lands on a free cell, and, for a
    diagonal, passes between two free ones (the rule in the module doc)."""
    if passable[unsigned(cell + offsets[move])] == 0:
        return False
    return move < 4 or (passable[unsigned(cell + corner_a[move])] != 0
                        and passable[unsigned(cell + corner_b[move])] != 0)


@dataclass(frozen=True, eq=False)
class SearchGrid:
    """An occupancy map and a per-cell entry cost, laid out for the kernels.

    ``passable``: uint8, 1 = free, padded. ``enter_cost``: float64, the extra
    cost paid on entering each cell (``w_o * P`` for VikPath), padded.
    """

    height: int
    width: int
    connectivity: int
    passable: np.ndarray
    enter_cost: np.ndarray
    offsets: np.ndarray  # flat index step of each move
    move_rows: np.ndarray  # the row and column step of each move
    move_cols: np.ndarray
    corner_b: np.ndarray  # for a diagonal move: the flat offset of its vertical part

    @property
    def corner_a(self) -> np.ndarray:
        """For a diagonal move, the flat offset of its horizontal part: its
        column step. With :attr:`corner_b`, the two orthogonal cells it passes
        between (unused for straight moves)."""
        return self.move_cols

    @property
    def row_stride(self) -> int:
        return self.width + 2

    @property
    def n_moves(self) -> int:
        return self.connectivity

    @property
    def turn_bound(self) -> np.ndarray:
        """The directional search's turn bound table for this connectivity."""
        return TURN_BOUND[self.connectivity]

    def cell(self, xy: tuple[int, int]) -> int:
        x, y = xy
        return (y + 1) * self.row_stride + (x + 1)

    def xy(self, cells: np.ndarray) -> np.ndarray:
        """Flat padded cell indices to an (N, 2) int array of ``(x, y)``."""
        rows, cols = np.divmod(np.asarray(cells, dtype=np.int64), self.row_stride)
        return np.stack([cols - 1, rows - 1], axis=1)


@functools.lru_cache(maxsize=64)
def move_tables(connectivity: int, stride: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(offsets, move_rows, move_cols, corner_b)`` for a padded row of
    ``stride`` cells (read-only: shared by every grid of that width)."""
    moves = MOVES[:connectivity]
    tables = (moves[:, 1] * stride + moves[:, 0], moves[:, 1].copy(), moves[:, 0].copy(),
              moves[:, 1] * stride)
    for table in tables:
        table.flags.writeable = False
    return tables


def grid_from_padded(height: int, width: int, connectivity: int, passable: np.ndarray,
                     enter_cost: np.ndarray) -> SearchGrid:
    """A :class:`SearchGrid` around flat padded ``passable`` and ``enter_cost``
    arrays that are already laid out (as :func:`prepare_grid` or
    :func:`prepare_checked` make them)."""
    offsets, move_rows, move_cols, corner_b = move_tables(connectivity, width + 2)
    return SearchGrid(height, width, connectivity, passable, enter_cost, offsets, move_rows,
                      move_cols, corner_b)


def prepare_grid(occupancy: np.ndarray, enter_cost: np.ndarray | None = None, *,
                 connectivity: int = 4) -> SearchGrid:
    """Lay out ``occupancy`` (1 = obstacle) and ``enter_cost`` for the kernels.

    Inputs are trusted here; :func:`vikpath.plan` validates them. This is the
    only per-map O(H·W) work; queries on the same grid then allocate nothing
    of that size.
    """
    height, width = occupancy.shape
    stride = width + 2
    passable = np.zeros((height + 2, stride), dtype=np.uint8)
    passable[1:-1, 1:-1] = occupancy == 0
    cost = np.zeros((height + 2, stride), dtype=np.float64)
    if enter_cost is not None:
        cost[1:-1, 1:-1] = enter_cost
    return grid_from_padded(height, width, connectivity, passable.ravel(), cost.ravel())


@njit(cache=True, nogil=True)
def prepare_into(occupancy, prob_map, w_o, passable, enter_cost):
    """:func:`prepare_checked` into caller-owned flat padded ``passable`` and
    ``enter_cost`` whose padding ring is already zero (only the map's own
    cells are written): ``(bad, bad_prob)``. Lets a caller that plans one
    query per map reuse the arrays of the last map's shape."""
    height, width = occupancy.shape
    stride = width + 2
    bad = 0
    bad_prob = 0
    # No branches, and unsigned indices (numba tests a signed index for
    # wraparound): the row loop is one stream of loads, compares and stores
    # that the compiler vectorises.
    for y in range(height):
        base = unsigned((y + 1) * stride + 1)
        row = occupancy[y]
        prob_row = prob_map[y]
        for x in range(width):
            value = row[x]
            passable[base + unsigned(x)] = value == 0
            bad += (value != 0) & (value != 1)
            p = prob_row[x]
            bad_prob += not ((p >= 0.0) & (p <= 1.0))  # NaN fails both tests
            enter_cost[base + unsigned(x)] = w_o * p
    return bad, bad_prob


# prepare_checked and column_distances are Python: numpy allocates as fast as
# numba does, and as compiled wrappers they cost a cold start 1.3 s more.
def prepare_checked(occupancy, prob_map, w_o):
    """The per-map work of :class:`vikpath.Planner` in one pass.

    ``occupancy``: any numeric 2-D array (not yet known to be 0/1);
    ``prob_map``: float64 of the same shape (not yet known to be in [0, 1]).
    Returns ``(bad, bad_prob, passable, enter_cost)``: ``bad``, how many
    cells of ``occupancy`` are neither 0 nor 1; ``bad_prob``, how many
    values of P are outside [0, 1] or NaN (the caller refuses the map on
    either, and names the fault with
    :func:`vikpath.core.arrays.validate_occupancy` or
    :func:`vikpath.core.arrays.validate_prob_map`; the arrays then mean
    nothing); ``passable`` and ``enter_cost`` (``w_o * P``), flat and
    padded as :func:`prepare_grid` makes them.
    """
    height, width = occupancy.shape
    size = (height + 2) * (width + 2)
    passable = np.zeros(size, dtype=np.uint8)
    enter_cost = np.zeros(size, dtype=np.float64)
    bad, bad_prob = prepare_into(occupancy, prob_map, w_o, passable, enter_cost)
    return bad, bad_prob, passable, enter_cost


def column_dtype(height: int, width: int) -> np.dtype:
    """The dtype of a map's column distances: float32, 4 bytes a cell, which
    holds every integer the pass writes exactly (below 2^24); float64 for a
    map so tall that it would not."""
    return np.dtype(np.float32 if 2 * height + width + 2 < 1 << 24 else np.float64)


def column_distances(passable, height, width, border_obstacle):
    """What the metrics need of a map, from its padded ``passable``:
    ``column_distance`` (H, W) (:func:`column_dtype`), the distance from
    each cell to the nearest obstacle *in its own column* (inf if none), the
    first pass of an exact Euclidean distance transform, which
    :func:`vikpath.search.path_metrics.path_clearance` finishes at the cells of a path
    only; with ``border_obstacle`` the rows just above and below the map
    count as obstacles."""
    column_distance = np.empty((height, width), dtype=column_dtype(height, width))
    column_distances_into(passable, height, width, border_obstacle, column_distance)
    return column_distance


@njit(cache=True, nogil=True)
def column_distances_into(passable, height, width, border_obstacle, column_distance):
    """:func:`column_distances` into a caller-owned (H, W) array."""
    stride = width + 2
    far = float(height + width + 2)  # beyond any in-map distance: "no obstacle"
    last = np.empty(width, dtype=np.float64)  # row of the last obstacle seen, per column
    last[:] = -1.0 if border_obstacle else -far
    # Branch-free rows on unsigned indices, as in prepare_into: vectorised.
    for y in range(height):
        base = unsigned((y + 1) * stride + 1)
        row = column_distance[y]
        for x in range(width):
            free = passable[base + unsigned(x)] != 0
            seen = last[x] if free else float(y)
            last[x] = seen
            row[x] = y - seen
    last[:] = float(height) if border_obstacle else float(height) + far
    for y in range(height - 1, -1, -1):
        base = unsigned((y + 1) * stride + 1)
        row = column_distance[y]
        for x in range(width):
            free = passable[base + unsigned(x)] != 0
            seen = last[x] if free else float(y)
            last[x] = seen
            d = min(float(row[x]), seen - y)
            row[x] = d if d < far else np.inf


@functools.lru_cache(maxsize=4)
def zero_cost(n_cells: int) -> np.ndarray:
    """A padded entry cost of zeros (``n_cells`` long), shared: the standard
    A* the metrics compare with. Nothing writes to it."""
    return np.zeros(n_cells, dtype=np.float64)
