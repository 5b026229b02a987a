"""Procedurally generated occupancy maps (1 = obstacle, 0 = free).

Four kinds echo the obstacle families of the MP data set: scattered
``forest`` blobs, U-shaped ``bugtraps``, walls with narrow ``gaps`` and a
``maze`` of corridors. They are the embedded default when no public data is
around, and what tests and examples use. Files built from them say
``synthetic`` in their attributes.

Every map has one connected free region: free pockets that the largest
4-connected free region cannot reach are filled in, so any two free cells can
serve as a start and a goal.

>>> import numpy as np
>>> grid = synthetic_map("maze", 32, 32, rng=np.random.default_rng(39))
>>> grid.shape, grid.dtype, set(np.unique(grid).tolist()) <= {0, 1}
((32, 32), dtype('uint8'), True)
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

SYNTHETIC_KINDS = ("forest", "bugtraps", "gaps", "maze")


def synthetic_map(kind: str, height: int = 64, width: int = 64, *,
                  rng: np.random.Generator) -> np.ndarray:
    """One (height, width) uint8 map of ``kind`` (see :data:`SYNTHETIC_KINDS`)."""
    if kind not in _GENERATORS:
        raise InputError(f"unknown synthetic kind {kind!r}; use one of {', '.join(SYNTHETIC_KINDS)}")
    if height < 8 or width < 8:
        raise InputError(f"synthetic maps need at least 8x8 cells, got {height}x{width}")
    for _ in range(20):  # a rare draw can be nearly all wall; draw again
        grid = _GENERATORS[kind](height, width, rng)
        grid = keep_largest_free_region(grid)
        if (grid == 0).mean() >= 0.4:
            return grid
    return grid


def synthetic_maps(n: int, height: int = 64, width: int = 64, *, seed: int = 39,
                   kinds: tuple[str, ...] = SYNTHETIC_KINDS) -> np.ndarray:
    """``n`` maps (n, height, width) uint8, cycling through ``kinds`` in turn;
    the same seed gives the same maps."""
    if n < 0:
        raise InputError(f"number of maps must be >= 0, got {n}")
    if not kinds:
        raise InputError("no synthetic kinds given")
    rng = np.random.default_rng(seed)
    maps = np.empty((n, height, width), dtype=np.uint8)
    for index in range(n):
        maps[index] = synthetic_map(kinds[index % len(kinds)], height, width, rng=rng)
    return maps


def keep_largest_free_region(grid: np.ndarray) -> np.ndarray:
    """Fill every free cell outside the largest 4-connected free region."""
    from scipy import ndimage

    labels, count = ndimage.label(grid == 0)
    if count <= 1:
        return grid
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0  # label 0 is the obstacles
    return np.where(labels == sizes.argmax(), 0, 1).astype(np.uint8)


def _forest(height: int, width: int, rng: np.random.Generator,
            density: tuple[float, float] = (0.12, 0.25)) -> np.ndarray:
    """Round and square blobs scattered over about a fifth of the map."""
    grid = np.zeros((height, width), dtype=np.uint8)
    rows, cols = np.mgrid[0:height, 0:width]
    target = rng.uniform(*density)
    scale = max(1, min(height, width) // 32)
    while grid.mean() < target:
        radius = rng.integers(1, 4) * scale
        cy, cx = rng.integers(0, height), rng.integers(0, width)
        if rng.random() < 0.5:
            blob = (rows - cy) ** 2 + (cols - cx) ** 2 <= radius ** 2
        else:
            blob = (abs(rows - cy) <= radius) & (abs(cols - cx) <= radius)
        grid[blob] = 1
    return grid


def _bugtraps(height: int, width: int, rng: np.random.Generator) -> np.ndarray:
    """A few U-shaped traps (three walls of a box, open on a random side)."""
    grid = np.zeros((height, width), dtype=np.uint8)
    side = min(height, width)
    for _ in range(rng.integers(1, 4)):
        box_h = rng.integers(side // 5, side // 2)
        box_w = rng.integers(side // 5, side // 2)
        top = rng.integers(1, height - box_h - 1)
        left = rng.integers(1, width - box_w - 1)
        thick = max(1, side // 32)
        box = np.zeros((box_h, box_w), dtype=np.uint8)
        box[:thick, :] = box[-thick:, :] = 1
        box[:, :thick] = box[:, -thick:] = 1
        opening = rng.integers(4)  # the open side: top, right, bottom, left
        inner_h, inner_w = slice(thick, box_h - thick), slice(thick, box_w - thick)
        if opening == 0:
            box[:thick, inner_w] = 0
        elif opening == 1:
            box[inner_h, -thick:] = 0
        elif opening == 2:
            box[-thick:, inner_w] = 0
        else:
            box[inner_h, :thick] = 0
        grid[top:top + box_h, left:left + box_w] |= box
    return grid | _forest(height, width, rng, density=(0.0, 0.06))


def _gaps(height: int, width: int, rng: np.random.Generator) -> np.ndarray:
    """Walls across the map, each pierced by one or two narrow gaps."""
    grid = np.zeros((height, width), dtype=np.uint8)
    vertical = rng.random() < 0.5
    length, across = (height, width) if vertical else (width, height)
    count = rng.integers(1, 4)
    thick = max(1, across // 32)
    positions = np.sort(rng.choice(np.arange(across // 6, across - across // 6),
                                   size=count, replace=False))
    for position in positions:
        wall = np.ones(length, dtype=bool)
        for _ in range(rng.integers(1, 3)):
            gap = rng.integers(2, max(3, length // 10) + 1)
            start = rng.integers(0, length - gap)
            wall[start:start + gap] = False
        for offset in range(thick):
            line = min(position + offset, across - 1)
            if vertical:
                grid[wall, line] = 1
            else:
                grid[line, wall] = 1
    return grid


def _maze(height: int, width: int, rng: np.random.Generator) -> np.ndarray:
    """A perfect maze (randomised depth-first search) with corridors a few cells wide."""
    corridor = int(rng.integers(2, 5)) if min(height, width) >= 32 else 1
    pitch = corridor + 1  # a corridor and one wall cell
    cells_y, cells_x = max(1, (height - 1) // pitch), max(1, (width - 1) // pitch)
    grid = np.ones((height, width), dtype=np.uint8)
    visited = np.zeros((cells_y, cells_x), dtype=bool)
    stack = [(int(rng.integers(cells_y)), int(rng.integers(cells_x)))]
    visited[stack[0]] = True

    def carve(cy: int, cx: int) -> None:
        grid[1 + cy * pitch:1 + cy * pitch + corridor, 1 + cx * pitch:1 + cx * pitch + corridor] = 0

    carve(*stack[0])
    while stack:
        cy, cx = stack[-1]
        options = [(cy + dy, cx + dx) for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1))
                   if 0 <= cy + dy < cells_y and 0 <= cx + dx < cells_x and not visited[cy + dy, cx + dx]]
        if not options:
            stack.pop()
            continue
        ny, nx = options[rng.integers(len(options))]
        visited[ny, nx] = True
        carve(ny, nx)
        # open the wall between the two cells
        top, left = 1 + min(cy, ny) * pitch, 1 + min(cx, nx) * pitch
        bottom = 1 + max(cy, ny) * pitch + corridor
        right = 1 + max(cx, nx) * pitch + corridor
        grid[top:bottom, left:right] = 0
        stack.append((ny, nx))
    # knock out a few extra walls so there is more than one route
    for _ in range(cells_y * cells_x // 8):
        y, x = int(rng.integers(1, height - 1)), int(rng.integers(1, width - 1))
        grid[y, x] = 0
    return grid


_GENERATORS = {"forest": _forest, "bugtraps": _bugtraps, "gaps": _gaps, "maze": _maze}
