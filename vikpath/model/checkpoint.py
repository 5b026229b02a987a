"""Model files: one ``torch.save`` dict, loadable with ``weights_only=True``
(plain tensors, numbers, strings, lists and dicts, no pickled classes).

Keys: ``format`` ("vikpath-model"), ``format_version``, ``model_config``,
``model_state``, and for training checkpoints also ``train_config``,
``optimizer_state``, ``scaler_state``, ``epoch`` (completed epochs), ``step``,
``best``, ``history`` (one dict per epoch), ``losses_active``, ``notes``,
``data``, ``seed``, ``preset``, ``command``, ``versions``. A bundled model is
the same dict without the optimizer state.

:func:`read_checkpoint` loads one with torch (training, ``--resume``, the
torch engine); :func:`read_model_arrays` loads the same dict without torch,
numpy arrays in place of tensors (CPU inference; see ``torch_file``).
"""

from __future__ import annotations

import os
from pathlib import Path

from ..core.errors import InputError
from ..io.store import atomic_path

MODEL_FORMAT = "vikpath-model"
MODEL_FORMAT_VERSION = 1


def save_checkpoint(path: str | os.PathLike, content: dict) -> None:
    """Write atomically: a crash mid-write leaves the previous file intact."""
    import torch

    content = {"format": MODEL_FORMAT, "format_version": MODEL_FORMAT_VERSION, **content}
    with atomic_path(path) as tmp:
        torch.save(content, tmp)


def read_checkpoint(path: str | os.PathLike) -> dict:
    """Load and check a model file with torch (tensors, for training and the
    torch engine); every failure is one clear InputError."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such model file: {path}")
    try:
        content = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:
        if "weights_only" in str(error) or "Unsupported global" in str(error):
            reason = "it holds pickled Python objects, not plain tensors and settings"
        else:
            reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InputError(f"{path} is not a readable vikpath model file: {reason}") from None
    return check_model_content(path, content)


def read_model_arrays(path: str | os.PathLike) -> dict:
    """Load and check a model file without torch: the same dict as
    :func:`read_checkpoint` with numpy arrays for tensors (``torch_file``)."""
    from .torch_file import read_torch_file

    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such model file: {path}")
    return check_model_content(path, read_torch_file(path, what="a vikpath model file"))


def check_model_content(path: Path, content) -> dict:
    """``content`` if it is a complete vikpath model of a version we read."""
    if not isinstance(content, dict) or content.get("format") != MODEL_FORMAT:
        raise InputError(f"{path} is not a vikpath model file (no format {MODEL_FORMAT!r})")
    if content.get("format_version") != MODEL_FORMAT_VERSION:
        raise InputError(f"{path}: model format version {content.get('format_version')!r} is not supported "
                         f"(this vikpath reads version {MODEL_FORMAT_VERSION})")
    for key in ("model_config", "model_state"):
        if key not in content:
            raise InputError(f"{path} is not a complete vikpath model file (no {key!r})")
    return content


def last_checkpoint_path(out: str | os.PathLike) -> Path:
    """Where training keeps the latest epoch's state beside the best model:
    ``MODEL.pt`` -> ``MODEL.last.pt``."""
    out = Path(out)
    return out.with_name(out.stem + ".last" + (out.suffix or ".pt"))


#: What an inference-only copy keeps from a training checkpoint.
EXPORTED_KEYS = ("model_config", "model_state", "train_config", "epoch", "step", "best", "history",
                 "losses_active", "notes", "data", "seed", "preset", "command", "versions", "device", "world_size")


def export_for_inference(source: str | os.PathLike, target: str | os.PathLike) -> dict:
    """Copy a training checkpoint without its optimiser state (a third of
    the size, nothing needed to predict), e.g. for ``vikpath/bundled/``."""
    content = read_checkpoint(source)
    kept = {key: content[key] for key in EXPORTED_KEYS if key in content}
    kept["exported_from"] = str(source)
    save_checkpoint(target, kept)
    return kept
