"""Reading occupancy maps (1 = obstacle, 0 = free) from the formats users have.

A *map spec* names one map:

- ``map.png`` / ``.jpg`` / any image Pillow reads: dark pixels are obstacles
  (grey level below ``threshold``); ``invert`` makes light pixels obstacles;
- ``-``: an image on standard input;
- ``maps.npy`` / ``maps.npz``: a 2-D array of 0/1, or ``maps.npy:INDEX`` for
  one map of an (N, H, W) stack; an ``.npz`` holds one array or one named
  ``occupancy``, or ``maps.npz:NAME`` names the array to read
  (``maps.npz:NAME/INDEX`` one map of it);
- ``map.map``: a MovingAI benchmark map ('.', 'G', 'S' passable; '@', 'O',
  'T', 'W' blocked; with or without the ``type/height/width/map`` header);
- ``store.h5:INDEX`` or ``store.h5:SPLIT/INDEX``: a map from a vikpath map
  store (split ``test`` unless named); ``store.h5`` alone only for a store
  whose test split holds one map (else it says which to name);
- ``map.yaml`` / ``.yml``: a ROS ``map_server`` map (YAML + PGM/PNG), read as
  Nav2 reads it (:mod:`vikpath.io.rosmap`); its own ``negate`` and thresholds
  decide what is an obstacle, and ``unknown`` says what its unknown cells are.
"""

from __future__ import annotations

import io
import re
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.arrays import validate_occupancy
from ..core.errors import InputError, one_line
from ..core.numbers import parse_int, shown

HDF5_SUFFIXES = (".h5", ".hdf5")
ROS_SUFFIXES = (".yaml", ".yml")
_INDEXED = re.compile(r"^(?P<path>.+?\.(?:h5|hdf5|npy|npz))(?::(?P<index>[^:]+))?$", re.IGNORECASE)

MOVINGAI_PASSABLE = frozenset(".GS")
MOVINGAI_BLOCKED = frozenset("@OTW")


@dataclass(frozen=True)
class MapSpec:
    """A parsed map spec: a file, and for stores and stacks a split and index."""

    path: str
    split: str | None = None
    index: int | None = None
    array: str | None = None  # the array of an .npz that ``FILE.npz:NAME`` names

    @classmethod
    def parse(cls, spec: str, *, default_split: str = "test") -> MapSpec:
        if spec == "-":
            return cls("-")
        match = _INDEXED.match(spec)
        if not match or match["index"] is None:
            return cls(spec)
        path, selector = match["path"], match["index"]
        store = path.lower().endswith(HDF5_SUFFIXES)
        split = default_split if store else None
        if path.lower().endswith(".npz") and not _is_index(selector.split("/", 1)[0]):
            return cls._npz_array(spec, path, selector)
        if "/" in selector:
            split, selector = selector.split("/", 1)
            if not store:
                raise InputError(f"{shown(spec, 80)}: a split names part of a map store (.h5); "
                                 f"a .npy/.npz stack takes {path}:INDEX")
            if not split:
                raise InputError(f"{shown(spec, 80)}: the split before '/' is empty (train, val or test)")
        try:
            index = parse_int(selector, "index")
        except InputError:
            raise InputError(f"bad index {shown(selector)} in {shown(spec, 80)}: expected an integer") from None
        return cls(path, split, index)

    @classmethod
    def _npz_array(cls, spec: str, path: str, selector: str) -> MapSpec:
        """``FILE.npz:NAME`` or ``FILE.npz:NAME/INDEX``: the array NAME of the file (item INDEX of it)."""
        name, _, selector = selector.partition("/")
        if not _:
            return cls(path, array=name)
        try:
            index = parse_int(selector, "index")
        except InputError:
            raise InputError(f"bad index {shown(selector)} in {shown(spec, 80)}: expected an integer") from None
        return cls(path, index=index, array=name)


def _is_index(selector: str) -> bool:
    """Whether ``selector`` (what follows ``FILE:``) is an index, not an array's name."""
    try:
        parse_int(selector, "index")
    except InputError:
        return False
    return True


def require_file(path, what: str = "") -> None:
    """An :class:`InputError` unless ``path`` is a file: "no such file", or
    that it is a folder; ``what`` (an option) starts the message."""
    lead = f"{what}: " if what else ""
    if Path(path).is_dir():
        raise InputError(f"{lead}{path} is a folder, not a file")
    if not Path(path).is_file():
        raise InputError(f"{lead}no such file: {path}")


def is_ros_map(spec: str) -> bool:
    """Whether ``spec`` names a ROS map (its YAML file)."""
    return Path(spec).suffix.lower() in ROS_SUFFIXES


