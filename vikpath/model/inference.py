"""Using a trained model: load it once, predict P for maps of any size.

``load_model(None)`` is the model bundled in the package. Loaded models are
cached per (file, modification time, device), so a planner that asks for
the model on every call pays the loading cost once.
"""

from __future__ import annotations

import json
import os
from importlib import resources
from pathlib import Path

import numpy as np
import torch

from ..errors import InputError
from ..store import file_sha256
from .checkpoint import read_checkpoint
from .network import ProbabilityMapNetwork
from .presets import ModelConfig

BUNDLED_MODEL_NAME = "vikpath-tiny-mp.pt"

_LOADED: dict[tuple, ProbabilityMapNetwork] = {}


def bundled_model_path() -> Path:
    """The model file shipped inside the package (``vikpath/bundled/``)."""
    return Path(str(resources.files("vikpath") / "bundled" / BUNDLED_MODEL_NAME))


def load_model(path: str | os.PathLike | None = None, *, device: str = "cpu") -> ProbabilityMapNetwork:
    """A ready-to-run P network (eval mode, no gradients) from a vikpath
    model file; ``None`` loads the bundled model. Raises InputError when the
    file is missing, unreadable or not a vikpath model."""
    path = bundled_model_path() if path is None else Path(path)
    if not path.is_file():
        what = "the bundled model is missing from the installation" if path == bundled_model_path() else "no such model file"
        raise InputError(f"{what}: {path}")
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size, str(device))
    if key in _LOADED:
        return _LOADED[key]
    content = read_checkpoint(path)
    try:
        config = ModelConfig.from_dict(content["model_config"])
        network = ProbabilityMapNetwork(config)
        network.load_state_dict(content["model_state"], strict=True)
    except (TypeError, ValueError, RuntimeError, KeyError) as error:
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InputError(f"{path}: model settings and weights do not fit together: {first}") from None
    network.eval().requires_grad_(False).to(device)
    network.vikpath_info = _describe(path, content)
    _LOADED[key] = network
    return network


def _describe(path: Path, content: dict) -> dict:
    best = content.get("best") or {}
    return {
        "model_path": str(path),
        "model_sha256": file_sha256(path),
        "model_preset": str(content.get("preset", "")),
        "model_epochs": int(content.get("epoch", 0)),
        "model_settings": json.dumps(content["model_config"], sort_keys=True),
        "model_losses_active": json.dumps(content.get("losses_active", {}), sort_keys=True),
        "model_val_bce": float(best.get("val_bce", float("nan"))),
        "model_seed": int(content.get("seed", 39)),
    }


def model_attributes(model: ProbabilityMapNetwork) -> dict:
    """The model's hash and settings, ready to store as HDF5 attributes."""
    info = getattr(model, "vikpath_info", None)
    if info is None:
        return {"model_sha256": "", "model_settings": json.dumps(model.config.to_dict(), sort_keys=True)}
    return dict(info)


def _checked_maps(maps) -> np.ndarray:
    maps = np.asarray(maps)
    if maps.ndim not in (2, 3) or 0 in maps.shape:
        raise InputError(f"maps must be a non-empty (H, W) or (N, H, W) array, got shape {maps.shape}")
    if maps.dtype != np.bool_ and not np.issubdtype(maps.dtype, np.integer):
        raise InputError(f"maps must hold 0/1 integers (1 = obstacle), got dtype {maps.dtype}")
    if maps.dtype != np.bool_ and (maps.min() < 0 or maps.max() > 1):
        raise InputError(f"maps must hold only 0 (free) and 1 (obstacle), found values in "
                         f"[{maps.min()}, {maps.max()}]")
    return maps


def predict_prob_maps(model: ProbabilityMapNetwork, maps: np.ndarray, *, batch_size: int = 64,
                      device: str = "cpu", threads: int | None = None, progress=None) -> np.ndarray:
    """P (float32, in [0, 1]) with the shape of ``maps``: (H, W) or (N, H, W)
    occupancy, 1 = obstacle. Any H x W. ``progress(done)`` is called after
    each batch with the number of maps done so far.

    ``threads``: CPU threads for this call, restored afterwards. By default
    a single map runs on one thread (its tensors are too small to gain from
    more, and a second thread that has to wait for a busy core can slow a
    call down a hundredfold); batches use torch's setting.
    """
    maps = _checked_maps(maps)
    if batch_size < 1:
        raise InputError(f"batch size must be >= 1, got {batch_size}")
    if threads is not None and threads < 1:
        raise InputError(f"threads must be >= 1, got {threads}")
    single = maps.ndim == 2 or len(maps) == 1
    stack = maps[None] if maps.ndim == 2 else maps
    target = torch.device(device)
    if next(model.parameters()).device != target:
        model.to(target)
    if threads is None and single and target.type == "cpu":
        threads = 1
    previous = torch.get_num_threads()
    out = np.empty(stack.shape, dtype=np.float32)
    try:
        if threads is not None:
            torch.set_num_threads(threads)
        with torch.inference_mode():
            for begin in range(0, len(stack), batch_size):
                chunk = torch.from_numpy(np.ascontiguousarray(stack[begin:begin + batch_size], dtype=np.float32))
                prob = model(chunk[:, None].to(target))
                out[begin:begin + len(chunk)] = prob.clamp_(0.0, 1.0).cpu().numpy()
                if progress is not None:
                    progress(begin + len(chunk))
    finally:
        if threads is not None:
            torch.set_num_threads(previous)
    return out[0] if maps.ndim == 2 else out
