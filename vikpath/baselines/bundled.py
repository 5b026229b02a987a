"""Where the learned baselines' bundled weights live (``vikpath/bundled/``,
shipped as package data, trained on the MP training split; docs/baselines.md)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

SAIL_WEIGHTS = "sail-mp.pt"
BBASTAR_WEIGHTS = "bbastar-mp.pt"


def weights_path(spec: str | None, bundled_name: str) -> Path:
    """``spec`` as a path; ``None`` or "bundled" mean the package's ``bundled_name``."""
    if spec in (None, "bundled"):
        return Path(str(resources.files("vikpath") / "bundled" / bundled_name))
    return Path(spec)


def save_trained_weights(path, weights_format: str, state_dict: dict, settings: dict) -> None:
    """A trained baseline's weights file (``format`` ``weights_format``, the
    state dict and the settings it was trained with), written atomically;
    SAIL's and BB-A*'s readers check the format."""
    import torch

    from ..io.store import atomic_path

    with atomic_path(path) as tmp:
        torch.save({"format": weights_format, "format_version": 1, "state_dict": state_dict,
                    "settings": settings}, tmp)
