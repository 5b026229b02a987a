"""Seeded start–goal tasks: both cells free, in one connected region, apart.

For each task the goal is drawn uniformly from the largest free region of its
map; the start is drawn uniformly from the cells of that region whose step
distance to the goal (BFS, chosen connectivity) is at least
``max(min_distance, ceil(min_fraction * farthest))``, where ``farthest`` is
the largest distance from that goal. ``min_fraction = 0.55`` is the lower
edge of Neural A*'s distance bands (55–70 %, 70–85 %, 85–100 % of the
farthest distance). A map whose region is too small for ``min_distance``
gets no task. All random numbers are drawn up front from one generator, so
the tasks depend only on the maps and the seed.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..core.defaults import check_connectivity
from ..core.errors import InputError
from .components import bfs_steps, label_free_regions

NEURAL_ASTAR_MIN_FRACTION = 0.55


def sample_tasks(maps: np.ndarray, per_map: int = 1, *, seed: int | list[int] = 39, connectivity: int = 8,
                 min_distance: int = 1, min_fraction: float = NEURAL_ASTAR_MIN_FRACTION,
                 progress=None) -> np.ndarray:
    """Tasks (K, 5) int32, columns map_index, start_x, start_y, goal_x, goal_y,
    ``per_map`` for each map in ``maps`` (N, H, W), 1 = obstacle.

    ``seed``: an int or a list of ints (as ``numpy.random.default_rng``
    takes), e.g. ``[seed, split_number]`` for one stream per split.
    ``progress``: an optional callable taking the number of maps just done.
    """
    maps = np.ascontiguousarray(maps, dtype=np.uint8)
    if maps.ndim != 3:
        raise InputError(f"maps must be (N, H, W), got shape {maps.shape}")
    if per_map < 0:
        raise InputError(f"tasks per map must be >= 0, got {per_map}")
    check_connectivity(connectivity)
    if min_distance < 1:
        raise InputError(f"minimum task distance must be >= 1, got {min_distance}")
    if not 0.0 <= min_fraction <= 1.0:
        raise InputError(f"minimum distance fraction must be in [0, 1], got {min_fraction}")
    uniforms = np.random.default_rng(seed).random((len(maps), per_map, 2))
    found = []
    batch = 1024  # report progress between batches; each batch is one numba call
    for first in range(0, len(maps), batch):
        last = min(first + batch, len(maps))
        tasks = _tasks_kernel(maps[first:last], uniforms[first:last], connectivity,
                              min_distance, min_fraction)
        tasks[:, 0] += first
        found.append(tasks)
        if progress is not None:
            progress(last - first)
    return np.concatenate(found) if found else np.zeros((0, 5), dtype=np.int32)


@njit(cache=True)
def _pick(mask, uniform):
    """The flat index of the ``floor(uniform * count)``-th True cell of ``mask``."""
    count = 0
    for value in mask.flat:
        count += value
    target = min(int(uniform * count), count - 1)
    for index in range(mask.size):
        if mask.flat[index]:
            if target == 0:
                return index
            target -= 1
    return -1


@njit(cache=True)
def _tasks_kernel(maps, uniforms, connectivity, min_distance, min_fraction):
    n_maps, per_map = uniforms.shape[0], uniforms.shape[1]
    width = maps.shape[2]
    tasks = np.empty((n_maps * per_map, 5), dtype=np.int32)
    written = 0
    for index in range(n_maps):
        grid = maps[index]
        labels, sizes = label_free_regions(grid)
        if sizes.size == 0 or sizes.max() < 2:
            continue
        region = labels == np.argmax(sizes)
        for task in range(per_map):
            goal = _pick(region, uniforms[index, task, 0])
            goal_y, goal_x = goal // width, goal % width
            steps = bfs_steps(grid, goal_y, goal_x, connectivity)
            threshold = max(min_distance, int(np.ceil(min_fraction * steps.max())))
            candidates = steps >= threshold
            if not candidates.any():
                continue
            start = _pick(candidates, uniforms[index, task, 1])
            tasks[written, 0] = index
            tasks[written, 1] = start % width
            tasks[written, 2] = start // width
            tasks[written, 3] = goal_x
            tasks[written, 4] = goal_y
            written += 1
    return tasks[:written].copy()
