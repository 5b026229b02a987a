"""TransPath's data: its XML example files and its full data set layout.

XML (``maps/heatmap_*.xml`` in AIRI-Institute/TransPath)::

    <root><map><startx/><starty/><goalx/><goaly/><width/><height/>
      <grid><row>0 1 0 …</row>…</grid></map><heatmap>…</heatmap></root>

``map/grid`` is 1 = obstacle, cell (x, y) is ``grid[y][x]``. The full data
set (``TransPath_data/{train,val,test}/``) holds ``maps.npy``, ``starts.npy``
and ``goals.npy``, indexed in parallel, 64×64 per sample, probably with a
channel axis (N, 1, 64, 64); maps 1 = obstacle, starts and goals one-hot.

TransPath's Tiled MP maps are 2×2 tiles of Neural A*'s 32×32 MP maps, each
flipped upside down and turned to 1 = obstacle (:func:`tile_2x2`; the tests
rebuild the example map from its four MP train maps).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..core.errors import InputError

SPLIT_FOLDERS = ("train", "val", "test")


class TransPathSample(NamedTuple):
    occupancy: np.ndarray      # (H, W) uint8, 1 = obstacle
    start: tuple[int, int]     # (x, y)
    goal: tuple[int, int]


def tile_2x2(tiles: np.ndarray) -> np.ndarray:
    """One Tiled-MP map from four (h, w) maps, 1 = obstacle, in the order
    top-left, top-right, bottom-left, bottom-right; each tile is flipped
    upside down, as in TransPath's data."""
    tl, tr, bl, br = (np.flipud(tile) for tile in tiles)
    return np.block([[tl, tr], [bl, br]]).astype(np.uint8)


def read_transpath_xml(path: str | Path) -> TransPathSample:
    """One map and task from a TransPath XML file, validated."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"cannot read {path}: {error}") from None
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise InputError(f"{path}:{error.position[0]}: not well-formed XML ({error})") from None
    node = root.find("map")
    if node is None:
        raise InputError(f"{path}: no <map> element (not a TransPath XML file)")

    def number(tag: str) -> int:
        element = node.find(tag)
        if element is None or element.text is None:
            raise InputError(f"{path}: <map> has no <{tag}>")
        try:
            return int(element.text.strip())
        except ValueError:
            raise InputError(f"{path}:{_line_of(text, f'<{tag}>')}: <{tag}> is {element.text.strip()!r}, "
                             "expected an integer") from None

    width, height = number("width"), number("height")
    rows = node.findall("grid/row")
    row_lines = _row_lines(text)
    if len(rows) != height:
        raise InputError(f"{path}: <grid> has {len(rows)} rows, <height> says {height}")
    grid = np.zeros((height, width), dtype=np.uint8)
    for y, row in enumerate(rows):
        values = (row.text or "").split()
        line = row_lines[y] if y < len(row_lines) else "?"
        if len(values) != width:
            raise InputError(f"{path}:{line}: row {y} has {len(values)} values, <width> says {width}")
        if any(value not in ("0", "1") for value in values):
            bad = next(value for value in values if value not in ("0", "1"))
            raise InputError(f"{path}:{line}: row {y} holds {bad!r}; map cells are 0 (free) or 1 (obstacle)")
        grid[y] = np.asarray(values, dtype=np.uint8)
    start, goal = (number("startx"), number("starty")), (number("goalx"), number("goaly"))
    for label, (x, y) in (("start", start), ("goal", goal)):
        if not (0 <= x < width and 0 <= y < height):
            raise InputError(f"{path}: {label} ({x}, {y}) is outside the {width}x{height} map")
        if grid[y, x]:
            raise InputError(f"{path}: {label} ({x}, {y}) is on an obstacle")
    return TransPathSample(grid, start, goal)


def _row_lines(text: str) -> list[int]:
    """Line numbers of the ``<row>`` elements of the map grid (the first ones)."""
    return [text.count("\n", 0, match.start()) + 1 for match in re.finditer(r"<row>", text)]


def _line_of(text: str, needle: str) -> int | str:
    where = text.find(needle)
    return "?" if where < 0 else text.count("\n", 0, where) + 1


def read_transpath_split(folder: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """``(maps (N, H, W) uint8, tasks (N, 5) int32)`` from one split folder of
    TransPath's data layout (``maps.npy``, ``starts.npy``, ``goals.npy``)."""
    folder = Path(folder)
    arrays = {}
    for name in ("maps", "starts", "goals"):
        path = folder / f"{name}.npy"
        try:
            array = np.load(path, allow_pickle=False)
        except FileNotFoundError:
            raise InputError(f"{folder}: no {name}.npy (TransPath's layout has maps.npy, "
                             "starts.npy, goals.npy per split)") from None
        except (OSError, ValueError, EOFError) as error:
            raise InputError(f"cannot read {path} as a numpy file: {error}") from None
        if array.ndim == 4 and array.shape[1] == 1:
            array = array[:, 0]
        if array.ndim != 3:
            raise InputError(f"{path}: expected (N, H, W) or (N, 1, H, W), got shape {array.shape}")
        arrays[name] = array
    maps, starts, goals = arrays["maps"], arrays["starts"], arrays["goals"]
    for name in ("starts", "goals"):
        if arrays[name].shape != maps.shape:
            raise InputError(f"{folder / (name + '.npy')}: shape {arrays[name].shape}, "
                             f"maps.npy has {maps.shape}")
    if not np.isin(maps, (0, 1)).all():
        raise InputError(f"{folder / 'maps.npy'}: values other than 0 and 1")
    width = maps.shape[2]
    columns = [np.arange(len(maps))]
    for name, array in (("starts", starts), ("goals", goals)):
        flat = array.reshape(len(array), -1)
        if len(flat) and not (flat.sum(axis=1) == 1).all():
            bad = int(np.flatnonzero(flat.sum(axis=1) != 1)[0])
            raise InputError(f"{folder / (name + '.npy')}: sample {bad} is not one-hot")
        cell = flat.argmax(axis=1)
        columns += [cell % width, cell // width]
    tasks = np.stack(columns, axis=1).astype(np.int32)
    occupancy = maps.astype(np.uint8)
    for label, x_col in (("start", 1), ("goal", 3)):
        blocked = occupancy[tasks[:, 0], tasks[:, x_col + 1], tasks[:, x_col]] != 0
        if blocked.any():
            raise InputError(f"{folder}: sample {int(np.flatnonzero(blocked)[0])} has its {label} on an obstacle")
    return occupancy, tasks


def is_transpath_layout(folder: Path) -> bool:
    return any((Path(folder) / split / "maps.npy").is_file() for split in SPLIT_FOLDERS)
