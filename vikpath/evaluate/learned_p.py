"""The learned P of a stack of maps for ``vikpath eval``: from the model,
timed, with its record; the runner's for the whole split, the drives' for
each map as the robot sees more of it (:mod:`vikpath.evaluate.exploration`)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..core.errors import InputError


def model_prob_maps(model_path: str | None, maps: np.ndarray, *,
                    border: str = "free", visible: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """P from the Vision Kansformer (``None`` = the bundled model) and how long
    it took. ``border="obstacle"``: each map inside a ring of
    :data:`~vikpath.core.defaults.LEARNED_BORDER_WIDTH` obstacle cells, P cropped.
    ``visible``: the maps' visibility masks, told to the model."""
    try:
        from ..model.inference import load_model, model_attributes
        from ..model.prob_maps import predict_within_border
    except ImportError as error:
        raise InputError(f"the Vision Kansformer is not available here ({error}); "
                         "pass a P store with --probmap") from None
    if model_path is not None and not Path(model_path).is_file():
        raise InputError(f"--model: no such file: {model_path}")
    model = load_model(model_path)
    began = time.perf_counter()
    prob = np.asarray(predict_within_border(model, maps, border=border, visible=visible), dtype=np.float32)
    elapsed_ms = (time.perf_counter() - began) * 1e3
    if prob.shape != maps.shape:
        raise InputError(f"the model returned P of shape {prob.shape} for maps of shape {maps.shape}")
    return prob, {"p_inference_ms_per_map": elapsed_ms / max(len(maps), 1),
                  "p_inference_device": "cpu", "model": model_attributes(model)}
