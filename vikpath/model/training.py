"""Self-supervised training of the P network (paper Section 3.2.3).

Each step: draw group masks M, feed Î = I ⊙ M, predict P, and minimise

    L = lambda * BCE over masked cells (P, R(I))
      + lambda * visible_weight * BCE over visible cells   (ours; 0 in the paper)
      + beta * InfoNCE(s, t)            (only with ViT-B/16 ImageNet weights)
      + alpha * VGG16 perceptual(I, P)  (only with VGG16 ImageNet weights)

AdamW with cosine schedules for the learning rate (after a linear warm-up)
and the weight decay, per step. After every epoch: validation (masked BCE,
MSE, PSNR, SSIM against R(I); and the MSE of P on the unmasked maps, as
``plan`` uses it), the latest state written to MODEL.last.pt and,
when the selection figure (``select_by``: validation BCE by default)
improved, the model to MODEL.pt, both atomically.

Exact resume: the shuffling, the masks and torch's random stream (drop-path)
are re-seeded from (seed, epoch) at the start of every epoch, so a run
resumed from the end of epoch k repeats epochs k+1... bit for bit on the same
machine and settings.
"""

from __future__ import annotations

import math
import os
import platform
import resource
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from ..core.errors import InputError
from ..costs import costmaps
from ..io.store import check_writable, read_maps
from . import distributed, losses, teachers
from .checkpoint import last_checkpoint_path, read_checkpoint, save_checkpoint
from .masking import group_masks
from .network import ProbabilityMapNetwork
from .presets import ModelConfig, Preset, TrainConfig

TEACHER_MODES = ("auto", "imagenet", "none")


def set_torch_threads(threads: int) -> None:
    """Run torch's CPU work on ``threads`` threads (``vikpath train --threads``)."""
    torch.set_num_threads(threads)


class TrainingStopped(RuntimeError):
    """Training cannot go on (a non-finite loss); the message says why and
    which checkpoint is the last good one."""


# --------------------------------------------------------------------------- settings

