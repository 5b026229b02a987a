"""MovingAI benchmark files: ``.map`` grids and ``.scen`` scenarios, and
64×64 crops of big maps (the City and Game sets of the paper).

``.map`` reading is :func:`vikpath.io.maps.read_movingai_map` ('.', 'G', 'S'
passable; '@', 'O', 'T', 'W' blocked; CRLF and a missing header are fine).
A ``.scen`` file is ``version 1`` and then one tab-separated line per task:
bucket, map file, map width, map height, start x, start y, goal x, goal y,
optimal length (x = column, y = row, origin top-left).
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..core.errors import InputError
from ..core.numbers import parse_int, parse_real
from .components import label_free_regions


class Scenario(NamedTuple):
    map_name: str
    width: int
    height: int
    start: tuple[int, int]   # (x, y)
    goal: tuple[int, int]
    optimal_length: float


def read_movingai_scen(path: str | Path) -> list[Scenario]:
    """The tasks of a ``.scen`` file (version 1 or the older header-less form)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="ascii").splitlines()
    except UnicodeDecodeError as error:
        raise InputError(f"{path}: not a MovingAI scenario (non-ASCII byte at offset {error.start})") from None
    except OSError as error:
        raise InputError(f"cannot read {path}: {error}") from None
    scenarios = []
    for number, line in enumerate(lines, start=1):
        if not line.strip() or (number == 1 and line.split()[0] == "version"):
            continue
        fields = line.split("\t") if "\t" in line else line.split()
        if len(fields) != 9:
            raise InputError(f"{path}:{number}: expected 9 fields (bucket, map, width, height, "
                             f"start x, start y, goal x, goal y, length), got {len(fields)}")
        try:
            width, height, sx, sy, gx, gy = (parse_int(value, "value") for value in fields[2:8])
            length = parse_real(fields[8], "length")
        except InputError:
            raise InputError(f"{path}:{number}: width, height and coordinates must be integers "
                             f"and the length a number: {line.strip()!r}") from None
        for label, (x, y) in (("start", (sx, sy)), ("goal", (gx, gy))):
            if not (0 <= x < width and 0 <= y < height):
                raise InputError(f"{path}:{number}: {label} {x},{y} is outside the {width}x{height} map")
        scenarios.append(Scenario(fields[1].strip(), width, height, (sx, sy), (gx, gy), length))
    return scenarios


def scenario_tasks(scenarios: list[Scenario], occupancy: np.ndarray, map_index: int,
                   path: str | Path) -> np.ndarray:
    """Tasks (K, 5) for one map from its scenarios, checked against the map."""
    height, width = occupancy.shape
    rows = []
    for scenario in scenarios:
        if (scenario.width, scenario.height) != (width, height):
            raise InputError(f"{path}: scenario for {scenario.map_name} is {scenario.width}x"
                             f"{scenario.height}, the map is {width}x{height}")
        for label, (x, y) in (("start", scenario.start), ("goal", scenario.goal)):
            if occupancy[y, x]:
                raise InputError(f"{path}: {label} {x},{y} of a {scenario.map_name} task is on an obstacle")
        rows.append((map_index, *scenario.start, *scenario.goal))
    return np.asarray(rows, dtype=np.int32).reshape(-1, 5)


def map_files(folder: str | Path) -> list[Path]:
    """Every ``.map`` file under ``folder``, sorted."""
    folder = Path(folder)
    if folder.is_file():
        return [folder]
    files = sorted(folder.rglob("*.map"))
    if not files:
        raise InputError(f"{folder}: no MovingAI .map files found")
    return files


def good_crop(crop: np.ndarray, min_obstacles: float, max_obstacles: float,
              min_connected: float) -> bool:
    """A crop is kept when its obstacle fraction is within bounds and its
    largest free region holds at least ``min_connected`` of its free cells."""
    obstacles = crop.mean()
    if not min_obstacles <= obstacles <= max_obstacles:
        return False
    _, sizes = label_free_regions(crop)
    return sizes.size > 0 and sizes.max() >= min_connected * (crop.size - crop.sum())


def random_crops(grids: list[np.ndarray], count: int, size: int, rng: np.random.Generator, *,
                 min_obstacles: float, max_obstacles: float, min_connected: float,
                 max_tries_per_crop: int = 200, progress=None) -> tuple[np.ndarray, np.ndarray]:
    """``count`` distinct ``size``×``size`` crops that pass :func:`good_crop`,
    drawn from random maps at random places; returns (crops, index of the
    grid each came from). Raises when not enough crops pass."""
    usable = [index for index, grid in enumerate(grids) if min(grid.shape) >= size]
    if not usable:
        raise InputError(f"no map is at least {size}x{size}; nothing to crop")
    crops = np.empty((count, size, size), dtype=np.uint8)
    origin = np.empty(count, dtype=np.int64)
    seen: set[tuple[int, int, int]] = set()
    found = tries = 0
    while found < count:
        if tries >= max_tries_per_crop * count:
            raise InputError(f"only {found} of {count} crops have an obstacle fraction in "
                             f"[{min_obstacles}, {max_obstacles}] and {min_connected:.0%} of their "
                             "free cells connected; loosen --min-obstacles/--max-obstacles/"
                             "--min-connected or add maps")
        tries += 1
        index = usable[rng.integers(len(usable))]
        grid = grids[index]
        y = int(rng.integers(grid.shape[0] - size + 1))
        x = int(rng.integers(grid.shape[1] - size + 1))
        if (index, y, x) in seen:
            continue
        crop = np.ascontiguousarray(grid[y:y + size, x:x + size])
        if not good_crop(crop, min_obstacles, max_obstacles, min_connected):
            continue
        seen.add((index, y, x))
        crops[found], origin[found] = crop, index
        found += 1
        if progress is not None:
            progress(1)
    return crops, origin
