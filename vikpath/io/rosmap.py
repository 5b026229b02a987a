"""ROS occupancy maps: the ``map_server`` / Nav2 format (a YAML file beside an image).

A map is a flat YAML file::

    image: depot.pgm            # relative to the YAML's folder (or absolute)
    mode: trinary               # optional: trinary (default), scale or raw
    resolution: 0.05            # metres per cell
    origin: [0.0, 0.0, 0]       # x, y, yaw of the image's LOWER-LEFT pixel corner
    negate: 0                   # 0/1 or false/true
    occupied_thresh: 0.65
    free_thresh: 0.25

This module reads it the way Nav2's loader does (``loadMapYaml`` and
``loadMapFromFile`` in ``nav2_map_server/src/map_io.cpp``), pixel for pixel,
into Nav2's occupancy values (0 free, 100 occupied, -1 unknown, and in
``scale``/``raw`` mode values in between), and converts between map cells and
metres in the map frame. Three sections: the YAML, the pixels, the geometry.

The grid keeps the image's orientation (row 0 = the top of the image), as
everywhere in vikpath; Nav2 stores the rows bottom-up, which only matters for
the conversion to metres (:func:`world_to_cell`, :func:`cell_to_world`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import InputError
from ..core.numbers import parse_real, shown

# nav2_util/occ_grid_values.hpp
FREE, OCCUPIED, UNKNOWN = 0, 100, -1

MODES = ("trinary", "scale", "raw")
UNKNOWN_POLICIES = ("obstacle", "free", "infer")
REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
KEYS = REQUIRED_KEYS + ("mode",)

# GraphicsMagick (which Nav2's loader uses) as Ubuntu builds it: 16-bit quanta.
# An 8-bit sample v is the quantum 257·v; doing the arithmetic in quanta, in
# map_io.cpp's order, gives the same doubles as Nav2 (which matters exactly at
# the thresholds).
QUANTUM_MAX = 65535


# --- the YAML file ------------------------------------------------------------------------

@dataclass(frozen=True)
class RosMapMetadata:
    """The keys of a map's YAML file, checked; ``image`` resolved against the
    YAML's folder as Nav2 does."""

    yaml_path: Path
    image: Path
    resolution: float
    origin: tuple[float, float, float]
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str = "trinary"


#: The geometry vikpath takes, so that every cell's metres and every point's
#: cell stay exact, finite numbers: resolution from a micrometre to 10 km a
#: cell, the origin within 10,000 km of the frame's (Nav2 checks neither; a
#: map outside these is a typo).
MIN_RESOLUTION, MAX_RESOLUTION = 1e-6, 1e4
MAX_ORIGIN = 1e7
_KEY_LINE = re.compile(r"(?P<key>[A-Za-z_][A-Za-z0-9_]*)[ \t]*:(?:[ \t]+(?P<value>.*)|)")
_BOOLEANS = {"0": False, "1": True, "false": False, "true": True}


