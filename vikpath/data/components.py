"""Connected free regions and step distances on an occupancy map (numba BFS).

The planner forbids a diagonal move unless both orthogonal cells it passes
between are free, so two cells are 8-connected exactly when they are
4-connected: regions are always 4-connected. Only distances depend on the
connectivity (``bfs_steps``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# (dy, dx): E, S, W, N, then the diagonals SE, SW, NW, NE (same order as the planner)
_STEPS = np.array([(0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, -1), (-1, 1)], dtype=np.int64)


@njit(cache=True)
def label_free_regions(grid):
    """``(labels, sizes)``: labels (H, W) int32, -1 on obstacles and 0..R-1 on
    the R 4-connected free regions; sizes (R,) their cell counts."""
    height, width = grid.shape
    labels = np.full((height, width), -1, dtype=np.int32)
    queue = np.empty(height * width, dtype=np.int64)
    sizes = np.zeros(height * width, dtype=np.int64)
    count = 0
    for seed in range(height * width):
        if grid.flat[seed] != 0 or labels.flat[seed] >= 0:
            continue
        labels.flat[seed] = count
        queue[0] = seed
        head, tail = 0, 1
        while head < tail:
            cell = queue[head]
            head += 1
            y, x = cell // width, cell % width
            for move in range(4):
                ny, nx = y + _STEPS[move, 0], x + _STEPS[move, 1]
                if 0 <= ny < height and 0 <= nx < width:
                    neighbour = ny * width + nx
                    if grid.flat[neighbour] == 0 and labels.flat[neighbour] < 0:
                        labels.flat[neighbour] = count
                        queue[tail] = neighbour
                        tail += 1
        sizes[count] = tail
        count += 1
    return labels, sizes[:count].copy()


@njit(cache=True)
def bfs_steps(grid, row, col, connectivity):
    """Fewest moves from (row, col) to every cell, (H, W) int32, -1 where
    unreachable. With 8-connectivity a diagonal needs both orthogonal cells free."""
    height, width = grid.shape
    steps = np.full((height, width), -1, dtype=np.int32)
    if grid[row, col] != 0:
        return steps
    queue = np.empty(height * width, dtype=np.int64)
    steps[row, col] = 0
    queue[0] = row * width + col
    head, tail = 0, 1
    while head < tail:
        cell = queue[head]
        head += 1
        y, x = cell // width, cell % width
        for move in range(connectivity):
            dy, dx = _STEPS[move, 0], _STEPS[move, 1]
            ny, nx = y + dy, x + dx
            if not (0 <= ny < height and 0 <= nx < width):
                continue
            if grid[ny, nx] != 0 or steps[ny, nx] >= 0:
                continue
            if move >= 4 and (grid[y, nx] != 0 or grid[ny, x] != 0):
                continue  # no corner cutting
            steps[ny, nx] = steps[y, x] + 1
            queue[tail] = ny * width + nx
            tail += 1
    return steps