def resolve_device(name: str) -> torch.device:
    """``auto`` -> cuda when torch sees one, else cpu; other names are
    checked as inference checks them (``inference.resolve_device``). Training
    imports torch anyway, so ``auto`` asks it directly rather than looking
    for a GPU device node first."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    from .inference import resolve_device as checked_device

    return torch.device(checked_device(name))


@dataclass
class Teachers:
    """The frozen ImageNet networks that could be had, and what that means."""

    vit: torch.nn.Module | None = None
    vgg: torch.nn.Module | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def active(self) -> dict[str, bool]:
        return {"reconstruction": True, "contrastive": self.vit is not None, "perceptual": self.vgg is not None}


def prepare_teachers(mode: str, *, teacher_weights=None, vgg_weights=None, device: torch.device,
                     download: bool = True, vit_config: dict | None = None,
                     vgg_config: dict | None = None) -> Teachers:
    """Find and load the ViT-B/16 teacher and VGG16 for ``--teacher``:
    ``auto`` uses whichever weights exist, ``imagenet`` requires both,
    ``none`` uses neither. Never runs either network with random weights."""
    if mode not in TEACHER_MODES:
        raise InputError(f"unknown --teacher {mode!r}; use one of: {', '.join(TEACHER_MODES)}")
    result = Teachers()
    if mode == "none":
        result.notes.append("contrastive and perceptual losses off (--teacher none)")
        return result
    vit_path = teachers.find_weights(teacher_weights, teachers.VIT_B_16_WEIGHTS, download=download)
    vgg_path = teachers.find_weights(vgg_weights, teachers.VGG16_WEIGHTS, download=download)
    if mode == "imagenet" and (vit_path is None or vgg_path is None):
        lacking = [w.filename for w, p in ((teachers.VIT_B_16_WEIGHTS, vit_path), (teachers.VGG16_WEIGHTS, vgg_path))
                   if p is None]
        raise InputError(f"--teacher imagenet: ImageNet weights not found ({', '.join(lacking)}); pass "
                         f"--teacher-weights/--vgg-weights, put them in {Path(torch.hub.get_dir()) / 'checkpoints'}, "
                         "or use --teacher auto to train without the contrastive and perceptual losses")
    if vit_path is not None:
        result.vit = teachers.load_vit_teacher(vit_path, **(vit_config or {})).to(device)
        result.notes.append(f"contrastive loss on: ViT-B/16 ImageNet teacher from {vit_path}")
    else:
        result.notes.append(f"contrastive loss OFF: no ImageNet ViT-B/16 weights ({teachers.VIT_B_16_WEIGHTS.filename})")
    if vgg_path is not None:
        result.vgg = teachers.load_vgg16_features(vgg_path, **(vgg_config or {})).to(device)
        result.notes.append(f"perceptual loss on: VGG16 ImageNet features from {vgg_path}")
    else:
        result.notes.append(f"perceptual loss OFF: no ImageNet VGG16 weights ({teachers.VGG16_WEIGHTS.filename})")
    return result


# --------------------------------------------------------------------------- data

SELECTION_FIGURES = ("val_bce", "val_unmasked_mse")


def _store_splits(path) -> tuple[np.ndarray, np.ndarray, str]:
    maps = read_maps(path, "train")
    note = ""
    try:
        val = read_maps(path, "val")
    except InputError:
        held = max(1, len(maps) // 20)
        maps, val = maps[:-held], maps[-held:]
        note = f"no val split in {path}: held out the last {held} train maps"
    if len(maps) == 0 or len(val) == 0:
        raise InputError(f"{path}: need at least one train and one validation map")
    return maps, val, note


def load_training_maps(paths: list, model: ModelConfig, train: TrainConfig) -> tuple[np.ndarray, np.ndarray, str]:
    """(train maps, validation maps, note) from a list of map stores
    (their train splits, and their val splits, joined in the order given).
    Without a ``val`` split the last 5% of a store's ``train`` is held out
    (and the note says so)."""
    if not paths:
        raise InputError("give at least one map store to train on")
    parts = [_store_splits(path) for path in paths]
    for path, (maps, val, _) in zip(paths, parts):
        side = maps.shape[1]
        if maps.shape[1] != maps.shape[2] or side % model.patch_size or val.shape[1:] != maps.shape[1:]:
            raise InputError(f"{path}: training maps must all be square with a side that is a multiple of the "
                             f"patch size {model.patch_size}; got train {maps.shape[1:]} and val {val.shape[1:]}")
        if maps.shape[1:] != parts[0][0].shape[1:]:
            raise InputError(f"{path}: maps are {maps.shape[1]}x{maps.shape[2]}, those of {paths[0]} "
                             f"{parts[0][0].shape[1]}x{parts[0][0].shape[2]}; train on stores of one map size")
    # a cap on validation maps takes an equal share of each store's first maps
    val_share = -(-train.max_val_maps // len(parts)) if train.max_val_maps else None
    maps = np.concatenate([part[0] for part in parts])
    val = np.concatenate([part[1][:val_share] for part in parts])
    note = "; ".join(part[2] for part in parts if part[2])
    if train.max_train_maps:
        maps = maps[: train.max_train_maps]
    if train.max_val_maps:
        val = val[: train.max_val_maps]
    return maps, val, note


def proximity_targets(maps: np.ndarray) -> np.ndarray:
    """R(I) for a stack of maps (the numba kernel of costmaps), float32."""
    return np.stack([costmaps.proximity_target(m) for m in maps])


def make_batch(maps: np.ndarray, rng: np.random.Generator, train: TrainConfig, device: torch.device):
    """(occupancy (B,1,H,W), visible mask (B,1,H,W), target R(I) (B,H,W)) on ``device``."""
    count, height, width = maps.shape
    masks = group_masks(count, height, width, rng, ratio=train.mask_ratio, group=train.mask_group)
    if train.unmasked_fraction:
        masks[rng.random(count) < train.unmasked_fraction] = 1
    occupancy = torch.from_numpy(maps.astype(np.float32))[:, None]
    visible = torch.from_numpy(masks.astype(np.float32))[:, None]
    target = torch.from_numpy(proximity_targets(maps))
    return occupancy.to(device), visible.to(device), target.to(device)


def check_train_config(train: TrainConfig, cells: int | None = None) -> None:
    """InputError for settings no run can use, named as ``vikpath train``'s
    options: values out of range, and values that leave nothing to learn
    (the loss scores the hidden cells, plus the visible ones only with a
    visible weight). ``cells``: the cells of one training map, once known."""
    if train.select_by not in SELECTION_FIGURES:
        raise InputError(f"--select-by {train.select_by}: use {' or '.join(SELECTION_FIGURES)}")
    if not 0.0 <= train.unmasked_fraction <= 1.0:
        raise InputError(f"--unmasked-fraction must be in [0, 1], got {train.unmasked_fraction:g}")
    if train.visible_weight < 0:
        raise InputError(f"--visible-weight must be >= 0, got {train.visible_weight:g}")
    low, high = train.mask_ratio
    ratio = f"{low:g},{high:g}"
    if not 0.0 <= low <= high < 1.0:
        raise InputError(f"--mask-ratio must be LOW,HIGH with 0 <= LOW <= HIGH < 1, got {ratio}")
    scored_visible = train.visible_weight > 0
    if high == 0.0 and not scored_visible:
        raise InputError(f"--mask-ratio {ratio} hides no cell, and the loss scores only hidden cells "
                         "(--visible-weight 0): nothing would be learned; give HIGH > 0")
    if cells is not None and round(high * cells) < 1 and not scored_visible:
        raise InputError(f"--mask-ratio {ratio} hides no cell of a map of {cells} cells, and the loss scores "
                         "only hidden cells (--visible-weight 0): nothing would be learned; give a larger HIGH")
    if train.unmasked_fraction == 1.0 and not scored_visible:
        raise InputError("--unmasked-fraction 1 feeds every map with no cell hidden, and the loss scores only "
                         "hidden cells (--visible-weight 0): nothing would be learned")
    if train.select_by == "val_bce" and (high == 0.0 or (cells is not None and round(high * cells) < 1)):
        raise InputError(f"--select-by val_bce scores the hidden cells of the validation maps, and "
                         f"--mask-ratio {ratio} hides none: use --select-by val_unmasked_mse or a larger HIGH")
    if not 0.0 < train.lr <= 1.0 or train.lr < train.min_lr:
        raise InputError(f"--lr must be in (0, 1] and at least {train.min_lr:g} (where the cosine "
                         f"schedule ends), got {train.lr:g}")


# --------------------------------------------------------------------------- schedules

def cosine(start: float, end: float, progress: float) -> float:
    return end + 0.5 * (start - end) * (1.0 + math.cos(math.pi * min(max(progress, 0.0), 1.0)))


def schedule(train: TrainConfig, step: int, total_steps: int, steps_per_epoch: int) -> tuple[float, float]:
    """(learning rate, weight decay) at ``step``: linear warm-up, then cosine."""
    warmup = int(train.warmup_epochs * steps_per_epoch)
    if step < warmup:
        lr = train.lr * (step + 1) / warmup
    else:
        lr = cosine(train.lr, train.min_lr, (step - warmup) / max(1, total_steps - warmup))
    return lr, cosine(train.weight_decay, train.weight_decay_end, step / max(1, total_steps))


# --------------------------------------------------------------------------- one step

def compute_losses(model, occupancy, visible, target, train: TrainConfig, kit: Teachers, autocast) -> dict:
    """All active loss terms for one batch; ``total`` is what is minimised."""
    with autocast():
        prob, student = model(occupancy * visible, visible=visible, with_embedding=True)
    terms = {"reconstruction": losses.masked_bce(prob, target, visible[:, 0])}
    reconstruction = terms["reconstruction"]
    if train.visible_weight:
        terms["visible"] = losses.visible_bce(prob, target, visible[:, 0])
        reconstruction = reconstruction + train.visible_weight * terms["visible"]
    total = train.reconstruction_weight * reconstruction
    if kit.vit is not None:
        with torch.no_grad(), autocast():
            teacher = kit.vit(occupancy)
        terms["contrastive"] = losses.contrastive(student, teacher, train.temperature)
        total = total + train.contrastive_weight * terms["contrastive"]
    if kit.vgg is not None:
        with autocast():
            with torch.no_grad():
                reference = kit.vgg(occupancy)
            predicted = kit.vgg(prob[:, None])
        terms["perceptual"] = losses.perceptual(reference, predicted)
        total = total + train.perceptual_weight * terms["perceptual"]
    terms["total"] = total
    return terms


@torch.no_grad()
def update_kan_grids(network: ProbabilityMapNetwork, occupancy: torch.Tensor) -> None:
    """Re-place every KAN layer's grid from the activations it sees on this
    batch (eq. adaptive_grid), layer by layer from the input side."""
    for layer in network.kan_layers():
        seen = []
        # the hook is removed below, in this iteration: it sees this iteration's list
        handle = layer.register_forward_pre_hook(lambda module, args: seen.append(args[0].detach()))  # noqa: B023
        try:
            network(occupancy)
        finally:
            handle.remove()
        layer.update_grid(seen[0])


@torch.no_grad()
def validate(network: ProbabilityMapNetwork, maps: np.ndarray, masks: np.ndarray, targets: np.ndarray,
             device: torch.device, batch_size: int) -> dict:
    """Masked BCE (on the masked input) and MSE, PSNR, SSIM of P against
    R(I) over the whole map, averaged over the validation maps."""
    was_training = network.training
    network.eval()
    sums = {"bce": 0.0, "mse": 0.0, "psnr": 0.0, "ssim": 0.0}
    masked_cells = 0.0
    for begin in range(0, len(maps), batch_size):
        occupancy = torch.from_numpy(maps[begin:begin + batch_size].astype(np.float32))[:, None].to(device)
        visible = torch.from_numpy(masks[begin:begin + batch_size].astype(np.float32)).to(device)
        target = torch.from_numpy(targets[begin:begin + batch_size]).to(device)
        prob = network(occupancy * visible[:, None], visible=visible[:, None])
        cells = float((visible == 0).sum())
        sums["bce"] += float(losses.masked_bce(prob, target, visible)) * cells
        masked_cells += cells
        sums["mse"] += float(losses.mse(prob, target).sum())
        sums["psnr"] += float(losses.psnr(prob, target).sum())
        sums["ssim"] += float(losses.ssim(prob, target).sum())
    network.train(was_training)
    return {"val_bce": sums["bce"] / max(masked_cells, 1.0), "val_mse": sums["mse"] / len(maps),
            "val_psnr": sums["psnr"] / len(maps), "val_ssim": sums["ssim"] / len(maps)}


def peak_memory_mb(device: torch.device) -> float:
    """Peak GPU memory allocated by torch, or the process's peak resident set."""
    if device.type == "cuda":
        return torch.cuda.max_memory_allocated(device) / 2 ** 20
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


