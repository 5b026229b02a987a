"""Neural A*'s planning-datasets npz files (``<type>_032_moore_c8.npz``).

Positional arrays, for train, val, test: ``arr_0/4/8`` maps (N, H, W) float,
**1 = free**; ``arr_1/5/9`` one-hot goals (N, 1, H, W); ``arr_2/6/10`` the
optimal next move; ``arr_3/7/11`` the negative distance to the goal. We keep
the maps (flipped to 1 = obstacle) and the goals.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..core.errors import InputError

_KEYS = {"train": ("arr_0", "arr_1"), "val": ("arr_4", "arr_5"), "test": ("arr_8", "arr_9")}


class NeuralAStarSplit(NamedTuple):
    maps: np.ndarray   # (N, H, W) uint8, 1 = obstacle
    goals: np.ndarray  # (N, 2) int32, x, y of each map's goal


def read_neural_astar(path: str | Path, split: str) -> NeuralAStarSplit:
    """One split of a Neural A* npz file, validated."""
    map_key, goal_key = _KEYS[split]
    try:
        with np.load(path, allow_pickle=False) as archive:
            missing = [key for key in (map_key, goal_key) if key not in archive.files]
            if missing:
                raise InputError(f"{path}: not a Neural A* data set file (no {missing[0]}; "
                                 f"it holds {', '.join(archive.files[:6]) or 'nothing'})")
            free = archive[map_key]
            goal_maps = archive[goal_key]
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        raise InputError(f"cannot read {path} as an npz file: {error}") from None
    if free.ndim != 3:
        raise InputError(f"{path}: {map_key} should be (N, H, W) maps, got shape {free.shape}")
    if not np.isin(free, (0, 1)).all():
        raise InputError(f"{path}: {map_key} holds values other than 0 and 1")
    goal_maps = goal_maps.reshape(len(goal_maps), *goal_maps.shape[-2:]) if goal_maps.ndim >= 3 else goal_maps
    if goal_maps.shape != free.shape:
        raise InputError(f"{path}: {goal_key} has shape {goal_maps.shape}, the maps {free.shape}")
    flat = goal_maps.reshape(len(goal_maps), -1)
    if len(flat) and not (flat.sum(axis=1) == 1).all():
        raise InputError(f"{path}: {goal_key} is not one goal per map")
    goal_cells = flat.argmax(axis=1) if len(flat) else np.zeros(0, dtype=np.int64)
    width = free.shape[2]
    goals = np.stack([goal_cells % width, goal_cells // width], axis=1).astype(np.int32)
    return NeuralAStarSplit((free == 0).astype(np.uint8), goals)


def neural_astar_path(root: Path, kind: str) -> Path:
    matches = sorted(Path(root).glob(f"{kind}_*.npz"))
    if not matches:
        raise InputError(f"{root}: no Neural A* file for type {kind!r} (expected {kind}_032_moore_c8.npz)")
    return matches[0]


def is_neural_astar_folder(root: Path) -> bool:
    return any(Path(root).glob("*_moore_c*.npz"))
