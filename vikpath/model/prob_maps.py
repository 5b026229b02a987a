"""The learned P of a map or a stack of maps, the one place that pads a map
with a border of obstacles for the model and crops P back."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..core.arrays import validate_occupancy
from ..core.defaults import LEARNED_BORDER_WIDTH
from ..core.errors import InputError
from ..costs.costmaps import DEFAULT_TARGET_REACH, check_border


def predict_within_border(network, maps: np.ndarray, *, border: str = "free", visible: np.ndarray | None = None,
                          clearance: float | None = None) -> np.ndarray:
    """P of one (H, W) map or an (N, H, W) stack from a loaded model
    (:func:`vikpath.model.inference.load_model`): with ``border="obstacle"``
    each map inside a ring of obstacle cells (:data:`LEARNED_BORDER_WIDTH`
    wide, or ``clearance`` rounded up), P cropped back; ``visible`` the
    maps' visibility masks, the ring observed; ``clearance`` (cells, one map):
    P reaching 0 there (:func:`vikpath.model.inference.resampled_prob_map`).
    The one place the learned P meets a border: the Planner, plan_many and
    eval all come here, with ``maps`` and ``visible`` validated (0/1, the
    same shape), so nothing here checks them again."""
    from .inference import infer_prob_maps, resampled_prob_map

    def infer(grid, mask):
        if clearance is None:
            return infer_prob_maps(network, grid, visible=mask)
        return resampled_prob_map(network, grid, clearance / DEFAULT_TARGET_REACH, visible=mask)

    if not check_border(border):
        return infer(maps, visible)
    pad = LEARNED_BORDER_WIDTH if clearance is None else int(np.ceil(clearance))
    ring = ((pad, pad),) * 2 if maps.ndim == 2 else ((0, 0), (pad, pad), (pad, pad))
    mask = None if visible is None else np.pad(visible, ring, constant_values=1)
    return infer(np.pad(maps, ring, constant_values=1), mask)[..., pad:-pad, pad:-pad]


def model_label(network) -> str:
    """What a result's settings call the model: its file's name and hash."""
    from .inference import model_attributes

    info = model_attributes(network)
    return f"model {Path(info.get('model_path', 'model')).name} sha256:{info['model_sha256'][:12]}"


def learned_prob_map(occupancy: np.ndarray, model=None, *, border: str = "free",
                     clearance: float | None = None, visible: np.ndarray | None = None
                     ) -> tuple[np.ndarray, str, float]:
    """P from a trained Vision Kansformer (``model``: a file, or None for the
    bundled one), with a label naming the model and the inference time in ms.
    With ``border="obstacle"`` the map is padded with
    :data:`LEARNED_BORDER_WIDTH` cells of obstacle first and P cropped back.
    ``clearance`` (cells): P reaches 0 there, the map resampled so that the
    model's reach spans it (:func:`vikpath.model.inference.resampled_prob_map`).
    ``visible``: the map's visibility mask (:mod:`vikpath.costs.observed`); the
    border ring counts as observed. The model is loaded on first use and cached."""
    from .inference import load_model

    network = load_model(model)
    began = time.perf_counter()
    prob_map = predict_within_border(network, occupancy, border=border, visible=visible, clearance=clearance)
    return prob_map, model_label(network), (time.perf_counter() - began) * 1e3


def learned_prob_stack(occupancy: np.ndarray, model, border: str, visible: np.ndarray | None = None
                   ) -> tuple[np.ndarray, str, float, list]:
    """The learned P of every valid map of a stack in one batch: ``(P, label,
    ms per map, errors)`` with ``errors[i]`` the message for a bad map i (its
    P is then zeros and unused); ``visible``: the maps' visibility masks."""
    from .inference import load_model

    errors: list[str | None] = []
    maps = np.zeros(occupancy.shape, dtype=np.uint8)
    for i, one in enumerate(occupancy):
        try:
            maps[i] = validate_occupancy(one)
            errors.append(None)
        except InputError as error:
            errors.append(str(error))
    network = load_model(model)
    good = [i for i, error in enumerate(errors) if error is None]
    prob = np.zeros(occupancy.shape, dtype=np.float64)
    began = time.perf_counter()
    if good:
        prob[good] = predict_within_border(network, maps[good], border=border,
                                           visible=None if visible is None else visible[good])
    elapsed_ms = (time.perf_counter() - began) * 1e3 / max(len(good), 1)
    return prob, model_label(network), elapsed_ms, errors
