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
