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

from ..core.errors import InputError

SYNTHETIC_KINDS = ("forest", "bugtraps", "gaps", "maze")
"""The MP-like kinds: the default of ``vikpath prepare synthetic``."""
ENVIRONMENT_KINDS = ("rooms", "corridors", "streets", "caves", "open", "mixed")
"""Kinds that imitate game and city maps (rooms, corridors, street grids, caves, open land)."""
ALL_SYNTHETIC_KINDS = SYNTHETIC_KINDS + ENVIRONMENT_KINDS


def synthetic_map(kind: str, height: int = 64, width: int = 64, *,
                  rng: np.random.Generator) -> np.ndarray:
    """One (height, width) uint8 map of ``kind`` (see :data:`ALL_SYNTHETIC_KINDS`)."""
    if kind not in _GENERATORS:
        raise InputError(f"unknown synthetic kind {kind!r}; use one of {', '.join(ALL_SYNTHETIC_KINDS)}")
    if height < 8 or width < 8:
        raise InputError(f"synthetic maps need at least 8x8 cells, got {height}x{width}")
    for _ in range(20):  # a rare draw can be nearly all wall; draw again
        grid = _GENERATORS[kind](height, width, rng)
        grid = keep_largest_free_region(grid)
        if (grid == 0).mean() >= 0.4:
            return grid
    return grid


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



# --- kinds that imitate game and city maps ---------------------------------
#
# Each generator below draws every size from ``rng`` in ranges given for a
# 64-cell map side (scaled with the side), builds a canvas a little larger
# than the map and crops it at a random offset, so rooms, blocks and caverns
# are cut by the map edge as in a crop of a larger map; the crop is then
# mirrored and (square maps) transposed at random, which with the mirrors
# gives all eight quarter-turn rotations and reflections.


def _randint(rng: np.random.Generator, low: float, high: float) -> int:
    """An integer in [low, high] (both rounded; high is raised to low if below)."""
    low = int(round(low))
    return int(rng.integers(low, max(low, int(round(high))) + 1))


