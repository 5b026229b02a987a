"""The original MP (motion planning) PNGs, resized as Neural A* resized them.

Layout: ``<type>/{train,validation,test}/<id>.png``, 201×201, 255 = free,
0 = obstacle (``single_bugtrap`` is RGBA with R = G = B). Neural A* made its
32×32 maps with: greyscale, bicubic resize, then Otsu's threshold computed on
the image scaled to [0, 1] (as ``skimage.filters.threshold_otsu`` does on a
float image: 256 histogram bins spanning its min..max), ``> threshold`` =
free. :func:`resize_like_neural_astar` reproduces ``arr_0`` of their npz
files exactly at 32×32 (checked in the tests); we use the same recipe at
64×64.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.errors import InputError

MP_TYPES = ("alternating_gaps", "bugtrap_forest", "forest", "gaps_and_forest",
            "mazes", "multiple_bugtraps", "shifting_gaps", "single_bugtrap")
SPLIT_FOLDERS = {"train": "train", "val": "validation", "test": "test"}


def otsu_threshold(values: np.ndarray, bins: int = 256) -> float:
    """Otsu's threshold of a float array, computed as scikit-image 0.2x does."""
    values = np.asarray(values, dtype=np.float64).ravel()
    low, high = values.min(), values.max()
    if low == high:
        return float(low)
    counts, edges = np.histogram(values, bins=bins, range=(low, high))
    centres = (edges[:-1] + edges[1:]) / 2.0
    counts = counts.astype(np.float64)
    weight_below = np.cumsum(counts)
    weight_above = np.cumsum(counts[::-1])[::-1]
    mean_below = np.cumsum(counts * centres) / weight_below
    mean_above = (np.cumsum((counts * centres)[::-1]) / weight_above[::-1])[::-1]
    between = weight_below[:-1] * weight_above[1:] * (mean_below[:-1] - mean_above[1:]) ** 2
    return float(centres[np.argmax(between)])


def resize_like_neural_astar(path: Path, size: int) -> np.ndarray:
    """Occupancy (size, size) uint8, 1 = obstacle, from one MP PNG."""
    from PIL import Image

    from ..io.images import open_image

    with open_image(path, str(path)) as image:
        if image.width != image.height:  # MP maps are 201x201; resizing would distort
            raise InputError(f"{path}: {image.width}x{image.height} pixels; an MP map is square")
        grey = image.convert("L").resize((size, size), Image.Resampling.BICUBIC)
    scaled = np.asarray(grey, dtype=np.float64) / 255.0
    if scaled.min() == scaled.max():  # all free or all wall: no threshold to find
        return np.full((size, size), 0 if scaled.min() > 0.5 else 1, dtype=np.uint8)
    return (scaled <= otsu_threshold(scaled)).astype(np.uint8)


def mp_png_paths(root: Path, kind: str, split: str) -> list[Path]:
    """The PNGs of one type and split, in id order."""
    folder = Path(root) / kind / SPLIT_FOLDERS[split]
    if not folder.is_dir():
        raise InputError(f"{root} is not an MP originals folder: {folder} is missing "
                         f"(expected <type>/{{train,validation,test}}/<id>.png)")
    paths = list(folder.glob("*.png"))
    try:
        return sorted(paths, key=lambda p: int(p.stem))
    except ValueError:
        return sorted(paths)


def is_mp_originals(root: Path) -> bool:
    return any((Path(root) / kind / "train").is_dir() for kind in MP_TYPES)


def read_mp_originals(paths: list[Path], size: int, progress=None) -> np.ndarray:
    """(len(paths), size, size) uint8 maps; ``progress(1)`` after each file."""
    maps = np.empty((len(paths), size, size), dtype=np.uint8)
    for index, path in enumerate(paths):
        maps[index] = resize_like_neural_astar(path, size)
        if progress is not None:
            progress(1)
    return maps