def read_ros_yaml(path: str | Path) -> RosMapMetadata:
    """The metadata of a ROS map YAML file, or :class:`InputError` naming the
    file, the line and the key.

    A deliberately small, strict reader for the one flat mapping of the
    map_server format (no new dependency): ``key: value`` lines, ``#``
    comments, numbers, 0/1/true/false, a ``[x, y, yaw]`` list and a string
    (optionally quoted). Unknown and repeated keys are refused, so a typo in
    a key is reported instead of silently falling back to a default.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark is harmless
    except FileNotFoundError:
        raise InputError(f"no such file: {path}") from None
    except UnicodeDecodeError as error:
        raise InputError(f"{path}: not a ROS map YAML file (not UTF-8 text at byte {error.start})") from None
    except OSError as error:
        raise InputError(f"cannot read {path}: {error.strerror or error}") from None
    raw: dict[str, tuple[int, str]] = {}
    for number, line in enumerate(text.splitlines(), start=1):
        if not _strip_comment(line).strip():
            continue
        match = _KEY_LINE.fullmatch(line)
        if match is None:
            raise InputError(f"{path}:{number}: expected 'key: value' at the start of the line "
                             f"(a ROS map YAML is one flat mapping), got {line.strip()!r}")
        key = match["key"]
        if key not in KEYS:
            raise InputError(f"{path}:{number}: unknown key {key!r} (a ROS map has {', '.join(KEYS)})")
        if key in raw:
            raise InputError(f"{path}:{number}: key {key!r} given twice (first on line {raw[key][0]})")
        raw[key] = (number, match["value"] or "")
    missing = [key for key in REQUIRED_KEYS if key not in raw]
    if missing:
        raise InputError(f"{path}: missing key {missing[0]!r} (a ROS map needs {', '.join(REQUIRED_KEYS)})")

    def where(key: str) -> str:
        return f"{path}:{raw[key][0]}"

    image = _string(where("image"), "image", raw["image"][1])
    if not image:
        raise InputError(f"{where('image')}: image is empty (expected the map's image file name)")
    resolution = _number(where("resolution"), "resolution", raw["resolution"][1])
    if not MIN_RESOLUTION <= resolution <= MAX_RESOLUTION:
        raise InputError(f"{where('resolution')}: bad resolution {resolution:g}: expected metres per "
                         f"cell, a number in [{MIN_RESOLUTION:g}, {MAX_RESOLUTION:g}]")
    origin = _origin(where("origin"), raw["origin"][1])
    negate = _boolean(where("negate"), raw["negate"][1])
    thresholds = {}
    for key in ("occupied_thresh", "free_thresh"):
        value = _number(where(key), key, raw[key][1])
        if not 0.0 <= value <= 1.0:
            raise InputError(f"{where(key)}: bad {key} {value:g}: expected a number in [0, 1]")
        thresholds[key] = value
    # Nav2's loader does not check the order, but its map saver refuses
    # free >= occupied, and scale mode divides by their difference.
    if not thresholds["free_thresh"] < thresholds["occupied_thresh"]:
        raise InputError(f"{where('free_thresh')}: free_thresh {thresholds['free_thresh']:g} must be "
                         f"smaller than occupied_thresh {thresholds['occupied_thresh']:g}")
    mode = "trinary"
    if "mode" in raw:
        mode = _string(where("mode"), "mode", raw["mode"][1])
        if mode not in MODES:
            raise InputError(f"{where('mode')}: unknown mode {mode!r}: expected trinary, scale or raw")
    return RosMapMetadata(yaml_path=path, image=path.parent / image, resolution=resolution,
                          origin=origin, negate=negate, mode=mode, **thresholds)


def _strip_comment(text: str) -> str:
    """``text`` up to a YAML comment: a ``#`` at the start or after a blank."""
    for index, char in enumerate(text):
        if char == "#" and (index == 0 or text[index - 1] in " \t"):
            return text[:index]
    return text


def _string(where: str, key: str, value: str) -> str:
    value = value.strip()
    if value[:1] in ("'", '"'):
        quote = value[0]
        end = value.find(quote, 1)
        if end < 0 or _strip_comment(value[end + 1:]).strip():
            raise InputError(f"{where}: bad {key} {value!r}: unbalanced quotes")
        return value[1:end]
    return _strip_comment(value).strip()


def _number(where: str, key: str, value: str) -> float:
    text = _strip_comment(value).strip()
    try:
        return parse_real(text, key)
    except InputError:
        raise InputError(f"{where}: bad {key} {shown(text)}: expected a finite number") from None


def _boolean(where: str, value: str) -> bool:
    text = _strip_comment(value).strip()
    if text.lower() not in _BOOLEANS:
        raise InputError(f"{where}: bad negate {text!r}: expected 0, 1, true or false")
    return _BOOLEANS[text.lower()]


def _origin(where: str, value: str) -> tuple[float, float, float]:
    text = _strip_comment(value).strip()
    parts = text[1:-1].split(",") if text.startswith("[") and text.endswith("]") else []
    try:
        if len(parts) != 3:
            raise InputError("")
        x, y, yaw = (parse_real(part, "origin") for part in parts)
    except InputError:
        raise InputError(f"{where}: bad origin {shown(text)}: expected [x, y, yaw], three finite numbers") from None
    if max(abs(x), abs(y)) > MAX_ORIGIN:
        raise InputError(f"{where}: bad origin {shown(text)}: x and y must be within {MAX_ORIGIN:g} m "
                         "of the frame's origin")
    return x, y, yaw


# --- the pixels ---------------------------------------------------------------------------

