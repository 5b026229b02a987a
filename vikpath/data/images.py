"""Maps from plain files: a folder of images, an ``.npy`` stack, a folder
of same-sized MovingAI ``.map`` files (with ``.scen`` tasks if present), or
a folder of same-sized ROS maps (``.yaml`` + image, :mod:`vikpath.io.rosmap`).

Images follow :func:`vikpath.io.maps.read_image` (grey level below the
threshold = obstacle); a stack is (N, H, W) of 0/1 with 1 = obstacle.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.errors import InputError
from ..io.maps import load_numpy, read_image

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".gif", ".tif", ".tiff", ".pgm")


def read_npy_stack(path: str | Path) -> np.ndarray:
    """(N, H, W) uint8 maps from an ``.npy`` file of 0/1 (1 = obstacle)."""
    stack = load_numpy(path)
    if not isinstance(stack, np.ndarray):
        stack.close()
        raise InputError(f"{path}: expected an .npy array of maps, got an .npz archive")
    if stack.ndim == 2:
        stack = stack[None]
    if stack.ndim == 4 and stack.shape[1] == 1:
        stack = stack[:, 0]
    if stack.ndim != 3:
        raise InputError(f"{path}: expected maps (N, H, W), got shape {stack.shape}")
    if 0 in stack.shape:
        raise InputError(f"{path}: the stack is empty (shape {stack.shape})")
    if stack.dtype.kind not in "biuf":
        raise InputError(f"{path}: expected maps of 0/1 numbers, got dtype {stack.dtype}")
    if not np.isin(stack, (0, 1)).all():
        raise InputError(f"{path}: values other than 0 and 1 (1 = obstacle, 0 = free)")
    return stack.astype(np.uint8)


def ros_map_files(source: str | Path, *, required: bool = True) -> list[Path]:
    """The ROS map YAML files: ``source`` itself, or every ``.yaml``/``.yml``
    under the folder, sorted (empty, or an :class:`InputError` when
    ``required``, if there are none)."""
    source = Path(source)
    if source.is_file():
        return [source]
    files = sorted(p for p in source.rglob("*") if p.suffix.lower() in (".yaml", ".yml"))
    if not files and required:
        raise InputError(f"{source}: no ROS map .yaml files found")
    return files


def image_files(folder: str | Path) -> list[Path]:
    files = sorted(p for p in Path(folder).rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise InputError(f"{folder}: no image files found")
    return files


def read_image_folder(folder: str | Path, progress=None) -> tuple[list[Path], np.ndarray]:
    """All images under ``folder`` (sorted), which must share one size."""
    files = image_files(folder)
    maps = []
    for path in files:
        grid = read_image(str(path))
        if maps and grid.shape != maps[0].shape:
            raise InputError(f"{path}: {grid.shape[1]}x{grid.shape[0]} pixels, but {files[0]} is "
                             f"{maps[0].shape[1]}x{maps[0].shape[0]}; all maps must share one size")
        maps.append(grid)
        if progress is not None:
            progress(1)
    return files, np.stack(maps)
