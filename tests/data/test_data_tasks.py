"""Connected regions, BFS distances and start–goal tasks, against scipy and
a plain-Python BFS."""

import numpy as np
import pytest
from data_reference import assert_tasks_valid, plain_bfs
from scipy import ndimage

from vikpath.core.errors import InputError
from vikpath.data.components import bfs_steps, label_free_regions
from vikpath.data.synthetic import SYNTHETIC_KINDS, synthetic_map
from vikpath.data.tasks import sample_tasks


def random_grids(count, seed=0):
    rng = np.random.default_rng(seed)
    return [(rng.random((rng.integers(3, 20), rng.integers(3, 20))) < rng.uniform(0.1, 0.5)).astype(np.uint8)
            for _ in range(count)]


def test_regions_match_scipy_label():
    for grid in random_grids(40):
        labels, sizes = label_free_regions(grid)
        reference, count = ndimage.label(grid == 0)  # 4-connected by default
        assert len(sizes) == count
        assert sorted(sizes.tolist()) == sorted(np.bincount(reference.ravel())[1:].tolist())
        assert ((labels >= 0) == (grid == 0)).all()
        for label in range(count):  # same partition of the free cells
            assert len(np.unique(reference[labels == label])) == 1


@pytest.mark.parametrize("connectivity", [4, 8])
def test_bfs_steps_match_plain_bfs(connectivity):
    for grid in random_grids(30, seed=connectivity):
        free = np.argwhere(grid == 0)
        if not len(free):
            continue
        row, col = free[len(free) // 2]
        steps = bfs_steps(grid, row, col, connectivity)
        reference = plain_bfs(grid, (col, row), connectivity)
        expected = np.full(grid.shape, -1)
        for (x, y), value in reference.items():
            expected[y, x] = value
        assert np.array_equal(steps, expected)


def test_tasks_are_reachable_far_and_deterministic():
    rng = np.random.default_rng(3)
    maps = np.stack([synthetic_map(SYNTHETIC_KINDS[i % 4], 24, 24, rng=rng) for i in range(12)])
    tasks = sample_tasks(maps, 3, seed=5, min_distance=4)
    assert tasks.shape == (36, 5)
    assert_tasks_valid(maps, tasks, min_distance=4)
    assert np.array_equal(tasks, sample_tasks(maps, 3, seed=5, min_distance=4))
    assert not np.array_equal(tasks, sample_tasks(maps, 3, seed=6, min_distance=4))
    # start at least 55 % of the farthest distance from the goal (Neural A*'s lowest band)
    for index, sx, sy, gx, gy in tasks.tolist():
        reach = plain_bfs(maps[index], (gx, gy))
        assert reach[(sx, sy)] >= 0.55 * max(reach.values()) - 1e-9


def test_four_connected_tasks_and_maps_too_small_for_a_task():
    open_map = np.zeros((1, 10, 10), dtype=np.uint8)
    tasks = sample_tasks(open_map, 5, connectivity=4, min_fraction=1.0)
    for _, sx, sy, gx, gy in tasks.tolist():  # farthest cells in 4-connectivity
        assert abs(sx - gx) + abs(sy - gy) == max(abs(x - gx) + abs(y - gy) for x in range(10) for y in range(10))
    walled = np.ones((2, 5, 5), dtype=np.uint8)
    walled[0, 2, 2] = 0  # one free cell: no task
    walled[1, 1, 1:4] = 0  # three in a row: a task only for min distance <= 2
    assert sample_tasks(walled, 2, min_distance=3).shape == (0, 5)
    assert set(sample_tasks(walled, 2, min_distance=2)[:, 0].tolist()) == {1}


def test_bad_task_requests():
    maps = np.zeros((1, 4, 4), dtype=np.uint8)
    with pytest.raises(InputError, match="connectivity must be 4 or 8, got 6"):
        sample_tasks(maps, connectivity=6)
    with pytest.raises(InputError, match="shape"):
        sample_tasks(maps[0])
    with pytest.raises(InputError, match="-1"):
        sample_tasks(maps, -1)
    with pytest.raises(InputError, match="fraction"):
        sample_tasks(maps, min_fraction=1.5)
