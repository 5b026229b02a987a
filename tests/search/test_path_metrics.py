"""Path metrics against plain numpy computations."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference import euclidean_distance

from vikpath.search.path_metrics import exploration_reduction, path_metrics


@st.composite
def walks(draw):
    """A random 8-connected walk inside a 16x16 map with some obstacles."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    occupancy = (rng.random((16, 16)) < 0.1).astype(np.uint8)
    occupancy[0, 0] = 1  # at least one obstacle
    x, y = int(rng.integers(16)), int(rng.integers(16))
    path = [(x, y)]
    for _ in range(draw(st.integers(0, 30))):
        dx, dy = rng.integers(-1, 2, 2)
        if (dx or dy) and 0 <= x + dx < 16 and 0 <= y + dy < 16:
            x, y = int(x + dx), int(y + dy)
            path.append((x, y))
    return occupancy, rng.random((16, 16)), np.array(path)


@settings(max_examples=150, deadline=None)
@given(walks())
def test_metrics_equal_numpy(walk):
    occupancy, prob_map, path = walk
    distance = euclidean_distance(occupancy)
    metrics = path_metrics(path, distance, prob_map)
    clearance = distance[path[:, 1], path[:, 0]]
    steps = np.diff(path, axis=0)
    angles = np.unwrap(np.arctan2(steps[:, 1], steps[:, 0]))
    assert metrics["path_safety_score"] == pytest.approx(clearance.sum())
    assert metrics["average_obstacle_distance"] == pytest.approx(clearance.mean())
    assert metrics["average_obstacle_cost"] == pytest.approx(prob_map[path[:, 1], path[:, 0]].mean())
    assert metrics["path_length"] == pytest.approx(np.hypot(steps[:, 0], steps[:, 1]).sum())
    expected_deviation = np.std(angles) if len(angles) >= 2 else 0.0
    assert metrics["turns"] == np.count_nonzero(np.any(np.diff(steps, axis=0) != 0, axis=1))
    assert metrics["angular_deviation"] == pytest.approx(expected_deviation, abs=1e-9)


def test_angular_deviation_does_not_depend_on_the_direction_of_travel():
    occupancy = np.zeros((8, 8), np.uint8); occupancy[0, 0] = 1
    staircase = np.array([[1, 1], [2, 1], [2, 2], [3, 2], [3, 3], [4, 3], [4, 4]])
    distance, prob_map = euclidean_distance(occupancy), np.zeros((8, 8))
    scores = [path_metrics(path, distance, prob_map)["angular_deviation"]
              for path in (staircase, staircase[::-1], 8 - 1 - staircase, (8 - 1 - staircase)[::-1])]
    # Alternating 0 and pi/2 (or pi and -pi/2 going back): std pi/4 every way.
    np.testing.assert_allclose(scores, np.pi / 4)


def test_straight_path_has_zero_angular_deviation():
    occupancy = np.zeros((3, 5), np.uint8); occupancy[0, :] = 1
    path = np.array([[0, 2], [1, 2], [2, 2], [3, 2]])
    metrics = path_metrics(path, euclidean_distance(occupancy), np.zeros((3, 5)))
    assert metrics["angular_deviation"] == 0.0 and metrics["turns"] == 0
    assert metrics["path_safety_score"] == 8.0 and metrics["average_obstacle_distance"] == 2.0


def test_exploration_reduction_is_clipped_at_zero():
    assert exploration_reduction(40, 160) == 75.0
    assert exploration_reduction(200, 160) == 0.0
    assert exploration_reduction(5, 0) == 0.0


def test_a_straight_diagonal_path_has_exactly_zero_deviation():
    """E[x^2] - E[x]^2 cancelled to 3e-8 on three segments at -3*pi/4 (a
    CI run's hypothesis example); the running mean gives 0."""
    occupancy = np.zeros((16, 16), np.uint8); occupancy[0, 0] = 1
    path = np.array([[11, 9], [10, 8], [9, 7], [8, 6]])
    metrics = path_metrics(path, euclidean_distance(occupancy), np.zeros((16, 16)))
    assert metrics["angular_deviation"] == 0.0