def load_map(spec: str, *, invert: bool = False, threshold: int = 128,
             unknown: str = "obstacle") -> np.ndarray:
    """The occupancy map (H, W) uint8 that ``spec`` names (see the module doc).
    ``unknown`` (``"obstacle"`` or ``"free"``) is for ROS maps' unknown cells."""
    parsed = MapSpec.parse(spec)
    suffix = Path(parsed.path).suffix.lower()
    if parsed.path != "-":
        require_file(parsed.path)
    if suffix in HDF5_SUFFIXES:
        from .store import read_map, store_map_count

        split, index = parsed.split or "test", parsed.index
        if index is None:  # a store of one map is that map; of more, which one must be said
            count = store_map_count(parsed.path, split)
            if count != 1:
                raise InputError(f"{parsed.path} holds {count} maps in split {split!r}: say which, "
                                 f"e.g. {parsed.path}:{split}/0")
            index = 0
        occupancy = read_map(parsed.path, split, index)
    elif suffix in (".npy", ".npz"):
        occupancy = read_array(parsed)
    elif suffix == ".map":
        occupancy = read_movingai_map(parsed.path)
    elif suffix in ROS_SUFFIXES:
        occupancy = read_ros(parsed.path, invert=invert, threshold=threshold).occupancy(unknown)
    else:
        occupancy = read_image(parsed.path, invert=invert, threshold=threshold)
    return _checked(occupancy, spec)


def read_visible(spec: str, shape: tuple[int, int]) -> np.ndarray:
    """The visibility mask ``spec`` names (``--visible``), uint8 of ``shape``,
    1 = observed, 0 = unknown: an image, whose light pixels (grey >= 128)
    are observed and dark ones unknown, or a ``.npy``/``.npz`` array of 0/1
    (``FILE.npy:INDEX`` for one mask of a stack)."""
    from ..core.arrays import check_visible

    parsed = MapSpec.parse(spec)
    suffix = Path(parsed.path).suffix.lower()
    if not Path(parsed.path).is_file():
        raise InputError(f"--visible: no such file: {parsed.path}")
    if suffix in (".npy", ".npz"):
        mask = read_array(parsed, what="masks", key="visible")
    elif suffix in HDF5_SUFFIXES + ROS_SUFFIXES + (".map",):
        raise InputError(f"--visible {spec}: expected an image or a .npy/.npz array of 0/1 (1 = observed)")
    else:
        mask = 1 - read_image(parsed.path)  # light pixels observed
    return check_visible(mask, shape, name=f"--visible {spec}")


def read_ros(path: str, *, invert: bool = False, threshold: int = 128):
    """The :class:`vikpath.io.rosmap.RosMap` at ``path``; the image options are
    refused, because the map's YAML (``negate``, the thresholds) decides."""
    from .rosmap import read_ros_map

    require_file(path)
    if invert or threshold != 128:
        raise InputError(f"{path}: --invert and --threshold do not apply to a ROS map "
                         "(its YAML's negate, occupied_thresh and free_thresh decide)")
    return read_ros_map(path)


def _checked(occupancy: np.ndarray, spec: str) -> np.ndarray:
    try:
        return validate_occupancy(occupancy)
    except InputError as error:
        raise InputError(f"{spec}: {error}") from None


def read_image(path: str, *, invert: bool = False, threshold: int = 128) -> np.ndarray:
    """Occupancy from an image: grey level < ``threshold`` is an obstacle
    (>= when ``invert``). ``path`` ``-`` reads standard input."""
    from .images import open_image

    if not 0 <= threshold <= 255:
        raise InputError(f"threshold must be in 0..255, got {threshold}")
    source = io.BytesIO(sys.stdin.buffer.read()) if path == "-" else path
    name = "standard input" if path == "-" else path
    with open_image(source, name) as image:
        grey = np.asarray(image.convert("L"))
    obstacle = grey >= threshold if invert else grey < threshold
    return obstacle.view(np.uint8)  # bools are 0/1 bytes: no copy


