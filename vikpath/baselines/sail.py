"""SAIL-SL (Choudhury et al. 2018, as re-implemented by Neural A*): greedy
best-first search whose priority is a small MLP's estimate of the cost-to-go.

Each node is described by 17 features (all lengths divided by the map side):

====  =========================================================
0-1   g and depth (the same number on our unit-step 4-connected grid)
2-5   node x, y; goal x, y
6-7   Euclidean and Manhattan distance to the goal
8-10  nearest obstacle along the node's row (the |dx| metric): distance, x, y
11-13 nearest obstacle along the node's column (the |dy| metric): distance, x, y
14-16 nearest obstacle in Euclidean distance: distance, x, y
====  =========================================================

Where a row, column or map has no obstacle, the distance reads as one map side
and the coordinates as -1. The MLP is 17 -> 100 -> 50 -> 1 with ReLU; the search
expands the open node with the lowest estimate, adds each cell once (greedy:
no re-opening) and stops at the goal. Training: :mod:`vikpath.baselines.sail_training`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit
from scipy import ndimage

from ..core.errors import InputError
from ..model.torch_file import read_torch_file
from ..search.astar import trace_path
from ..search.grid import SearchGrid
from ..search.heap import heap_pop, heap_push_or_decrease, heap_start
from ..search.workspace import SearchWorkspace, default_workspace
from .bundled import SAIL_WEIGHTS, weights_path

N_FEATURES = 17
N_OBSTACLE_FEATURES = 9
HIDDEN = (100, 50)
WEIGHTS_FORMAT = "vikpath-sail"


@njit(cache=True)
def _nearest_in_rows(occupancy):
    """Per cell: the x of the nearest obstacle in its row (-1 if none) and its distance."""
    height, width = occupancy.shape
    nearest = np.full((height, width), -1, dtype=np.int64)
    for y in range(height):
        last = -1
        for x in range(width):  # nearest to the left (or here)
            if occupancy[y, x]:
                last = x
            nearest[y, x] = last
        last = -1
        for x in range(width - 1, -1, -1):  # is one to the right nearer?
            if occupancy[y, x]:
                last = x
            if last >= 0 and (nearest[y, x] < 0 or last - x < x - nearest[y, x]):
                nearest[y, x] = last
    return nearest


def obstacle_features(occupancy: np.ndarray) -> np.ndarray:
    """The 9 obstacle features of every cell, (H, W, 9) float64, unscaled."""
    occupancy = np.ascontiguousarray(occupancy, dtype=np.uint8)
    height, width = occupancy.shape
    side = float(max(height, width))
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float64)
    features = np.empty((height, width, N_OBSTACLE_FEATURES))

    row_x = _nearest_in_rows(occupancy).astype(np.float64)
    has = row_x >= 0
    features[..., 0] = np.where(has, np.abs(row_x - xs), side)
    features[..., 1] = np.where(has, row_x, -1.0)
    features[..., 2] = np.where(has, ys, -1.0)

    col_y = _nearest_in_rows(np.ascontiguousarray(occupancy.T)).T.astype(np.float64)
    has = col_y >= 0
    features[..., 3] = np.where(has, np.abs(col_y - ys), side)
    features[..., 4] = np.where(has, xs, -1.0)
    features[..., 5] = np.where(has, col_y, -1.0)

    if occupancy.any():
        distance, (iy, ix) = ndimage.distance_transform_edt(occupancy == 0, return_indices=True)
        features[..., 6], features[..., 7], features[..., 8] = distance, ix, iy
    else:
        features[..., 6], features[..., 7], features[..., 8] = side, -1.0, -1.0
    return features


def node_features(obstacle: np.ndarray, xs: np.ndarray, ys: np.ndarray, g: np.ndarray,
                  goal: tuple[int, int]) -> np.ndarray:
    """The 17 scaled features of nodes at ``(xs, ys)`` with costs ``g`` (numpy; training)."""
    height, width = obstacle.shape[:2]
    side = float(max(height, width))
    gx, gy = goal
    dx, dy = xs - gx, ys - gy
    columns = [g, g, xs, ys, np.full_like(g, gx), np.full_like(g, gy),
               np.hypot(dx, dy), np.abs(dx) + np.abs(dy)]
    head = np.stack([np.asarray(c, dtype=np.float64) for c in columns], axis=1)
    return np.concatenate([head, obstacle[ys, xs]], axis=1) / side


@njit(cache=True)
def _priority(cell, g_value, row_stride, goal_x, goal_y, inv_side, obstacle,
              w1, b1, w2, b2, w3, b3, x_in, h1, h2):
    """The MLP's cost-to-go estimate of a node (the same features as :func:`node_features`)."""
    row = cell // row_stride
    x = cell - row * row_stride - 1
    y = row - 1
    dx = float(x - goal_x)
    dy = float(y - goal_y)
    x_in[0] = g_value
    x_in[1] = g_value
    x_in[2] = x
    x_in[3] = y
    x_in[4] = goal_x
    x_in[5] = goal_y
    x_in[6] = np.sqrt(dx * dx + dy * dy)
    x_in[7] = abs(dx) + abs(dy)
    for k in range(N_OBSTACLE_FEATURES):
        x_in[8 + k] = obstacle[y, x, k]
    for i in range(x_in.shape[0]):
        x_in[i] *= inv_side
    for j in range(h1.shape[0]):
        s = b1[j]
        for i in range(x_in.shape[0]):
            s += x_in[i] * w1[i, j]
        h1[j] = max(s, 0.0)
    for j in range(h2.shape[0]):
        s = b2[j]
        for i in range(h1.shape[0]):
            s += h1[i] * w2[i, j]
        h2[j] = max(s, 0.0)
    s = b3[0]
    for i in range(h2.shape[0]):
        s += h2[i] * w3[i, 0]
    return s


