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

from dataclasses import dataclass

import numpy as np

MOVES = np.array(
    [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)],
    dtype=np.int64,
)  # (dx, dy)


def _turn_angles(moves: np.ndarray) -> np.ndarray:
    """``angles[a, b]``: the turning angle (radians) from move a into move b."""
    unit = moves / np.linalg.norm(moves, axis=1, keepdims=True)
    return np.arccos(np.clip(unit @ unit.T, -1.0, 1.0))


STEP_LENGTH = np.linalg.norm(MOVES, axis=1)  # 1 or sqrt(2)
TURN_ANGLE = _turn_angles(MOVES)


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
    corner_a: np.ndarray  # for a diagonal move: the offsets of the two
    corner_b: np.ndarray  # orthogonal cells it passes between (unused otherwise)

    @property
    def row_stride(self) -> int:
        return self.width + 2

    @property
    def n_moves(self) -> int:
        return self.connectivity

    def cell(self, xy: tuple[int, int]) -> int:
        x, y = xy
        return (y + 1) * self.row_stride + (x + 1)

    def xy(self, cells: np.ndarray) -> np.ndarray:
        """Flat padded cell indices to an (N, 2) int array of ``(x, y)``."""
        rows, cols = np.divmod(np.asarray(cells, dtype=np.int64), self.row_stride)
        return np.stack([cols - 1, rows - 1], axis=1)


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
    moves = MOVES[:connectivity]
    offsets = moves[:, 1] * stride + moves[:, 0]
    corner_a = moves[:, 0].copy()  # the horizontal part of the move
    corner_b = moves[:, 1] * stride  # the vertical part
    return SearchGrid(height, width, connectivity, passable.ravel(), cost.ravel(),
                      offsets, corner_a, corner_b)
