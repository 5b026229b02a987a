"""Independent references for the data tests: a plain-Python BFS, written
without looking at vikpath's numba kernels."""

from collections import deque

import numpy as np


def plain_bfs(grid: np.ndarray, start_xy: tuple[int, int], connectivity: int = 8) -> dict:
    """Moves from ``start_xy`` to each reachable free cell, as {(x, y): steps};
    a diagonal needs both cells beside it free (the planner's rule)."""
    height, width = grid.shape
    moves = [(1, 0), (0, 1), (-1, 0), (0, -1)]
    if connectivity == 8:
        moves += [(1, 1), (-1, 1), (-1, -1), (1, -1)]
    steps = {tuple(start_xy): 0}
    queue = deque([tuple(start_xy)])
    while queue:
        x, y = queue.popleft()
        for dx, dy in moves:
            nx, ny = x + dx, y + dy
            if not (0 <= nx < width and 0 <= ny < height) or grid[ny, nx] or (nx, ny) in steps:
                continue
            if dx and dy and (grid[y, nx] or grid[ny, x]):
                continue
            steps[(nx, ny)] = steps[(x, y)] + 1
            queue.append((nx, ny))
    return steps


def assert_tasks_valid(maps: np.ndarray, tasks: np.ndarray, connectivity: int = 8,
                       min_distance: int = 1) -> None:
    """Every task: both cells free, goal reachable from start, far enough apart."""
    assert tasks.dtype == np.int32 and tasks.ndim == 2 and tasks.shape[1] == 5
    for index, sx, sy, gx, gy in tasks.tolist():
        grid = maps[index]
        assert grid[sy, sx] == 0 and grid[gy, gx] == 0, "start or goal on an obstacle"
        reach = plain_bfs(grid, (gx, gy), connectivity)
        assert (sx, sy) in reach, f"map {index}: start {sx},{sy} cannot reach goal {gx},{gy}"
        assert reach[(sx, sy)] >= min_distance
