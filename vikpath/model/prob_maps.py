"""The learned P of a map or a stack of maps, the one place that pads a map
with a border of obstacles for the model and crops P back."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..core.arrays import validate_occupancy
from ..core.defaults import LEARNED_BORDER_WIDTH
from ..core.errors import InputError
from ..costs.costmaps import DEFAULT_TARGET_REACH, check_border, with_border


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
    from .inference import load_model, model_attributes, predict_prob_maps, resampled_prob_map

    network = load_model(model)
    walled = check_border(border)
    began = time.perf_counter()

    def infer(grid, mask):
        if clearance is None:
            return predict_prob_maps(network, grid, visible=mask)
        return resampled_prob_map(network, grid, clearance / DEFAULT_TARGET_REACH, visible=mask)

    if walled:
        pad = LEARNED_BORDER_WIDTH if clearance is None else int(np.ceil(clearance))
        mask = None if visible is None else np.pad(visible, pad, constant_values=1)
        prob_map = infer(with_border(occupancy, pad), mask)[pad:-pad, pad:-pad]
    else:
        prob_map = infer(occupancy, visible)
    elapsed_ms = (time.perf_counter() - began) * 1e3
    info = model_attributes(network)
    name = Path(info.get("model_path", "model")).name
    return prob_map, f"model {name} sha256:{info['model_sha256'][:12]}", elapsed_ms


def learned_prob_stack(occupancy: np.ndarray, model, border: str, visible: np.ndarray | None = None
                   ) -> tuple[np.ndarray, str, float, list]:
    """The learned P of every valid map of a stack in one batch: ``(P, label,
    ms per map, errors)`` with ``errors[i]`` the message for a bad map i (its
    P is then zeros and unused); ``visible``: the maps' visibility masks."""
    import time
    from pathlib import Path

    from .inference import load_model, model_attributes, predict_prob_maps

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
        batch = maps[good]
        masks = None if visible is None else visible[good]
        if check_border(border):
            pad = LEARNED_BORDER_WIDTH
            batch = np.pad(batch, ((0, 0), (pad, pad), (pad, pad)), constant_values=1)
            masks = None if masks is None else np.pad(masks, ((0, 0), (pad, pad), (pad, pad)), constant_values=1)
            prob[good] = predict_prob_maps(network, batch, visible=masks)[:, pad:-pad, pad:-pad]
        else:
            prob[good] = predict_prob_maps(network, batch, visible=masks)
    elapsed_ms = (time.perf_counter() - began) * 1e3 / max(len(good), 1)
    info = model_attributes(network)
    label = f"model {Path(info.get('model_path', 'model')).name} sha256:{info['model_sha256'][:12]}"
    return prob, label, elapsed_ms, errors

