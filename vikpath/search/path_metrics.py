"""The paper's path metrics (Section 4.4), plus path length.

A path is an (N, 2) int array of ``(x, y)`` cells from start to goal; maps are
indexed ``[y, x]``. ``distance`` is :func:`vikpath.costs.costmaps.obstacle_distance`
of the map and ``prob_map`` the P the metric is measured on.

- path safety score: sum over the path's cells of the distance to the nearest
  obstacle (eq. path_safety_score);
- average obstacle distance: the same, averaged (eq. average_obstacle_distance);
- angular deviation: population standard deviation of the segment
  orientations ``atan2(dy, dx)`` (eq. angular_deviation; 0 for paths with
  fewer than two segments), *unwrapped*: each orientation is taken within pi
  of the one before, as ``numpy.unwrap`` does. Raw
  atan2 values jump by 2 pi where a path heading west crosses ±pi, which
  would make a west-going staircase score three times an east-going one;
  unwrapped, the score no longer depends on the direction of travel;
- average obstacle-related cost: mean P over the path's cells
  (eq. average_obstacle_cost);
- node exploration reduction: ``max(100 (E_A* - E) / E_A*, 0)``
  (eq. node_reduction);
- path length: sum of the segment lengths (1 or sqrt 2);
- turns: how many times the direction changes along the path (ours, not the
  paper's: on a 4-connected grid the angular deviation is set mostly by the
  start–goal displacement, so a path with two turns and a staircase with
  twenty can score alike; the turn count tells them apart);
- min clearance: the least obstacle distance along the path (ours: what a
  robot of a given radius needs, ``--robot-radius``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .astar import path_length

#: Names of the per-path metrics, in the order :func:`path_metrics` returns them.
PATH_METRICS = (
    "path_safety_score",
    "average_obstacle_distance",
    "angular_deviation",
    "average_obstacle_cost",
    "path_length",
    "turns",
    "min_clearance",
)


@njit(cache=True, nogil=True)
def _path_values(path, clearance, prob_map):
    """The :data:`PATH_METRICS` of ``path`` given each of its cells' obstacle
    distance (``clearance``), as a tuple."""
    n = path.shape[0]
    total_clearance = 0.0
    least_clearance = np.inf
    cost = 0.0
    for i in range(n):
        total_clearance += clearance[i]
        least_clearance = min(least_clearance, clearance[i])
        cost += prob_map[path[i, 1], path[i, 0]]
    # Welford's running mean and sum of squared deviations: E[x^2] - E[x]^2
    # cancels (a straight diagonal path gave 3e-8, not 0)
    angle_mean = 0.0
    angle_m2 = 0.0
    n_seg = n - 1
    previous_raw = 0.0
    unwrapped = 0.0
    turns = 0
    for i in range(n_seg):
        dx = float(path[i + 1, 0] - path[i, 0])
        dy = float(path[i + 1, 1] - path[i, 1])
        if i > 0 and (path[i + 1, 0] - path[i, 0] != path[i, 0] - path[i - 1, 0]
                      or path[i + 1, 1] - path[i, 1] != path[i, 1] - path[i - 1, 1]):
            turns += 1
        raw = math.atan2(dy, dx)
        if i == 0:
            unwrapped = raw
        else:  # unwrap: keep the turn from the previous segment within pi
            turn = raw - previous_raw  # in (-2 pi, 2 pi): atan2 is in (-pi, pi]
            if turn > math.pi:
                turn -= 2.0 * math.pi
            elif turn < -math.pi:
                turn += 2.0 * math.pi
            unwrapped += turn
        previous_raw = raw
        delta = unwrapped - angle_mean
        angle_mean += delta / (i + 1)
        angle_m2 += delta * (unwrapped - angle_mean)
    deviation = 0.0
    if n_seg >= 2:
        deviation = math.sqrt(max(angle_m2 / n_seg, 0.0))
    return (total_clearance, total_clearance / n, deviation, cost / n, path_length(path),
            float(turns), least_clearance)


@njit(cache=True, nogil=True)
def _path_metrics_kernel(path, distance, prob_map):
    clearance = np.empty(path.shape[0], dtype=np.float64)
    for i in range(path.shape[0]):
        clearance[i] = distance[path[i, 1], path[i, 0]]
    return _path_values(path, clearance, prob_map)


@njit(cache=True, nogil=True)
def path_clearance(path, column_distance, border_obstacle):
    """The exact Euclidean obstacle distance at each cell of ``path``, from
    ``column_distance`` (:func:`vikpath.search.grid.column_distances`): the second
    pass of the distance transform, done for the path's cells only. Equal to
    :func:`vikpath.costs.costmaps.obstacle_distance` there (same integers, same
    square root). With ``border_obstacle`` the columns just left and right
    of the map count as obstacles."""
    width = column_distance.shape[1]
    out = np.empty(path.shape[0], dtype=np.float64)
    for i in range(path.shape[0]):
        x = path[i, 0]
        row = column_distance[path[i, 1]]
        best = np.inf
        if border_obstacle:
            best = float(min(x + 1, width - x) ** 2)
        # outwards from x: once the column offset alone reaches the best, stop
        for other in range(x, width):
            offset = float((other - x) * (other - x))
            if offset >= best:
                break
            vertical = float(row[other])  # an integer or inf, exact in either dtype
            best = min(best, offset + vertical * vertical)
        for other in range(x - 1, -1, -1):
            offset = float((x - other) * (x - other))
            if offset >= best:
                break
            vertical = float(row[other])
            best = min(best, offset + vertical * vertical)
        out[i] = math.sqrt(best)
    return out


@njit(cache=True, nogil=True)
def path_values_kernel(path, column_distance, border_obstacle, prob_map):
    """The :data:`PATH_METRICS` of one found path, in order, with the
    obstacle distance from :func:`path_clearance` (what
    :func:`vikpath.search.query.plan_query` measures)."""
    return _path_values(path, path_clearance(path, column_distance, border_obstacle), prob_map)


def path_metrics(path: np.ndarray, distance: np.ndarray, prob_map: np.ndarray) -> dict[str, float]:
    """The per-path metrics of :data:`PATH_METRICS` for one non-empty path.

    >>> import numpy as np
    >>> occ = np.zeros((3, 4), dtype=np.uint8); occ[0, :] = 1
    >>> from vikpath.costs.costmaps import obstacle_distance
    >>> path = np.array([[0, 1], [1, 1], [1, 2]])
    >>> m = path_metrics(path, obstacle_distance(occ), occ.astype(float))
    >>> m["path_safety_score"], m["path_length"]
    (4.0, 2.0)
    """
    path = np.ascontiguousarray(path, dtype=np.int64)
    values = _path_metrics_kernel(path, distance, prob_map)
    return dict(zip(PATH_METRICS, (float(v) for v in values)))


def exploration_reduction(expanded: int, reference_expanded: int) -> float:
    """Percent fewer states expanded than the reference (standard A*), clipped at 0.

    >>> exploration_reduction(25, 100), exploration_reduction(150, 100)
    (75.0, 0.0)
    """
    if reference_expanded <= 0:
        return 0.0
    return max(100.0 * (reference_expanded - expanded) / reference_expanded, 0.0)
