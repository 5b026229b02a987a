"""The paper's Table 4: how well each trained backbone reconstructs R(I).

``vikpath reconstruction DATA.h5 MODEL.pt...`` scores every model on the same
maps of one split (``val`` by default: the models never trained on it), two
ways:

- *masked*: the input is group-masked as in training (Section 3.2.1; the
  masks are drawn once, with ``seed``, and shared by all models), exactly the
  training log's validation;
- *unmasked*: the whole map goes in, as ``vikpath plan`` uses the model.

Both compare P with the self-supervision target R(I) over the whole map:
MSE, PSNR and SSIM per map (``vikpath.model.losses``: PSNR on [0, 1], SSIM
with an 11 x 11 Gaussian window, sigma 1.5), averaged over the maps. Beside
them, ``split_psnr``: the PSNR of the MSE over every cell of the split, the
other convention (a mean of per-map PSNRs weights well-reconstructed maps
by their large PSNR; the split's MSE weights every cell alike). The
paper does not say which protocol its Table 4 used; its printed values are
kept in :data:`PAPER_TABLE4` for comparison.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.errors import InputError
from ..core.version import __version__
from ..io import strict_json
from ..io.store import atomic_path, check_writable, file_sha256, read_maps

#: The paper's Table 4 (MSE, PSNR dB, SSIM), by data set and backbone.
PAPER_TABLE4 = {
    "MP": {"vit": (0.0534, 22.7308, 0.7052), "mamba": (0.1269, 12.7986, 0.6241),
           "kansformer": (0.0325, 24.8953, 0.7893)},
    "BF": {"vit": (0.0583, 22.3611, 0.6896), "mamba": (0.1365, 14.3792, 0.6473),
           "kansformer": (0.0292, 25.3793, 0.8074)},
    "TMP": {"vit": (0.0216, 26.6776, 0.8425), "mamba": (0.0817, 15.9879, 0.7042),
            "kansformer": (0.0123, 29.1451, 0.9066)},
}

BACKBONE_NAMES = {"vit": "Vision Transformer", "mamba": "Vision Mamba",
                  "kansformer": "Vision Kansformer"}
PROTOCOLS = ("masked", "unmasked")
METRICS = ("mse", "psnr", "ssim")


@dataclass
class ReconstructionRow:
    model: str                 # the file as given
    sha256: str
    backbone: str
    parameters: int
    trained_on: str            # the training data's file name, from the model file
    epochs: int | None
    scores: dict = field(default_factory=dict)  # protocol -> {"mse", "psnr", "ssim"}


def score_models(data: str | Path, model_paths: list, *, split: str = "val", limit: int = 0,
                 seed: int = 39, batch_size: int = 128, device: str = "cpu") -> tuple[list, dict]:
    """Rows of :class:`ReconstructionRow` and the run's settings."""
    import torch

    from ..model.checkpoint import read_checkpoint
    from ..model.inference import load_torch_network
    from ..model.masking import group_masks
    from ..model.presets import TrainConfig
    from ..model.training import proximity_targets, validate

    if not model_paths:
        raise InputError("give at least one MODEL.pt to score")
    if limit < 0:
        raise InputError(f"--limit must be >= 0, got {limit}")
    maps = read_maps(data, split)
    if limit:
        maps = maps[:limit]
    if len(maps) == 0:
        raise InputError(f"{data}: split {split!r} has no maps")
    defaults = TrainConfig()
    masks = {
        "masked": group_masks(len(maps), *maps.shape[1:], np.random.default_rng(seed),
                              ratio=defaults.mask_ratio, group=defaults.mask_group),
        "unmasked": np.ones(maps.shape, dtype=np.uint8),
    }
    targets = proximity_targets(maps)
    rows = []
    for path in model_paths:
        network = load_torch_network(path, device=device)
        content = read_checkpoint(path)
        row = ReconstructionRow(
            model=str(path), sha256=network.vikpath_info["model_sha256"],
            backbone=network.config.backbone, parameters=sum(p.numel() for p in network.parameters()),
            trained_on=trained_on(content.get("data") or {}),
            epochs=content.get("epoch"))
        for protocol in PROTOCOLS:
            figures = validate(network, maps, masks[protocol], targets, torch.device(device), batch_size)
            row.scores[protocol] = {name: figures[f"val_{name}"] for name in METRICS}
            # The split as one field of cells (every map has the same size, so
            # its MSE is the maps' mean MSE): the PSNR of that MSE, the figure
            # for the map P the planner reads, beside the maps' mean PSNR.
            row.scores[protocol]["split_psnr"] = split_psnr(figures["val_mse"])
        rows.append(row)
    settings = {"data": str(data), "data_sha256": file_sha256(data), "split": split,
                "n_maps": int(len(maps)), "seed": seed, "mask_ratio": list(defaults.mask_ratio),
                "mask_group": list(defaults.mask_group), "vikpath_version": __version__}
    return rows, settings