def _canvas_side(height: int, width: int, rng: np.random.Generator) -> int:
    side = max(height, width)
    return side + _randint(rng, side // 8, side // 2)


def _crop(canvas: np.ndarray, height: int, width: int, rng: np.random.Generator) -> np.ndarray:
    """A (height, width) window of ``canvas`` at a random offset, in a random orientation."""
    top = int(rng.integers(0, canvas.shape[0] - height + 1))
    left = int(rng.integers(0, canvas.shape[1] - width + 1))
    return _orient(canvas[top:top + height, left:left + width], rng)


def _orient(grid: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    flips = rng.integers(0, 2, size=3)
    if flips[0]:
        grid = grid[::-1]
    if flips[1]:
        grid = grid[:, ::-1]
    if flips[2] and grid.shape[0] == grid.shape[1]:
        grid = grid.T
    return np.ascontiguousarray(grid, dtype=np.uint8)


def _paint_disk(grid: np.ndarray, cy: float, cx: float, ry: float, rx: float, value: int) -> None:
    """Set the cells of an axis-aligned ellipse (radii ry, rx) to ``value``."""
    top, bottom = max(0, int(cy - ry)), min(grid.shape[0], int(cy + ry) + 1)
    left, right = max(0, int(cx - rx)), min(grid.shape[1], int(cx + rx) + 1)
    if top >= bottom or left >= right:
        return
    ys = (np.arange(top, bottom) - cy)[:, None] / max(ry, 0.5)
    xs = (np.arange(left, right) - cx)[None, :] / max(rx, 0.5)
    grid[top:bottom, left:right][ys ** 2 + xs ** 2 <= 1.0] = value


def _paint_segment(grid: np.ndarray, y0: float, x0: float, y1: float, x1: float,
                   width: float, value: int) -> None:
    """Set the cells within width/2 of the segment (y0, x0)-(y1, x1) to ``value``."""
    half = max(width, 1.0) / 2.0
    top, bottom = max(0, int(min(y0, y1) - half)), min(grid.shape[0], int(max(y0, y1) + half) + 1)
    left, right = max(0, int(min(x0, x1) - half)), min(grid.shape[1], int(max(x0, x1) + half) + 1)
    if top >= bottom or left >= right:
        return
    ys = np.arange(top, bottom, dtype=float)[:, None]
    xs = np.arange(left, right, dtype=float)[None, :]
    dy, dx = y1 - y0, x1 - x0
    t = np.clip(((ys - y0) * dy + (xs - x0) * dx) / max(dy * dy + dx * dx, 1e-9), 0.0, 1.0)
    near = (ys - y0 - t * dy) ** 2 + (xs - x0 - t * dx) ** 2 <= half * half
    grid[top:bottom, left:right][near] = value


def _neighbour_count(grid: np.ndarray) -> np.ndarray:
    """Walls in each cell's 3x3 neighbourhood (itself included), edges reflected."""
    padded = np.pad(grid.astype(np.uint8), 1, mode="reflect")
    h, w = grid.shape
    return sum(padded[dy:dy + h, dx:dx + w] for dy in range(3) for dx in range(3))


def _rooms(height: int, width: int, rng: np.random.Generator) -> np.ndarray:
    """Indoor game levels (dungeons, Dragon Age interiors): rectangular rooms.

    A binary space partition cuts the canvas into rooms at least 4-20 cells
    wide (drawn per map, for a 64-cell side); each cut is a wall 1-4 cells
    thick (per map, varied by one per wall) with 1-3 doorways 1-6 cells
    wide. With probability 0-0.35 per cut the wall is left out, merging rooms
    into large halls; halls sometimes get a row of pillars. Rooms that the
    doors leave unreachable become solid, as unused space does in game maps.
    """
    scale = max(height, width) / 64
    side = _canvas_side(height, width, rng)
    grid = np.zeros((side, side), dtype=np.uint8)
    min_room = _randint(rng, max(3, 4 * scale), max(4, 20 * scale))
    base_thick = _randint(rng, 1, min(4, max(1, min_room // 3)))
    hall_p = rng.uniform(0.0, 0.35)
    stop_p = rng.uniform(0.0, 0.3)
    max_door = _randint(rng, 1, max(1, 6 * scale))
    if rng.random() < 0.5:
        hall_p = 0.0  # half the maps are all rooms, no halls
    stack = [(0, 0, side, side)]
    while stack:
        y0, x0, y1, x1 = stack.pop()
        thick = int(np.clip(base_thick + rng.integers(-1, 2), 1, 4))
        room_h, room_w = y1 - y0, x1 - x0
        can = [room_h >= 2 * min_room + thick, room_w >= 2 * min_room + thick]
        if not any(can) or (room_h * room_w < (4 * min_room) ** 2 and rng.random() < stop_p):
            continue
        across = 0 if can[0] and (not can[1] or rng.random() < room_h / (room_h + room_w)) else 1
        lo, hi = (y0, y1) if across == 0 else (x0, x1)
        cut = int(rng.integers(lo + min_room, hi - min_room - thick + 1))
        length = room_w if across == 0 else room_h
        if rng.random() >= hall_p:
            wall = np.ones(length, dtype=bool)
            for _ in range(_randint(rng, 1, 1 + (length > 40 * scale) + (length > 80 * scale))):
                door = _randint(rng, 1, min(max_door, max(1, length // 3)))
                start = int(rng.integers(0, max(1, length - door)))
                wall[start:start + door] = False
            if across == 0:
                grid[cut:cut + thick, x0:x1][:, wall] = 1
            else:
                grid[y0:y1, cut:cut + thick][wall, :] = 1
        elif length > 6 and rng.random() < 0.3:  # pillars along the missing wall
            pitch = _randint(rng, 3, 8)
            for position in range(int(rng.integers(1, pitch + 1)), length - 1, pitch):
                if across == 0:
                    grid[cut:cut + thick, x0 + position] = 1
                else:
                    grid[y0 + position, cut:cut + thick] = 1
        if across == 0:
            stack += [(y0, x0, cut, x1), (cut + thick, x0, y1, x1)]
        else:
            stack += [(y0, x0, y1, cut), (y0, cut + thick, y1, x1)]
    crop = _crop(grid, height, width, rng)
    if crop.mean() < 0.03 and min(height, width) >= 16:  # one hall filling the map: not a room map
        return _rooms(height, width, rng)
    return crop


def _corridors(height: int, width: int, rng: np.random.Generator) -> np.ndarray:
    """Corridors and tunnels through solid rock (dungeon and mine levels).

    A random tree of corridors grows from one point: each new corridor leaves
    a corridor end or junction at a right angle (or, with probability 0-0.4
    per map, at any angle), is 4-40 cells long and 1-8 cells wide (the map
    draws its own width range), and 10-60 % of corridor ends open into a
    chamber 4-14 cells across. A corridor that would run through open space
    is not dug (no parallel twins or lattices); where that keeps happening,
    corridors grow wider, and all corridors are widened by a cell at a time
    until at least 40-45 % of the map is free. Branches that are never extended are dead ends; a
    few extra corridors join two ends into loops. Growth stops when 40-65 %
    of the map is free.
    """
    scale = max(height, width) / 64
    side = _canvas_side(height, width, rng)
    grid = np.ones((side, side), dtype=np.uint8)
    top, left = int(rng.integers(0, side - height + 1)), int(rng.integers(0, side - width + 1))
    window = grid[top:top + height, left:left + width]
    narrow = _randint(rng, 1, 3)
    wide = _randint(rng, narrow, 8)
    diagonal_p = rng.choice([0.0, rng.uniform(0.0, 0.4)])
    chamber_p = rng.uniform(0.1, 0.6)
    loop_p = rng.uniform(0.0, 0.15)
    target = rng.uniform(0.4, 0.65)
    nodes = [(top + rng.uniform(0, height), left + rng.uniform(0, width))]
    rejected = 0
    for _ in range(150):
        if (window == 0).mean() >= target:
            break
        y0, x0 = nodes[int(rng.integers(len(nodes)))]
        angle = (rng.uniform(0, 2 * np.pi) if rng.random() < diagonal_p
                 else rng.integers(4) * np.pi / 2)
        length = rng.uniform(4, 40) * scale
        y1 = float(np.clip(y0 + length * np.sin(angle), 0, side - 1))
        x1 = float(np.clip(x0 + length * np.cos(angle), 0, side - 1))
        corridor = _randint(rng, narrow, wide) if rng.random() < 0.3 else narrow + (wide - narrow) * rng.random() ** 3
        if _runs_through_open_space(grid, y0, x0, y1, x1, corridor):
            rejected += 1  # keep corridors apart: no parallel twins, no lattices
            if rejected % 8 == 0:  # crowded: grow wider corridors and more chambers
                narrow, wide = min(8, narrow + 1), min(8, wide + 1)
                chamber_p = min(0.8, chamber_p + 0.1)
            continue
        _paint_corridor(grid, y0, x0, y1, x1, corridor)
        if rng.random() < chamber_p:
            size_y, size_x = rng.uniform(2, 7, size=2) * max(scale, 0.5)
            if rng.random() < 0.5:
                _paint_disk(grid, y1, x1, size_y, size_x, 0)
            else:
                grid[max(0, int(y1 - size_y)):int(y1 + size_y) + 1, max(0, int(x1 - size_x)):int(x1 + size_x) + 1] = 0
        if len(nodes) > 3 and rng.random() < loop_p:
            y2, x2 = nodes[int(rng.integers(len(nodes)))]
            if _runs_through_open_space(grid, y1, x1, y1, x2, narrow):
                nodes.append((y1, x1))
                continue
            _paint_corridor(grid, y1, x1, y1, x2, narrow)
            _paint_corridor(grid, y1, x2, y2, x2, narrow)
        nodes.append((y1, x1))
    while (window == 0).mean() < min(target, 0.45):  # still crowded: widen every corridor by one
        # in all four directions: grown only down and right, corridors lying
        # above or left of the window would never reach it (an endless loop)
        free = grid == 0
        grown = free.copy()
        grown[1:] |= free[:-1]
        grown[:-1] |= free[1:]
        grown[:, 1:] |= free[:, :-1]
        grown[:, :-1] |= free[:, 1:]
        if not grown.any():
            grown[top + height // 2, left + width // 2] = True
        grid[grown] = 0
    return _orient(window, rng)


def _runs_through_open_space(grid: np.ndarray, y0: float, x0: float, y1: float, x1: float,
                             corridor: float) -> bool:
    """Whether the far 70 % of a planned corridor, widened by 3 cells a side, is over 20 % free."""
    ya, xa = y0 + 0.3 * (y1 - y0), x0 + 0.3 * (x1 - x0)
    margin = corridor / 2 + 3
    top, bottom = max(0, int(min(ya, y1) - margin)), int(max(ya, y1) + margin) + 1
    left, right = max(0, int(min(xa, x1) - margin)), int(max(xa, x1) + margin) + 1
    box = grid[top:bottom, left:right]
    return box.size > 0 and (box == 0).mean() > 0.2


def _paint_corridor(grid: np.ndarray, y0: float, x0: float, y1: float, x1: float, corridor: float) -> None:
    """Carve a corridor ``corridor`` cells wide; axis-aligned ones as square-ended rectangles."""
    corridor = max(1, int(round(corridor)))
    if abs(y0 - y1) < 0.5 or abs(x0 - x1) < 0.5:
        low = corridor // 2
        top, bottom = int(min(y0, y1)) - low, int(max(y0, y1)) - low + corridor
        left, right = int(min(x0, x1)) - low, int(max(x0, x1)) - low + corridor
        grid[max(0, top):max(0, bottom), max(0, left):max(0, right)] = 0
    else:
        _paint_segment(grid, y0, x0, y1, x1, corridor + 0.5, 0)


_BLOCK_SOLID, _BLOCK_COURTYARD, _BLOCK_PARK, _BLOCK_SPLIT, _BLOCK_L = range(5)
#: The kinds of block: those above and an open square (np.select's default, empty).
_BLOCK_KINDS = 6


def _streets(height: int, width: int, rng: np.random.Generator) -> np.ndarray:
    """A city street map (MovingAI street maps are rasterised city plans).

    Streets 1-4 cells wide, with some avenues 4-10 wide, separate building
    blocks 6-28 cells on a side (per 64-cell side; each map draws its own
    ranges). The grid is axis-aligned, or with probability 0.35 turned by
    any angle. Each block is a solid building set back 0-2 cells from the
    street, a building with an inner courtyard and an entrance, a row of
    buildings split by narrow alleys, an L-shaped block, an open square or
    a park with scattered trees (single cells or 2x2).
    """
    scale = max(height, width) / 64
    street_lo = _randint(rng, 1, max(1, 3 * scale))
    street_hi = _randint(rng, street_lo, max(street_lo, 4 * scale))
    avenue_p = rng.uniform(0.0, 0.3)
    block_lo = _randint(rng, max(3, 6 * scale), max(3, 14 * scale))
    block_hi = _randint(rng, block_lo, max(block_lo, 28 * scale))
    theta = rng.uniform(0, np.pi / 2) if rng.random() < 0.35 else 0.0
    rows, cols = np.mgrid[0:height, 0:width].astype(float)
    u = rows * np.cos(theta) - cols * np.sin(theta)
    v = rows * np.sin(theta) + cols * np.cos(theta)

    def layout(values: np.ndarray):
        """Street/block edges covering ``values``: index, local coordinate, block length."""
        start = values.min() - rng.uniform(0, block_hi + street_hi)
        edges = [start]
        while edges[-1] <= values.max():
            street = (_randint(rng, 4 * scale, 10 * scale) if rng.random() < avenue_p
                      else _randint(rng, street_lo, street_hi))
            edges += [edges[-1] + street, edges[-1] + street + _randint(rng, block_lo, block_hi)]
        edges = np.asarray(edges)
        index = np.searchsorted(edges, values, side="right") - 1
        in_block = index % 2 == 1
        block = index // 2
        local = values - edges[index]
        length = np.diff(edges, append=edges[-1] + 1)[index]
        return in_block, block, local, length, (len(edges) + 1) // 2

    in_u, block_u, lu, len_u, count_u = layout(u)
    in_v, block_v, lv, len_v, count_v = layout(v)
    shape = (count_u + 1, count_v + 1)
    kind = rng.choice(_BLOCK_KINDS, size=shape, p=_block_mix(rng))
    setback = rng.integers(0, 3, size=shape) * (rng.random(shape) < 0.4)
    ring = rng.integers(2, 6, size=shape)
    split_at = rng.uniform(0.3, 0.7, size=shape)
    split_across = rng.random(shape) < 0.5
    alley = rng.integers(1, 3, size=shape)
    cut_u, cut_v = rng.uniform(0.3, 0.7, size=shape), rng.uniform(0.3, 0.7, size=shape)
    trees = rng.uniform(0.02, 0.12)

    k = kind[block_u, block_v]
    s = setback[block_u, block_v]
    building = in_u & in_v & (lu >= s) & (lu < len_u - s) & (lv >= s) & (lv < len_v - s)
    r = ring[block_u, block_v]
    courtyard = (lu >= r) & (lu < len_u - r) & (lv >= r) & (lv < len_v - r)
    entrance = (lu < r + 1) & (np.abs(lv - len_v / 2) < 1 + alley[block_u, block_v] / 2)
    along = np.where(split_across[block_u, block_v], lu - split_at[block_u, block_v] * len_u,
                     lv - split_at[block_u, block_v] * len_v)
    notch = (lu > cut_u[block_u, block_v] * len_u) & (lv > cut_v[block_u, block_v] * len_v)
    tree = rng.random((height, width)) < trees
    if rng.random() < 0.5:
        tree = tree | np.roll(tree, 1, 0) | np.roll(tree, 1, 1) | np.roll(np.roll(tree, 1, 0), 1, 1)
    park = in_u & in_v & (lu >= 1) & (lu < len_u - 1) & (lv >= 1) & (lv < len_v - 1)
    grid = np.select(
        [k == _BLOCK_SOLID, k == _BLOCK_COURTYARD, k == _BLOCK_SPLIT, k == _BLOCK_L, k == _BLOCK_PARK],
        [building, building & ~courtyard & ~entrance,
         building & (np.abs(along) >= alley[block_u, block_v] / 2), building & ~notch,
         park & tree],
        default=False)
    return _orient(grid.astype(np.uint8), rng)


def _block_mix(rng: np.random.Generator) -> np.ndarray:
    """Shares of block kinds for one map: mostly buildings, a few squares and parks."""
    weights = rng.dirichlet([4.0, 1.5, 0.8, 1.5, 1.2, 0.6]) + np.array([0.2, 0, 0, 0, 0, 0])
    return weights / weights.sum()


def _caves(height: int, width: int, rng: np.random.Generator) -> np.ndarray:
    """Natural caves (game cave levels): a cellular automaton.

    Random fill of 42-54 % wall (rising by up to 0.25 away from a random
    centre, so the caves sit in solid rock) at a coarseness of 1-3 cells per automaton
    cell (larger caverns when coarser), 0-4 caverns of radius 3-14 (per
    64-cell side) cleared before smoothing, then 3-5 steps of the 4-5 rule
    (a cell is wall when 5 or more of its 3x3 neighbourhood are); coarse
    caves get one more step at full resolution to round the corners.
    """
    scale = max(height, width) / 64
    side = _canvas_side(height, width, rng)
    coarse = int(rng.choice([1, 1, 2, 2, 3])) if scale >= 0.75 else 1
    cells = -(-side // coarse)
    rows, cols = np.mgrid[0:cells, 0:cells] / cells
    radial = np.hypot(rows - rng.uniform(0.2, 0.8), cols - rng.uniform(0.2, 0.8))
    fill = rng.uniform(0.42, 0.54) + rng.uniform(0.0, 0.25) * np.clip(radial - 0.35, 0, None)
    cave = (rng.random((cells, cells)) < fill).astype(np.uint8)
    for _ in range(_randint(rng, 0, 4)):
        radius = rng.uniform(3, 14) * scale / coarse
        _paint_disk(cave, rng.uniform(0, cells), rng.uniform(0, cells),
                    radius * rng.uniform(0.6, 1.4), radius * rng.uniform(0.6, 1.4), 0)
    for _ in range(_randint(rng, 3, 5)):
        cave = (_neighbour_count(cave) >= 5).astype(np.uint8)
    if coarse > 1:
        cave = np.repeat(np.repeat(cave, coarse, 0), coarse, 1)[:side, :side]
        for _ in range(_randint(rng, 1, 2)):
            cave = (_neighbour_count(cave) >= 5).astype(np.uint8)
    return _crop(cave, height, width, rng)


def _open(height: int, width: int, rng: np.random.Generator) -> np.ndarray:
    """Large open areas (game outdoor maps, open city squares) with sparse obstacles.

    Obstacles cover 5-30 % of the map: with probability 0.45 a mass of rock
    along one side or two (a ragged edge 6-30 % of the side deep), then
    rectangles 1-12 cells on a side, blobs of 1-5 overlapping ellipses and
    thin walls 1-2 cells thick and 4-30 long at right angles or any angle.
    Half the maps keep a region of 30-70 % of each side obstacle-free.
    """
    scale = max(height, width) / 64
    grid = np.zeros((height, width), dtype=np.uint8)
    target = rng.uniform(0.05, 0.3)
    if rng.random() < 0.45:
        sides = rng.choice(4, size=_randint(rng, 1, 2), replace=False)
        for edge in sides:
            length, depth_of = (width, height) if edge in (0, 2) else (height, width)
            depth = depth_of * rng.uniform(0.06, 0.3)
            wobble = np.cumsum(rng.normal(0, rng.uniform(0.3, 1.5), size=length))
            profile = np.clip(depth + wobble - wobble.mean(), 0, depth_of * 0.45).astype(int)
            for index, cells in enumerate(profile):
                if edge == 0:
                    grid[:cells, index] = 1
                elif edge == 2:
                    grid[height - cells:, index] = 1
                elif edge == 1:
                    grid[index, width - cells:] = 1
                else:
                    grid[index, :cells] = 1
    keep_free = None
    if rng.random() < 0.5:
        fy, fx = rng.uniform(0.3, 0.7) * height, rng.uniform(0.3, 0.7) * width
        ty, tx = rng.uniform(0, height - fy), rng.uniform(0, width - fx)
        keep_free = (slice(int(ty), int(ty + fy)), slice(int(tx), int(tx + fx)))
    shape_p = rng.dirichlet([1.0, 1.0, 1.0])
    for _ in range(300):
        if grid.mean() >= target:
            break
        cy, cx = rng.uniform(0, height), rng.uniform(0, width)
        if keep_free is not None and keep_free[0].start <= cy < keep_free[0].stop \
                and keep_free[1].start <= cx < keep_free[1].stop:
            continue
        shape = rng.choice(3, p=shape_p)
        if shape == 0:
            hy, hx = rng.uniform(0.5, 6, size=2) * max(scale, 0.4)
            grid[max(0, int(cy - hy)):int(cy + hy) + 1, max(0, int(cx - hx)):int(cx + hx) + 1] = 1
        elif shape == 1:
            for _ in range(_randint(rng, 1, 5)):
                ry, rx = rng.uniform(1, 5, size=2) * max(scale, 0.4)
                _paint_disk(grid, cy + rng.normal(0, 2 * scale), cx + rng.normal(0, 2 * scale), ry, rx, 1)
        else:
            length = rng.uniform(4, 30) * scale
            angle = rng.integers(4) * np.pi / 2 if rng.random() < 0.6 else rng.uniform(0, np.pi)
            _paint_segment(grid, cy, cx, cy + length * np.sin(angle), cx + length * np.cos(angle),
                           _randint(rng, 1, 2), 1)
    return _orient(grid, rng)


_MIXABLE = ("rooms", "corridors", "streets", "caves", "open", "forest")


def _mixed(height: int, width: int, rng: np.random.Generator) -> np.ndarray:
    """Two environments side by side, as where a town meets wild land in a game map.

    Two different kinds among rooms, corridors, streets, caves, open and
    forest fill the map, split by a straight border (axis-aligned, or with
    probability 0.4 at any angle) that passes through the middle 60 % of
    the map.
    """
    first, second = rng.choice(len(_MIXABLE), size=2, replace=False)
    one = _GENERATORS[_MIXABLE[first]](height, width, rng)
    two = _GENERATORS[_MIXABLE[second]](height, width, rng)
    angle = rng.uniform(0, np.pi) if rng.random() < 0.4 else rng.integers(2) * np.pi / 2
    cy, cx = rng.uniform(0.2, 0.8) * height, rng.uniform(0.2, 0.8) * width
    rows, cols = np.mgrid[0:height, 0:width]
    side = (rows - cy) * np.cos(angle) - (cols - cx) * np.sin(angle) > 0
    return np.where(side, one, two).astype(np.uint8)


_GENERATORS = {"forest": _forest, "bugtraps": _bugtraps, "gaps": _gaps, "maze": _maze,
               "rooms": _rooms, "corridors": _corridors, "streets": _streets,
               "caves": _caves, "open": _open, "mixed": _mixed}