# --------------------------------------------------------------------------- the run

@dataclass
class TrainResult:
    best_path: Path
    last_path: Path
    epochs_done: int
    best: dict
    history: list
    notes: list
    stopped_early: bool


def train(data, out, preset: Preset, *, preset_name: str, device: str = "auto", resume: bool = False,
          teacher: str = "auto", teacher_weights=None, vgg_weights=None, download: bool = True,
          progress=None, log=print, command: str | None = None, teacher_configs: dict | None = None,
          max_minutes: float = 0.0, epochs: int | None = None, init=None) -> TrainResult:
    """Train on the map store ``data`` (or a list of stores, joined); the
    best model goes to ``out``.

    With ``resume`` every setting comes from the checkpoint, except
    ``epochs`` when given (extending a run changes its cosine schedule).

    ``init`` (a model file): fine-tune it. The network's settings and
    weights come from that file, the training settings from ``preset``;
    the optimiser, the schedules and the epoch count start afresh.

    ``max_minutes`` (0 = no limit) ends the run after the last epoch that
    is expected to finish inside that wall-clock budget.

    ``progress`` is a rich ``Progress`` (or None for silence); ``log``
    receives one line per event (teacher status, each epoch).
    """
    out = Path(out)
    last_path = last_checkpoint_path(out)
    for target in (out, last_path):  # found now, not at the first checkpoint
        check_writable(target)
    torch_device = resolve_device(device)
    group = distributed.start(torch_device.type)
    if group.active and torch_device.type == "cuda":
        torch_device = torch.device("cuda", group.local_rank)
    if not group.is_main:
        log, progress = (lambda *_: None), None

    state = None
    if resume:
        source = last_path if last_path.is_file() else out
        if not source.is_file():
            raise InputError(f"--resume: no checkpoint at {last_path} or {out}")
        state = read_checkpoint(source)
        if "optimizer_state" not in state:
            raise InputError(f"--resume: {source} holds no training state (a bundled/exported model?)")
        model_config = ModelConfig.from_dict(state["model_config"])
        train_config = TrainConfig.from_dict(state["train_config"])
        if epochs is not None and epochs != train_config.epochs:
            train_config = replace(train_config, epochs=epochs)
        preset_name = state.get("preset", preset_name)
        log(f"resuming from {source} after epoch {state['epoch']}")
    else:
        model_config, train_config = preset.model, preset.train
    initial = None
    if init is not None:
        if resume:
            raise InputError("--init and --resume exclude each other: --resume continues OUT's own run")
        initial = read_checkpoint(init)
        model_config = ModelConfig.from_dict(initial["model_config"])
        log(f"fine-tuning {init} (its network settings; the preset's training settings)")

    data_paths = [data] if isinstance(data, (str, os.PathLike)) else list(data)
    check_train_config(train_config)
    maps, val_maps, data_note = load_training_maps(data_paths, model_config, train_config)
    check_train_config(train_config, cells=int(maps.shape[1] * maps.shape[2]))
    if maps.shape[1] != model_config.image_size and initial is None:
        model_config = replace(model_config, image_size=int(maps.shape[1]))
    kit = prepare_teachers(teacher, teacher_weights=teacher_weights, vgg_weights=vgg_weights, device=torch_device,
                           download=download, **(teacher_configs or {}))
    notes = ([data_note] if data_note else []) + kit.notes
    for note in notes:
        log(note)

    torch.manual_seed(train_config.seed)
    network = ProbabilityMapNetwork(model_config).to(torch_device)
    if initial is not None:
        try:
            network.load_state_dict(initial["model_state"], strict=True)
        except RuntimeError as error:
            raise InputError(f"--init {init}: its weights do not fit its settings: "
                             f"{str(error).splitlines()[0]}") from None
    optimizer = torch.optim.AdamW(network.parameters(), lr=train_config.lr, weight_decay=train_config.weight_decay)
    use_amp = train_config.mixed_precision and torch_device.type == "cuda"
    amp_dtype = torch.bfloat16 if use_amp and torch.cuda.is_bf16_supported() else torch.float16
    scaler = torch.amp.GradScaler("cuda", enabled=use_amp and amp_dtype == torch.float16)

    def autocast():
        return torch.autocast(torch_device.type, dtype=amp_dtype, enabled=use_amp)

    first_epoch, step, history = 0, 0, []
    criterion = train_config.select_by
    best = {criterion: math.inf, "epoch": 0}
    since_best = 0
    if state is not None:
        network.load_state_dict(state["model_state"])
        optimizer.load_state_dict(state["optimizer_state"])
        if state.get("scaler_state"):
            scaler.load_state_dict(state["scaler_state"])
        first_epoch, step, history = state["epoch"], state["step"], list(state["history"])
        best, since_best = dict(state["best"]), state.get("epochs_since_best", 0)
    model = distributed.wrap(network, group, torch_device, find_unused=kit.vit is None)

    # one fixed set of validation masks, so epochs compare like with like
    val_masks = group_masks(len(val_maps), *val_maps.shape[1:], np.random.default_rng([train_config.seed, 7_000_001]),
                            ratio=train_config.mask_ratio, group=train_config.mask_group)
    val_targets = proximity_targets(val_maps)
    val_unmasked = np.ones(val_maps.shape, dtype=np.uint8)
    per_rank = max(1, train_config.batch_size // group.world_size)
    epoch_maps = min(len(maps), train_config.maps_per_epoch) if train_config.maps_per_epoch else len(maps)
    steps_per_epoch = epoch_maps // (per_rank * group.world_size) or 1
    total_steps = steps_per_epoch * train_config.epochs

    initialised_from = str(init) if init is not None else (state or {}).get("initialised_from", "")

    def checkpoint(epoch: int) -> dict:
        return {
            "model_config": model_config.to_dict(), "train_config": train_config.to_dict(),
            "model_state": {k: v.detach().cpu() for k, v in network.state_dict().items()},
            "optimizer_state": optimizer.state_dict(), "scaler_state": scaler.state_dict() if scaler.is_enabled() else {},
            "epoch": epoch, "step": step, "best": best, "epochs_since_best": since_best, "history": history,
            "losses_active": kit.active, "notes": notes, "preset": preset_name, "seed": train_config.seed,
            "data": {"path": ", ".join(str(path) for path in data_paths), "paths": [str(path) for path in data_paths],
                     "train_maps": int(len(maps)), "val_maps": int(len(val_maps)),
                     "map_size": list(maps.shape[1:])},
            "device": torch_device.type, "world_size": group.world_size,
            "command": command or " ".join(sys.argv),
            "initialised_from": initialised_from,
            "versions": {"torch": str(torch.__version__), "python": platform.python_version()},
        }

    # without a live progress bar (a log file), report progress in lines
    interactive = progress is not None and progress.console.is_terminal
    stopped_early = False
    run_started = time.perf_counter()
    epoch_task = progress.add_task("epochs", total=train_config.epochs, completed=first_epoch,
                                   loss=float("nan"), rate=0.0) if progress else None
    network.train()
    for epoch in range(first_epoch, train_config.epochs):
        order_rng = np.random.default_rng([train_config.seed, epoch])
        mask_rng = np.random.default_rng([train_config.seed, epoch, group.rank, 1])
        torch.manual_seed(train_config.seed * 100_003 + epoch * 1_009 + group.rank)
        order = order_rng.permutation(len(maps))[:epoch_maps]
        step_task = progress.add_task(f"epoch {epoch + 1}/{train_config.epochs}", total=steps_per_epoch,
                                      loss=float("nan"), rate=0.0) if progress else None
        started, seen, running = time.perf_counter(), 0, 0.0
        for batch_index in range(steps_per_epoch):
            begin = (batch_index * group.world_size + group.rank) * per_rank
            chosen = np.sort(order[begin:begin + per_rank])
            occupancy, visible, target = make_batch(maps[chosen], mask_rng, train_config, torch_device)
            lr, weight_decay = schedule(train_config, step, total_steps, steps_per_epoch)
            for param_group in optimizer.param_groups:
                param_group["lr"], param_group["weight_decay"] = lr, weight_decay
            terms = compute_losses(model, occupancy, visible, target, train_config, kit, autocast)
            loss = terms["total"]
            if not torch.isfinite(loss):
                kept = f"{last_path} (after epoch {epoch})" if epoch > first_epoch or state else "none (first epoch)"
                raise TrainingStopped(f"training stopped: the loss became {float(loss.detach())} at epoch {epoch + 1}, "
                                      f"step {batch_index + 1}; last good checkpoint: {kept}")
            optimizer.zero_grad(set_to_none=True)
            scaler.scale(loss).backward()
            scaler.step(optimizer)
            scaler.update()
            step += 1
            if train_config.grid_update_every and step % train_config.grid_update_every == 0:
                update_kan_grids(network, occupancy * visible)
                distributed.broadcast_module(network, group)
            seen += len(chosen) * group.world_size
            value = float(loss.detach())
            running = value if batch_index == 0 else 0.98 * running + 0.02 * value
            rate = seen / (time.perf_counter() - started)
            if progress:
                progress.update(step_task, advance=1, loss=running, rate=rate)
            if not interactive and (batch_index + 1) % max(1, steps_per_epoch // 5) == 0:
                log(f"  epoch {epoch + 1}: step {batch_index + 1}/{steps_per_epoch}, loss {running:.4f}, "
                    f"{rate:.0f} maps/s")
        seconds = time.perf_counter() - started
        figures = validate(network, val_maps, val_masks, val_targets, torch_device, per_rank * 2)
        unmasked = validate(network, val_maps, val_unmasked, val_targets, torch_device, per_rank * 2)
        figures["val_unmasked_mse"] = unmasked["val_mse"]
        figures = {k: distributed.average(v, group, torch_device) for k, v in figures.items()}
        record = {"epoch": epoch + 1, "train_loss": running, **{k: float(v.detach()) for k, v in terms.items() if k != "total"},
                  **figures, "maps_per_s": seen / seconds, "seconds": seconds,
                  "peak_memory_mb": peak_memory_mb(torch_device), "lr": lr}
        history.append(record)
        improved = figures[criterion] < best.get(criterion, math.inf)
        if improved:
            best, since_best = {**figures, "epoch": epoch + 1}, 0
        else:
            since_best += 1
        if group.is_main:
            content = checkpoint(epoch + 1)
            save_checkpoint(last_path, content)
            if improved:
                save_checkpoint(out, content)
        distributed.barrier(group)
        if progress:
            progress.remove_task(step_task)
            progress.update(epoch_task, advance=1, loss=running, rate=record["maps_per_s"])
        log(f"epoch {epoch + 1}: loss {running:.4f}, val BCE {figures['val_bce']:.4f}, MSE {figures['val_mse']:.4f}, "
            f"PSNR {figures['val_psnr']:.2f} dB, SSIM {figures['val_ssim']:.4f}, unmasked MSE {figures['val_unmasked_mse']:.5f} "
            f"({10 * math.log10(1 / max(figures['val_unmasked_mse'], 1e-10)):.2f} dB), {record['maps_per_s']:.0f} maps/s, "
            f"peak {record['peak_memory_mb']:.0f} MB{' (best)' if improved else ''}")
        if since_best >= train_config.patience:
            log(f"stopping: {criterion} has not improved for {since_best} epochs (converged)")
            stopped_early = True
            break
        elapsed = time.perf_counter() - run_started
        if max_minutes and epoch + 1 < train_config.epochs and \
                elapsed + elapsed / (epoch + 1 - first_epoch) > max_minutes * 60:
            log(f"stopping after epoch {epoch + 1}: another epoch would pass the {max_minutes:g}-minute budget")
            stopped_early = True
            break
    distributed.stop(group)
    return TrainResult(out, last_path, len(history), best, history, notes, stopped_early)