def read_array(spec: MapSpec, *, what: str = "maps", key: str = "occupancy") -> np.ndarray:
    """One 2-D array from a ``.npy``/``.npz`` spec: the file's array, or
    ``[INDEX]`` of an (N, H, W) stack; an ``.npz`` holds one array or one named
    ``key``, unless the spec names one (``FILE.npz:NAME``). ``what`` names
    the stack's items in error messages."""
    loaded = load_numpy(spec.path)
    if spec.array is not None and not isinstance(loaded, np.lib.npyio.NpzFile):
        raise InputError(f"{spec.path} holds a single array, not one named {spec.array!r}; drop ':{spec.array}'")
    if isinstance(loaded, np.lib.npyio.NpzFile):
        with loaded:
            keys = list(loaded.keys())
            listed = ", ".join(keys[:6]) + (", ..." if len(keys) > 6 else "")
            if spec.array is not None:
                if spec.array not in keys:
                    raise InputError(f"{spec.path} has no array {spec.array!r} (it holds {listed})")
                chosen = spec.array
            else:
                chosen = key if key in keys else (keys[0] if len(keys) == 1 else None)
            if chosen is None:
                raise InputError(f"{spec.path} holds {len(keys)} arrays ({listed}); "
                                 f"pick one with {spec.path}:NAME, or name the one to use {key!r}")
            try:
                array = loaded[chosen]
            except MemoryError:
                raise InputError(f"cannot read {spec.path}: its array {chosen!r} is larger than the memory "
                                 "available") from None
            except (OSError, ValueError, EOFError, TypeError, zipfile.BadZipFile) as error:
                raise InputError(f"cannot read {spec.path}: its array {chosen!r} is damaged "
                                 f"({one_line(error)})") from None
            if not isinstance(array, np.ndarray):
                raise InputError(f"{spec.path}: {chosen!r} is not a numpy array")
    else:
        array = loaded
    if array.ndim == 3:
        if spec.index is None:
            raise InputError(f"{spec.path} holds {array.shape[0]} {what}; pick one with "
                             f"{spec.path}:INDEX")
        if not 0 <= spec.index < array.shape[0]:
            raise InputError(f"{spec.path}: index {spec.index} out of range "
                             f"(it holds {array.shape[0]} {what})")
        return array[spec.index]
    if spec.index is not None:
        raise InputError(f"{spec.path} holds a single array; drop ':{spec.index}'")
    return array


def load_numpy(path) -> np.ndarray | np.lib.npyio.NpzFile:
    """``np.load`` of a ``.npy``/``.npz`` file, refusing pickles, damaged
    files and headers that promise more data than the file holds (which
    would otherwise ask for the memory first and fail after)."""
    try:
        if str(path).lower().endswith(".npy"):
            # memory-mapped first: the header's shape is checked against the
            # file's size before anything is read
            return np.array(np.load(path, allow_pickle=False, mmap_mode="r"))
        return np.load(path, allow_pickle=False)
    except MemoryError:
        raise InputError(f"cannot read {path}: its array is larger than the memory available") from None
    except (OSError, ValueError, EOFError, TypeError) as error:
        reason = one_line(error)
        if "mmap length is greater than file size" in reason:
            reason = "the file is shorter than its header says (truncated?)"
        raise InputError(f"cannot read {path} as a numpy file: {reason}") from None


def read_movingai_map(path: str) -> np.ndarray:
    """Occupancy from a MovingAI ``.map`` file (CRLF and a missing header are fine).

    >>> import tempfile, os
    >>> with tempfile.NamedTemporaryFile("w", suffix=".map", delete=False) as f:
    ...     _ = f.write("type octile\\r\\nheight 2\\r\\nwidth 3\\r\\nmap\\r\\n.@.\\r\\nT..\\r\\n")
    >>> read_movingai_map(f.name).tolist()
    [[0, 1, 0], [1, 0, 0]]
    >>> os.unlink(f.name)
    """
    try:
        text = Path(path).read_text(encoding="ascii")
    except UnicodeDecodeError as error:
        raise InputError(f"{path}: not a MovingAI map (non-ASCII byte at offset {error.start})") from None
    except OSError as error:
        raise InputError(f"cannot read {path}: {error}") from None
    lines = text.splitlines()
    header: dict[str, str] = {}
    first_row = 0
    for number, line in enumerate(lines):
        word = line.strip().split(" ", 1)
        if word[0] == "map":
            first_row = number + 1
            break
        if word[0] in ("type", "height", "width") and len(word) == 2:
            header[word[0]] = word[1].strip()
            continue
        if header:
            raise InputError(f"{path}:{number + 1}: expected a header line or 'map', got {line!r}")
        break  # no header: the grid starts at the first line
    rows = [line.rstrip() for line in lines[first_row:]]
    while rows and not rows[-1]:
        rows.pop()
    if not rows:
        raise InputError(f"{path}: the map has no rows")
    width = len(rows[0])
    allowed = MOVINGAI_PASSABLE | MOVINGAI_BLOCKED
    for offset, row in enumerate(rows):
        line_number = first_row + offset + 1
        if len(row) != width:
            raise InputError(f"{path}:{line_number}: row has {len(row)} cells, expected {width}")
        bad = set(row) - allowed
        if bad:
            raise InputError(f"{path}:{line_number}: unknown map character {sorted(bad)[0]!r}")
    for key, actual in (("height", len(rows)), ("width", width)):
        if key in header and header[key] != str(actual):
            raise InputError(f"{path}: header says {key} {header[key]}, the grid has {actual}")
    # one byte per cell: fast for the 1024x1024 maps of MovingAI's street set
    grid = np.frombuffer("".join(rows).encode("ascii"), dtype=np.uint8).reshape(len(rows), width)
    return np.isin(grid, [ord(c) for c in MOVINGAI_BLOCKED]).astype(np.uint8)