@njit(cache=True)
def _greedy_kernel(passable, row_stride, offsets, start, goal, obstacle, inv_side,
                   w1, b1, w2, b2, w3, b3, oracle, use_oracle,
                   g, parent, stamp, generation, heap_items, heap_keys, heap_position):
    """Greedy best-first search; priority = the MLP, or ``oracle[cell]`` when
    ``use_oracle`` (training roll-ins). Returns ``(goal or -1, expanded)``."""
    goal_row = goal // row_stride
    goal_x = goal - goal_row * row_stride - 1
    goal_y = goal_row - 1
    x_in = np.empty(N_FEATURES)
    h1 = np.empty(w1.shape[1])
    h2 = np.empty(w2.shape[1])
    stamp[start] = generation
    g[start] = 0.0
    parent[start] = -1
    key = oracle[start] if use_oracle else _priority(start, 0.0, row_stride, goal_x, goal_y, inv_side,
                                                     obstacle, w1, b1, w2, b2, w3, b3, x_in, h1, h2)
    size = heap_start(heap_items, heap_keys, heap_position, start, key)
    expanded = 0
    while size > 0:
        cell, size = heap_pop(heap_items, heap_keys, heap_position, size)
        expanded += 1
        if cell == goal:
            return cell, expanded
        for move in range(offsets.shape[0]):
            nbr = cell + offsets[move]
            if passable[nbr] == 0 or stamp[nbr] == generation:
                continue
            stamp[nbr] = generation
            g[nbr] = g[cell] + 1.0
            parent[nbr] = cell
            if use_oracle:
                key = oracle[nbr]
            else:
                key = _priority(nbr, g[nbr], row_stride, goal_x, goal_y, inv_side, obstacle,
                                w1, b1, w2, b2, w3, b3, x_in, h1, h2)
            size = heap_push_or_decrease(heap_items, heap_keys, heap_position, size, False, nbr, key)
    return -1, expanded


class SailWeights:
    """The MLP's layers as float64 arrays laid out for the kernel (inputs x outputs)."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], settings: dict) -> None:
        (self.w1, self.b1), (self.w2, self.b2), (self.w3, self.b3) = [
            (np.ascontiguousarray(w, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64))
            for w, b in layers]
        self.settings = settings

    @classmethod
    def zeros(cls) -> SailWeights:
        """An untrained MLP (every estimate 0): for roll-ins that use the oracle."""
        sizes = (N_FEATURES, *HIDDEN, 1)
        return cls([(np.zeros((a, b)), np.zeros(b)) for a, b in zip(sizes[:-1], sizes[1:])], {})


_LOADED: dict[str, SailWeights] = {}


def load_weights(path: str | None = None) -> SailWeights:
    """Weights saved by ``vikpath train-baseline sail`` (``None``/"bundled": the
    package's), cached per process so forked workers share them."""
    resolved = str(weights_path(path, SAIL_WEIGHTS))
    if resolved not in _LOADED:
        if not Path(resolved).is_file():
            raise InputError(f"no SAIL weights at {resolved} (train them with "
                             "vikpath train-baseline sail DATA.h5 --out FILE.pt)")
        content = read_torch_file(resolved)  # numpy arrays for tensors: SAIL needs no torch
        if not isinstance(content, dict) or content.get("format") != WEIGHTS_FORMAT:
            raise InputError(f"{resolved} is not a SAIL weights file")
        state = content["state_dict"]
        layers = [(state[f"{name}.weight"].T, state[f"{name}.bias"]) for name in ("0", "2", "4")]
        _LOADED[resolved] = SailWeights(layers, content.get("settings", {}))
    return _LOADED[resolved]


def greedy_search(grid: SearchGrid, obstacle: np.ndarray, weights: SailWeights,
                  start: tuple[int, int], goal: tuple[int, int], *, oracle: np.ndarray | None = None,
                  workspace: SearchWorkspace | None = None):
    """SAIL's search on ``grid`` (4-connected); returns ``(path or None, expanded, generation)``.

    ``obstacle``: :func:`obstacle_features` of the map. ``oracle``: a padded
    flat cost-to-go to use as the priority instead of the MLP (training).
    """
    ws = workspace if workspace is not None else default_workspace()
    generation = ws.begin(grid.passable.shape[0])
    use_oracle = oracle is not None
    goal_cell, expanded = _greedy_kernel(
        grid.passable, grid.row_stride, grid.offsets, grid.cell(start), grid.cell(goal), obstacle,
        1.0 / max(grid.height, grid.width), weights.w1, weights.b1, weights.w2, weights.b2,
        weights.w3, weights.b3, oracle if use_oracle else np.zeros(1), use_oracle,
        ws.g, ws.parent, ws.stamp, generation, ws.heap_items, ws.heap_keys, ws.heap_position)
    path = trace_path(ws.parent, goal_cell, 1, grid.row_stride) if goal_cell >= 0 else None
    return path, int(expanded), generation
