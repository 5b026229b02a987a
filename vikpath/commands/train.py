"""``vikpath train``: the Vision Kansformer P model by masked reconstruction
(self-supervised), from Python: :func:`train_model`."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..core.errors import InputError
from ..model.inference import require_torch
from ..model.presets import get_preset

__all__ = ["train_model"]


def train_model(data: list[Path], out: Path, *, preset: str = "tiny", epochs: int | None = None,
                device: str = "auto", resume: bool = False, backbone: str | None = None, teacher: str = "auto",
                teacher_weights: Path | None = None, vgg_weights: Path | None = None, seed: int = 39,
                threads: int = 0, max_minutes: float = 0.0, maps_per_epoch: int | None = None,
                visible_weight: float | None = None, unmasked_fraction: float | None = None,
                select_by: str | None = None, mask_channel: bool | None = None, head_skip: bool | None = None,
                conv_channels: tuple | None = None, init: Path | None = None, mask_ratio: tuple | None = None,
                lr: float | None = None, progress=None, log=print):
    """Train a model on the map stores ``data`` into ``out`` (the best epoch;
    the latest beside it as ``*.last.pt``): the preset's settings with the
    options that are not None over them (see ``vikpath train --help``).
    Needs torch; :class:`InputError` for a bad option, before anything
    trains; :class:`vikpath.model.training.TrainingStopped` when training
    cannot go on. Returns :class:`vikpath.model.training.TrainResult`."""
    require_torch("vikpath train")
    from ..model.training import set_torch_threads, train  # after require_torch, which names the extra

    if threads < 0 or max_minutes < 0:
        raise InputError(f"--threads and --max-minutes must be >= 0, got {threads} and {max_minutes}")
    if threads:
        set_torch_threads(threads)
    if init is not None:
        named = [option for option, value in (("--backbone", backbone), ("--mask-channel", mask_channel),
                                              ("--head-skip", head_skip), ("--conv-channels", conv_channels))
                 if value is not None]
        if named:
            raise InputError(f"--init fine-tunes {init} as it is built: drop {', '.join(named)}")
    chosen = get_preset(preset, backbone=backbone, epochs=epochs)
    if maps_per_epoch is not None and maps_per_epoch < 0:
        raise InputError(f"--maps-per-epoch must be >= 0, got {maps_per_epoch}")
    train_changes = {"visible_weight": visible_weight, "unmasked_fraction": unmasked_fraction,
                     "select_by": select_by, "maps_per_epoch": maps_per_epoch, "lr": lr, "mask_ratio": mask_ratio}
    model_changes = {"mask_channel": mask_channel, "head_skip": head_skip, "conv_channels": conv_channels}
    chosen = replace(chosen, model=replace(chosen.model, **{k: v for k, v in model_changes.items() if v is not None}),
                     train=replace(chosen.train, seed=seed, **{k: v for k, v in train_changes.items() if v is not None}))
    return train(list(data), out, chosen, preset_name=preset, device=device, resume=resume, teacher=teacher,
                 teacher_weights=teacher_weights, vgg_weights=vgg_weights, progress=progress, log=log,
                 max_minutes=max_minutes, epochs=epochs, init=init)