def read_quanta(image_path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """The image as GraphicsMagick hands it to Nav2, in 16-bit quanta:
    the sum of the red, green and blue quanta per pixel (int64, (H, W)), and
    the alpha quanta (65535 = opaque) or ``None`` when the image has no alpha
    channel. 8-bit samples v become 257·v; 16-bit ones (PGM/PNG) stay as they
    are; other PGM maximum values are scaled by Pillow to 8 or 16 bits."""
    from .images import open_image

    with open_image(image_path, str(image_path)) as image:
        if image.mode in ("I", "I;16", "I;16B", "I;16L", "I;16N"):  # 16-bit grey
            grey = np.asarray(image).astype(np.int64)
            if grey.min() < 0 or grey.max() > QUANTUM_MAX:
                raise InputError(f"{image_path}: pixel values outside 0..65535 "
                                 f"(mode {image.mode}); expected an 8- or 16-bit image")
            return 3 * grey, None
        if image.mode == "L":  # most maps: 8-bit grey, summed in int32 (4 bytes a pixel, not 32)
            return np.asarray(image).astype(np.int32) * (3 * 257), None
        if image.mode in ("F",):
            raise InputError(f"{image_path}: floating-point image (mode F); expected an 8- or "
                             "16-bit greyscale or colour image")
        has_alpha = "A" in image.getbands() or "transparency" in image.info
        rgba = np.asarray(image.convert("RGBA" if has_alpha else "RGB")).astype(np.int64) * 257
    return rgba[..., :3].sum(axis=2), (rgba[..., 3] if has_alpha else None)


def occupancy_values(rgb_sum: np.ndarray, alpha: np.ndarray | None,
                     metadata: RosMapMetadata) -> np.ndarray:
    """Nav2's occupancy value of every pixel (int8: 0 free, 100 occupied,
    -1 unknown, 1..99 in scale and raw modes), as ``loadMapFromFile`` computes
    it: shade = mean of the channel quanta / 65535, p = 1 - shade (``shade``
    with ``negate``), then

    - trinary: p > occupied_thresh occupied, p < free_thresh free, else
      unknown; an alpha channel is averaged in with R, G, B (Nav2 keeps this
      for backward compatibility, so a transparent pixel reads darker, not
      unknown);
    - scale: a pixel that is not fully opaque is unknown; then as trinary, but
      p in between is rint(100 · (p - free) / (occupied - free));
    - raw: round(shade · 255) itself when in 0..100, else unknown (negate and
      the thresholds are not used).

    The comparisons are strict, as in map_io.cpp (``occupied_thresh < occ``,
    ``occ < free_thresh``): p exactly at a threshold is unknown (scale: the
    graded value 0 or 100).
    """
    if metadata.mode == "trinary" and alpha is not None:
        shade = (rgb_sum + alpha) / 4 / QUANTUM_MAX
    else:
        shade = rgb_sum / 3 / QUANTUM_MAX
    if metadata.mode == "raw":
        scaled = shade * 255
        floor = np.floor(scaled)
        percent = np.where(scaled - floor >= 0.5, floor + 1, floor)  # std::round: halves away from 0
        values = np.where((percent >= FREE) & (percent <= OCCUPIED), percent, UNKNOWN)
        return values.astype(np.int8)
    occ = shade if metadata.negate else 1.0 - shade
    occupied, free = metadata.occupied_thresh, metadata.free_thresh
    if metadata.mode == "trinary":
        between = np.full(occ.shape, UNKNOWN, dtype=np.float64)
    else:
        between = np.rint((occ - free) / (occupied - free) * 100.0)  # rint: halves to even, as C's
    values = np.where(occupied < occ, OCCUPIED, np.where(occ < free, FREE, between))
    if metadata.mode == "scale" and alpha is not None:
        values = np.where(alpha != QUANTUM_MAX, UNKNOWN, values)
    return values.astype(np.int8)


# --- a whole map --------------------------------------------------------------------------

@dataclass(frozen=True)
class MapGeometry:
    """Where a grid lies in the map frame: ``resolution`` metres per cell and
    ``origin`` (x, y, yaw), the pose of the lower-left corner of the image's
    lower-left pixel; ``width`` x ``height`` cells; ``source`` names the map
    in error messages."""

    resolution: float
    origin: tuple[float, float, float]
    width: int
    height: int
    source: str = "the map"

    def contains(self, col: int, row: int) -> bool:
        return 0 <= col < self.width and 0 <= row < self.height

    def extent(self) -> tuple[float, float, float, float]:
        """x_min, x_max, y_min, y_max of the map in metres."""
        x0, y0, _ = self.origin
        return x0, x0 + self.width * self.resolution, y0, y0 + self.height * self.resolution


@dataclass(frozen=True)
class RosMap:
    """A loaded ROS map: its YAML metadata and Nav2's occupancy value per cell,
    ``values[row, col]`` (int8, row 0 = the top of the image)."""

    metadata: RosMapMetadata
    values: np.ndarray

    @property
    def geometry(self) -> MapGeometry:
        height, width = self.values.shape
        return MapGeometry(self.metadata.resolution, self.metadata.origin, width, height,
                           source=str(self.metadata.yaml_path))

    def occupancy(self, unknown: str = "obstacle") -> np.ndarray:
        """vikpath's occupancy (uint8, 1 = obstacle): Nav2's 100 is an obstacle,
        0 free, and every other cell (unknown, or a scale/raw value between
        free and occupied: not known to be free) is what ``unknown`` says,
        ``"obstacle"`` (the default: the safe choice), ``"free"``, or
        ``"infer"``: free here, and hidden from the model, which infers them
        (:meth:`observed` is the mask; :mod:`vikpath.costs.observed`)."""
        if unknown not in UNKNOWN_POLICIES:
            raise InputError(f"bad --unknown {unknown!r}: expected obstacle, free or infer")
        if unknown == "obstacle":
            return (self.values != FREE).astype(np.uint8)
        return (self.values == OCCUPIED).astype(np.uint8)

    def observed(self) -> np.ndarray:
        """The visibility mask (uint8, 1 = observed): the cells known to be
        free or occupied; every other cell is unknown."""
        return ((self.values == FREE) | (self.values == OCCUPIED)).astype(np.uint8)


def read_ros_map(yaml_path: str | Path) -> RosMap:
    """Read a ROS map (YAML + image) as Nav2 does; see the module doc."""
    metadata = read_ros_yaml(yaml_path)
    if not metadata.image.is_file():
        raise InputError(f"{metadata.yaml_path}: image file {str(metadata.image)!r} not found")
    rgb_sum, alpha = read_quanta(metadata.image)
    if rgb_sum.size == 0:
        raise InputError(f"{metadata.image}: the image is empty")
    return RosMap(metadata, occupancy_values(rgb_sum, alpha, metadata))


# --- cells and metres ---------------------------------------------------------------------
#
# A cell is (col, row) as everywhere in vikpath: col = x to the right, row
# down from the top of the image. ROS's map frame has y pointing up and its
# cell (0, 0) at the image's lower-left pixel, so the row counted from the
# bottom is height - 1 - row.

def _unrotated(geometry: MapGeometry) -> None:
    yaw = geometry.origin[2]
    if yaw != 0:
        raise InputError(f"{geometry.source}: origin yaw {yaw:g} rad is not supported for metres "
                         "(--world): only maps with yaw 0, as Nav2's costmaps assume")


def world_to_cell(geometry: MapGeometry, x: float, y: float) -> tuple[int, int]:
    """The cell ``(col, row)`` holding the point ``(x, y)`` metres of the map frame.

    As Nav2's ``Costmap2D::worldToMap``: the cell index is the floor of the
    distance from the origin in cells, so a point on a cell edge belongs to
    the cell right of it / above it. The result can lie outside the map
    (check with :meth:`MapGeometry.contains`). Yaw must be 0.

    >>> g = MapGeometry(0.5, (-1.0, -1.0, 0.0), width=4, height=3)
    >>> world_to_cell(g, -0.9, -0.9), world_to_cell(g, 0.99, 0.4)
    ((0, 2), (3, 0))
    """
    _unrotated(geometry)
    x0, y0, _ = geometry.origin
    col = _cell_index((x - x0) / geometry.resolution, geometry.width)
    row_from_bottom = _cell_index((y - y0) / geometry.resolution, geometry.height)
    return col, geometry.height - 1 - row_from_bottom


def _cell_index(cells: float, size: int) -> int:
    """floor(cells), with anything beyond the map's edge (up to 1e308 metres
    away, or not a number) read as the first index outside it."""
    if not cells >= 0:
        return -1
    return math.floor(cells) if cells < size else size


def cell_to_world(geometry: MapGeometry, col, row):
    """The centre ``(x, y)`` in metres of cell ``(col, row)``: origin +
    (col + 0.5, row_from_bottom + 0.5) · resolution (Nav2's ``mapToWorld``).
    ``col`` and ``row`` may be numpy arrays (then so are x and y). Yaw must be 0.

    >>> g = MapGeometry(0.5, (-1.0, -1.0, 0.0), width=4, height=3)
    >>> cell_to_world(g, 0, 2), cell_to_world(g, 3, 0)
    ((-0.75, -0.75), (0.75, 0.25))
    """
    _unrotated(geometry)
    x0, y0, _ = geometry.origin
    row_from_bottom = geometry.height - 1 - row
    return x0 + (col + 0.5) * geometry.resolution, y0 + (row_from_bottom + 0.5) * geometry.resolution
