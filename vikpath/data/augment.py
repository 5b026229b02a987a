"""Augmented copies of maps: quarter-turn rotations, mirrors, translations.

An *augmentation* is ``(quarter_turns, mirrored, dy, dx)``: mirror left–right
(if ``mirrored``), rotate by ``quarter_turns`` × 90° counter-clockwise, then
shift by ``dy`` rows and ``dx`` columns. A shift repeats the edge rows and
columns into the cells it uncovers (walls that reach the border keep
reaching it), so the map keeps its size.

The paper's counts: MP 1,000 originals × 36 = 4 rotations × 9 translations;
BF and TMP ask for mirroring and rotation (8 distinct copies) and reach
their 64 and 16 copies per original with translations as well.
"""

from __future__ import annotations

from itertools import product
from typing import NamedTuple

import numpy as np

from ..core.errors import InputError


class Augmentation(NamedTuple):
    quarter_turns: int
    mirrored: bool
    dy: int
    dx: int


def translation_offsets(count: int, step: int) -> list[tuple[int, int]]:
    """The first ``count`` shifts of a square spiral, ``step`` cells apart:
    (0, 0), its 4 axis neighbours, its 4 diagonal ones, then the next ring.
    ``translation_offsets(9, 4)`` is the full 3×3 grid of shifts by -4, 0, 4."""
    offsets = [(0, 0)]
    ring = 1
    while len(offsets) < count:
        cells = [(dy, dx) for dy in range(-ring, ring + 1) for dx in range(-ring, ring + 1)
                 if max(abs(dy), abs(dx)) == ring]
        # axis neighbours first, then by how far they are, then in reading order
        cells.sort(key=lambda c: (min(abs(c[0]), abs(c[1])) != 0, abs(c[0]) + abs(c[1]), c))
        offsets.extend((dy * step, dx * step) for dy, dx in cells)
        ring += 1
    return offsets[:count]


def augmentations(copies: int, *, rotations: bool = True, mirrors: bool = True,
                  translation_step: int = 4) -> list[Augmentation]:
    """``copies`` distinct augmentations, identity first: every rotation and
    mirror combination that is enabled, then translations as needed."""
    if copies < 1:
        raise InputError(f"copies per original must be >= 1, got {copies}")
    turns = range(4) if rotations else range(1)
    flips = (False, True) if mirrors else (False,)
    orientations = list(product(flips, turns))
    n_shifts = -(-copies // len(orientations))
    if n_shifts > 1 and translation_step < 1:
        raise InputError(f"{copies} copies need translations, but the translation step is "
                         f"{translation_step}; raise it or allow more rotations/mirrors")
    shifts = translation_offsets(n_shifts, translation_step)
    chosen = [Augmentation(t, m, dy, dx) for dy, dx in shifts for m, t in orientations]
    return chosen[:copies]


def apply(grid: np.ndarray, augmentation: Augmentation) -> np.ndarray:
    """One augmented copy of ``grid`` (H, W); a rotation of a non-square map
    swaps H and W."""
    return _apply_to_stack(np.asarray(grid)[None], augmentation)[0]


def _apply_to_stack(maps: np.ndarray, augmentation: Augmentation) -> np.ndarray:
    """The same augmentation of every map of a stack (N, H, W)."""
    turns, mirrored, dy, dx = augmentation
    out = maps[:, :, ::-1] if mirrored else maps
    out = np.rot90(out, turns, axes=(1, 2))
    if dy or dx:
        height, width = out.shape[1:]
        if abs(dy) >= height or abs(dx) >= width:
            raise InputError(f"translation ({dy}, {dx}) is as large as the map ({height}x{width})")
        padded = np.pad(out, ((0, 0), (abs(dy), abs(dy)), (abs(dx), abs(dx))), mode="edge")
        top, left = abs(dy) - dy, abs(dx) - dx
        out = padded[:, top:top + height, left:left + width]
    return np.ascontiguousarray(out)


def augment_all(maps: np.ndarray, chosen: list[Augmentation]) -> np.ndarray:
    """(N × len(chosen), H, W): the copies of map 0 first, then of map 1, …
    so copies of one original sit together (and stay in its split)."""
    maps = np.asarray(maps)
    copies = [_apply_to_stack(maps, augmentation) for augmentation in chosen]
    # (copies, N, H, W) -> (N, copies, H, W): copies of one original side by side
    return np.stack(copies, axis=1).reshape((-1,) + copies[0].shape[1:])
