"""BB-A* (Vlastelica et al. 2020, as used by Neural A*): a small CNN predicts
a cost map from the map and the query, and A* searches it.

Input: three channels, (H, W) each: the occupancy (1 = obstacle), a one-hot
start and a one-hot goal. Output: a cost ``c`` in (0, 1) per cell (sigmoid).
The search is the shared A* kernel with entry cost ``c``: a step costs
``1 + c``, the priority is ``g + 2·h`` with h Manhattan (see
:data:`HEURISTIC_WEIGHT`). Unlike VikPath's P, ``c`` depends on the start and
goal, so the CNN runs once per query; ``vikpath eval`` reports that time in
``model_ms`` and keeps it out of the search latency.

This baseline is **supervised**: it is trained against expert shortest paths
(:mod:`vikpath.baselines.bbastar_training`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.errors import InputError
from .bundled import BBASTAR_WEIGHTS, weights_path

WEIGHTS_FORMAT = "vikpath-bbastar"
CHANNELS = (16, 32, 32)
#: The search's heuristic weight. A step costs 1 + c with c in (0, 1), so
#: Manhattan h underestimates by up to 2x; Neural A* balances g (sum of c)
#: and h equally. w_h = 2 puts h on the scale of the costs, so costs near 0
#: along a corridor let the search run straight down it (our choice).
HEURISTIC_WEIGHT = 2.0


def encoder():
    """The CNN: three 3x3 convolutions with ReLU, a 1x1 to one channel, sigmoid."""
    import torch

    layers, previous = [], 3
    for width in CHANNELS:
        layers += [torch.nn.Conv2d(previous, width, 3, padding=1), torch.nn.ReLU()]
        previous = width
    layers += [torch.nn.Conv2d(previous, 1, 1), torch.nn.Sigmoid()]
    return torch.nn.Sequential(*layers)


def query_inputs(maps: np.ndarray, starts: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """(B, 3, H, W) float32 inputs for B queries; ``starts``/``goals`` (B, 2) ``(x, y)``."""
    maps = np.asarray(maps, dtype=np.float32)
    batch = np.zeros((len(maps), 3) + maps.shape[1:], dtype=np.float32)
    batch[:, 0] = maps
    rows = np.arange(len(maps))
    batch[rows, 1, starts[:, 1], starts[:, 0]] = 1.0
    batch[rows, 2, goals[:, 1], goals[:, 0]] = 1.0
    return batch


class NumpyEncoder:
    """The trained CNN without torch (numpy and the numba 3x3 convolution
    of ``vikpath.model.numpy_layers``): the layers of :func:`encoder`, from
    its state dict. One thread (``vikpath eval`` runs it in worker processes)."""

    def __init__(self, state: dict):
        previous, self.convs = 3, []
        for index, width in enumerate(CHANNELS):
            weight, bias = state[f"{2 * index}.weight"], state[f"{2 * index}.bias"]
            if weight.shape != (width, previous, 3, 3):
                raise InputError(f"BB-A* weights: layer {2 * index} has shape {weight.shape}, "
                                 f"expected {(width, previous, 3, 3)}")
            self.convs.append((np.ascontiguousarray(weight, dtype=np.float32),
                               np.ascontiguousarray(bias, dtype=np.float32)))
            previous = width
        last = 2 * len(CHANNELS)
        self.out_weight = np.asarray(state[f"{last}.weight"], dtype=np.float32).reshape(1, previous)
        self.out_bias = np.asarray(state[f"{last}.bias"], dtype=np.float32)

    def __call__(self, inputs: np.ndarray) -> np.ndarray:
        """(B, 3, H, W) float32 -> costs (B, 1, H, W) in (0, 1)."""
        from ..model.numpy_layers import RELU, conv3x3

        features = np.ascontiguousarray(inputs, dtype=np.float32)
        for weight, bias in self.convs:
            features = conv3x3(features, weight, bias, RELU)
        batch, channels, height, width = features.shape
        logits = self.out_weight @ features.reshape(batch, channels, height * width) + self.out_bias[:, None]
        return (1.0 / (1.0 + np.exp(-logits))).reshape(batch, 1, height, width)


_LOADED: dict[str, NumpyEncoder] = {}


def load_encoder(path: str | None = None) -> NumpyEncoder:
    """The trained CNN (``None``/"bundled": the package's), cached per
    process, read and run without torch."""
    from ..model.torch_file import read_torch_file

    resolved = str(weights_path(path, BBASTAR_WEIGHTS))
    if resolved not in _LOADED:
        if not Path(resolved).is_file():
            raise InputError(f"no BB-A* weights at {resolved} (train them with "
                             "vikpath train-baseline bbastar DATA.h5 --out FILE.pt)")
        content = read_torch_file(resolved, what="BB-A* weights")
        if not isinstance(content, dict) or content.get("format") != WEIGHTS_FORMAT:
            raise InputError(f"{resolved} is not a BB-A* weights file")
        _LOADED[resolved] = NumpyEncoder(content["state_dict"])
    return _LOADED[resolved]


def predict_costs(network: NumpyEncoder, occupancy: np.ndarray, start, goal) -> np.ndarray:
    """The predicted cost map (H, W) float64 for one query."""
    inputs = query_inputs(occupancy[None], np.array([start]), np.array([goal]))
    return network(inputs)[0, 0].astype(np.float64)
