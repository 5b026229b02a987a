"""Training BB-A*'s CNN through black-box differentiation of A*:
``vikpath train-baseline bbastar DATA.h5 --out FILE.pt``.

As in Vlastelica et al., the loss is the Hamming distance between the path
A* finds on the predicted costs and the expert path (Neural A* instead
compares the search history with the path; that version, tried first, pushed
every cost up until the sigmoid saturated and learned nothing here). A* is
piecewise constant in the costs; the black-box gradient replaces its
derivative:

    Y  = path(c),  c' = max(c + lambda * dL/dY, 0),  Y' = path(c')
    dL/dc ~= -(Y - Y') / lambda

with lambda = 20. Expert paths are standard A* shortest paths (unit steps);
this baseline is supervised by them. RMSprop, learning rate 1e-3.
"""

from __future__ import annotations

import time

import numpy as np

from ..core.version import __version__
from ..search.astar import search
from ..search.grid import prepare_grid
from ..search.workspace import SearchWorkspace
from .bbastar import CHANNELS, HEURISTIC_WEIGHT, WEIGHTS_FORMAT, encoder, query_inputs
from .bundled import save_trained_weights

LAMBDA = 20.0


def path_cells(grid, costs: np.ndarray, start, goal, workspace: SearchWorkspace, *,
               w_h: float = HEURISTIC_WEIGHT) -> np.ndarray:
    """(H, W) 0/1: the path A* finds with entry costs ``costs``, and the
    number of states it expanded."""
    grid.enter_cost.reshape(grid.height + 2, grid.row_stride)[1:-1, 1:-1] = costs
    outcome = search(grid, start, goal, w_h=w_h, workspace=workspace)
    mask = np.zeros(costs.shape)
    mask[outcome.path[:, 1], outcome.path[:, 0]] = 1.0
    return mask, outcome.expanded


def blackbox_gradient(grid, costs: np.ndarray, start, goal, expert: np.ndarray,
                      workspace: SearchWorkspace) -> tuple[np.ndarray, float, int]:
    """The black-box gradient of ``|path(costs) - expert|`` with respect to
    ``costs``; also returns that loss and the states A* expanded."""
    found, expanded = path_cells(grid, costs, start, goal, workspace)
    loss_gradient = np.sign(found - expert)  # d|Y - Y*| / dY
    perturbed, _ = path_cells(grid, np.maximum(costs + LAMBDA * loss_gradient, 0.0),
                              start, goal, workspace)
    return -(found - perturbed) / LAMBDA, float(np.abs(found - expert).sum()), expanded


def expert_path_mask(occupancy, start, goal, workspace) -> np.ndarray:
    path = search(prepare_grid(occupancy), start, goal, workspace=workspace).path
    mask = np.zeros(occupancy.shape)
    if path is not None:
        mask[path[:, 1], path[:, 0]] = 1.0
    return mask


def train_bbastar(maps: np.ndarray, tasks: np.ndarray, *, epochs: int = 8, batch_size: int = 16,
                  seed: int = 39, log=print) -> tuple[dict, dict]:
    """Train on ``tasks`` (reachable ones only) over ``maps``; returns ``(state_dict, settings)``."""
    import torch

    torch.manual_seed(seed)
    torch.set_num_threads(max(1, torch.get_num_threads()))
    rng = np.random.default_rng(seed)
    workspace = SearchWorkspace()
    starts, goals = tasks[:, 1:3], tasks[:, 3:5]
    experts = [expert_path_mask(maps[m], tuple(s), tuple(g), workspace)
               for m, s, g in zip(tasks[:, 0], starts, goals)]
    keep = np.array([e.any() for e in experts])
    tasks, starts, goals = tasks[keep], starts[keep], goals[keep]
    experts = np.stack([e for e, k in zip(experts, keep) if k])
    grids = {}
    network = encoder()
    optimiser = torch.optim.RMSprop(network.parameters(), lr=1e-3)
    began = time.perf_counter()
    history = []
    for epoch in range(epochs):
        order = rng.permutation(len(tasks))
        total, expanded = 0.0, 0.0
        for begin in range(0, len(order), batch_size):
            batch = order[begin:begin + batch_size]
            inputs = torch.from_numpy(query_inputs(maps[tasks[batch, 0]], starts[batch], goals[batch]))
            costs = network(inputs)[:, 0]
            predicted = costs.detach().double().numpy()
            gradient = np.zeros_like(predicted)
            for k, index in enumerate(batch):
                m = int(tasks[index, 0])
                grid = grids.setdefault(m, prepare_grid(maps[m], np.zeros(maps[m].shape)))
                start, goal = tuple(int(v) for v in starts[index]), tuple(int(v) for v in goals[index])
                gradient[k], loss, n_expanded = blackbox_gradient(
                    grid, predicted[k], start, goal, experts[index], workspace)
                total += loss
                expanded += n_expanded
            optimiser.zero_grad()
            costs.backward(torch.from_numpy(gradient / len(batch)).to(costs.dtype))
            optimiser.step()
        history.append(total / len(tasks))
        log(f"  epoch {epoch + 1}/{epochs}: mean |path - expert path| {total / len(tasks):.1f} cells, "
            f"mean expanded {expanded / len(tasks):.1f}")
    settings = {"epochs": epochs, "batch_size": batch_size, "lambda": LAMBDA, "seed": seed,
                "optimiser": "RMSprop", "learning_rate": 1e-3, "channels": list(CHANNELS), "w_h": HEURISTIC_WEIGHT,
                "n_tasks": int(len(tasks)), "hamming_history": history,
                "train_seconds": time.perf_counter() - began, "vikpath_version": __version__}
    return network.state_dict(), settings


def save_weights(path, state_dict: dict, settings: dict) -> None:
    save_trained_weights(path, WEIGHTS_FORMAT, state_dict, settings)
