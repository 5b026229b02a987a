"""Training SAIL-SL's MLP: ``vikpath train-baseline sail DATA.h5 --out FILE.pt``.

SAIL learns to imitate an oracle's cost-to-go, not expert paths:

1. for each training map and task, the oracle is the exact cost-to-go to the
   goal (a breadth-first search from the goal: unit steps, 4-connected);
2. states are collected from searches on those tasks: the first round rolls
   in with the oracle as priority, later rounds with the MLP trained so far
   (the data-aggregation step that makes SAIL see the states its own search
   reaches); every node a search adds to its open list is a sample, with the
   g it had there;
3. the MLP regresses the oracle cost-to-go (scaled by the map side) with a
   squared error, RMSprop, learning rate 1e-3, on all samples gathered so far.

Extra start cells are drawn at random from each map's free cells (the MP
store has one task per map), seeded.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from ..core.errors import InputError
from ..core.version import __version__
from ..search.grid import prepare_grid
from ..search.workspace import SearchWorkspace
from .bundled import save_trained_weights
from .sail import HIDDEN, N_FEATURES, WEIGHTS_FORMAT, SailWeights, greedy_search, node_features, obstacle_features


@njit(cache=True)
def cost_to_go(occupancy, goal_x, goal_y):
    """Unit-step 4-connected distance from every cell to the goal (inf where unreachable)."""
    height, width = occupancy.shape
    distance = np.full((height, width), np.inf)
    queue = np.empty(height * width, dtype=np.int64)
    distance[goal_y, goal_x] = 0.0
    queue[0] = goal_y * width + goal_x
    head, tail = 0, 1
    while head < tail:
        y, x = divmod(queue[head], width)
        head += 1
        for dy, dx in ((0, 1), (1, 0), (0, -1), (-1, 0)):
            ny, nx = y + dy, x + dx
            if 0 <= ny < height and 0 <= nx < width and occupancy[ny, nx] == 0 \
                    and distance[ny, nx] == np.inf:
                distance[ny, nx] = distance[y, x] + 1.0
                queue[tail] = ny * width + nx
                tail += 1
    return distance


def _padded(grid, field: np.ndarray) -> np.ndarray:
    padded = np.full((grid.height + 2, grid.row_stride), np.inf)
    padded[1:-1, 1:-1] = field
    return padded.ravel()


def collect_samples(maps, tasks, weights: SailWeights | None, rng, *, per_query: int,
                    extra_starts: int) -> tuple[np.ndarray, np.ndarray]:
    """Features and oracle targets from roll-ins (oracle when ``weights`` is None)."""
    workspace = SearchWorkspace()
    features, targets = [], []
    roll_in = weights if weights is not None else SailWeights.zeros()
    for map_index, sx, sy, gx, gy in tasks:
        occupancy = maps[map_index]
        grid = prepare_grid(occupancy)
        obstacle = obstacle_features(occupancy)
        oracle = cost_to_go(occupancy, gx, gy)
        side = float(max(occupancy.shape))
        free = np.argwhere(np.isfinite(oracle))
        starts = [(sx, sy)] + [tuple(int(v) for v in free[k][::-1])
                               for k in rng.integers(len(free), size=extra_starts)]
        for start in starts:
            _, _, generation = greedy_search(grid, obstacle, roll_in, start, (gx, gy),
                                             oracle=_padded(grid, oracle) if weights is None else None,
                                             workspace=workspace)
            cells = np.flatnonzero(workspace.stamp[:grid.passable.shape[0]] == generation)
            if cells.size > per_query:
                cells = rng.choice(cells, per_query, replace=False)
            xy = grid.xy(cells)
            xs, ys = xy[:, 0], xy[:, 1]
            features.append(node_features(obstacle, xs, ys, workspace.g[cells], (gx, gy)))
            targets.append(oracle[ys, xs] / side)
    return np.concatenate(features), np.concatenate(targets)


def _network():
    import torch

    return torch.nn.Sequential(torch.nn.Linear(N_FEATURES, HIDDEN[0]), torch.nn.ReLU(),
                               torch.nn.Linear(HIDDEN[0], HIDDEN[1]), torch.nn.ReLU(),
                               torch.nn.Linear(HIDDEN[1], 1))


def _fit(network, features, targets, *, epochs: int, batch_size: int, rng, log) -> float:
    import torch

    optimiser = torch.optim.RMSprop(network.parameters(), lr=1e-3)
    x = torch.as_tensor(features, dtype=torch.float32)
    y = torch.as_tensor(targets, dtype=torch.float32)
    loss_value = float("nan")
    for epoch in range(epochs):
        order = torch.as_tensor(rng.permutation(len(x)))
        total = 0.0
        for begin in range(0, len(x), batch_size):
            batch = order[begin:begin + batch_size]
            optimiser.zero_grad()
            loss = torch.nn.functional.mse_loss(network(x[batch]).squeeze(1), y[batch])
            loss.backward()
            optimiser.step()
            total += loss.item() * len(batch)
        loss_value = total / len(x)
        log(f"  epoch {epoch + 1}/{epochs}: mse {loss_value:.5f} ({len(x)} samples)")
    return loss_value


def _weights_of(network, settings) -> SailWeights:
    layers = [(layer.weight.detach().numpy().T, layer.bias.detach().numpy())
              for layer in (network[0], network[2], network[4])]
    return SailWeights(layers, settings)


def train_sail(maps: np.ndarray, tasks: np.ndarray, *, rounds: int = 3, epochs: int = 4,
               per_query: int = 64, extra_starts: int = 3, batch_size: int = 256,
               seed: int = 39, log=print) -> tuple[dict, dict]:
    """Train on ``tasks`` over ``maps``; returns ``(state_dict, settings)``."""
    import torch

    if len(tasks) == 0:
        raise InputError("no training tasks")
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    network = _network()
    began = time.perf_counter()
    features = np.empty((0, N_FEATURES))
    targets = np.empty(0)
    weights = None
    losses = []
    for round_index in range(rounds):
        new_x, new_y = collect_samples(maps, tasks, weights, rng, per_query=per_query,
                                       extra_starts=extra_starts)
        features = np.concatenate([features, new_x])
        targets = np.concatenate([targets, new_y])
        log(f"round {round_index + 1}/{rounds}: roll-in with the "
            f"{'oracle' if weights is None else 'MLP'}, {len(new_x)} new samples")
        losses.append(_fit(network, features, targets, epochs=epochs, batch_size=batch_size,
                           rng=rng, log=log))
        weights = _weights_of(network, {})
    settings = {"rounds": rounds, "epochs_per_round": epochs, "samples_per_query": per_query,
                "extra_starts_per_task": extra_starts, "batch_size": batch_size, "seed": seed,
                "optimiser": "RMSprop", "learning_rate": 1e-3, "n_tasks": int(len(tasks)),
                "n_samples": int(len(features)), "final_mse": losses, "train_seconds":
                time.perf_counter() - began, "vikpath_version": __version__}
    return network.state_dict(), settings


def save_weights(path, state_dict: dict, settings: dict) -> None:
    save_trained_weights(path, WEIGHTS_FORMAT, state_dict, settings)