def trained_on(data: dict) -> str:
    """The training stores' file names, from a checkpoint's ``data`` record."""
    paths = data.get("paths") or [data.get("path", "?")]
    return " + ".join(Path(str(path)).name for path in paths)


def split_psnr(mse: float) -> float:
    """10 log10(1 / MSE) of the MSE over every cell of a split (inf at 0)."""
    return float("inf") if mse <= 0 else float(10.0 * np.log10(1.0 / mse))


def _best_two(values: list[float], larger_is_better: bool) -> tuple[int | None, int | None]:
    order = sorted(range(len(values)), key=lambda i: -values[i] if larger_is_better else values[i])
    return (order[0] if order else None), (order[1] if len(order) > 1 else None)


def check_paper(paper: str | None) -> None:
    """InputError unless ``paper`` names a data set of the paper's Table 4 (or is None)."""
    if paper is not None and paper not in PAPER_TABLE4:
        raise InputError(f"unknown --paper {paper!r} (known: {', '.join(PAPER_TABLE4)})")


def markdown_table(rows: list, paper: str | None = None) -> str:
    """Table 4's layout: one row per model, masked and unmasked MSE / PSNR /
    SSIM, best **bold**, second underlined; the paper's values beside them."""
    check_paper(paper)
    header = ["model", "backbone", "parameters", "trained on"]
    header += [f"{protocol} {metric.upper()}" for protocol in PROTOCOLS for metric in METRICS]
    header.append("unmasked PSNR of the split's MSE")
    if paper:
        header.append(f"paper ({paper}): MSE / PSNR / SSIM")
    cells = [[f"`{r.model}`", BACKBONE_NAMES.get(r.backbone, r.backbone), f"{r.parameters / 1e6:.2f} M",
              f"{r.trained_on}, {r.epochs} epochs"] for r in rows]
    for protocol in PROTOCOLS:
        for metric in METRICS:
            values = [r.scores[protocol][metric] for r in rows]
            best, second = _best_two(values, larger_is_better=metric != "mse")
            for i, value in enumerate(values):
                text = f"{value:.4f}" if metric != "psnr" else f"{value:.2f}"
                cells[i].append(f"**{text}**" if i == best and len(rows) > 1
                                else f"<u>{text}</u>" if i == second and len(rows) > 2 else text)
    for i, r in enumerate(rows):
        cells[i].append(f"{r.scores['unmasked']['split_psnr']:.2f}")
    if paper:
        for i, r in enumerate(rows):
            printed = PAPER_TABLE4[paper].get(r.backbone)
            cells[i].append("—" if printed is None else f"{printed[0]:.4f} / {printed[1]:.2f} / {printed[2]:.4f}")
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in cells]
    return "\n".join(lines) + "\n"


def reconstruction_command(data, model_paths: list, *, split: str, limit: int, seed: int,
                           batch_size: int, threads: int, device: str, markdown=None,
                           json_path=None, paper: str | None = None, echo=print) -> list:
    """What ``vikpath reconstruction`` does with its options: score, write the
    requested files, print the table. The CLI only parses."""
    check_paper(paper)  # before the slow part
    from ..model.inference import resolve_device

    device = resolve_device(device)
    if not 0 <= threads <= (os.cpu_count() or 1) * 4:
        raise InputError(f"--threads must be in 0..{(os.cpu_count() or 1) * 4} (0: torch's default), got {threads}")
    if batch_size < 1 or limit < 0:
        raise InputError(f"--batch-size must be >= 1 and --limit >= 0, got {batch_size} and {limit}")
    for target in (markdown, json_path):
        if target is not None:
            check_writable(target)
    if threads:
        import torch

        torch.set_num_threads(threads)
    rows, settings = score_models(data, list(model_paths), split=split, limit=limit, seed=seed,
                                  batch_size=batch_size, device=device)
    table = markdown_table(rows, paper)
    if markdown is not None:
        with atomic_path(markdown) as tmp:
            Path(tmp).write_text(table)
    if json_path is not None:
        document = {"settings": settings, "rows": [vars(row) for row in rows]}
        with atomic_path(json_path) as tmp:
            Path(tmp).write_text(strict_json.dumps(document, indent=2))
    echo(f"{Path(data).name} [{split}], {settings['n_maps']} maps; masked: seed {seed}, "
         f"{settings['mask_ratio'][0]:.0%}-{settings['mask_ratio'][1]:.0%} of each map hidden")
    echo(table.rstrip("\n"))
    return rows
