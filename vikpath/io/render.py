"""Pictures of a planned path, in the style of the paper's Figure 3:
obstacles white, free space shaded by P (black = open, lighter = closer to
obstacles), the path red, the start cyan, the goal yellow. On a partly
observed map unknown cells are shaded blue by the P inferred there, the
unknown cells P makes obstacles (:mod:`vikpath.costs.observed`) are orange, and
obstacles hidden in unknown cells (a figure of ``eval --hide``) light blue.

:func:`render_path` is the bare picture, one square of pixels a cell (the
panels of ``eval --figures`` and ``inspect --render``). :func:`render_plan`
is what ``vikpath plan --render`` writes: the same picture made readable at
any map size (a path line and start/goal markers of a fixed pixel size where
cells are small, maps larger than :data:`MAX_SIDE` drawn as an overview that
keeps every obstacle and the whole path, the smoothed waypoints in green),
with a legend and a scale bar below the map. :func:`save_render` writes it
as PNG or JPEG, by the file name's suffix.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import InputError
from .store import atomic_path

PATH_COLOUR = (230, 30, 30)
START_COLOUR = (0, 230, 230)
GOAL_COLOUR = (255, 220, 0)
#: Free cells are shaded up to this grey level at P = 1, so they stay darker
#: than the white obstacles.
MAX_FREE_GREY = 170
#: An unknown cell: (r, g, b) at P = 0 and what P = 1 adds.
UNKNOWN_COLOUR, UNKNOWN_P_COLOUR = (20, 30, 90), (60, 90, 150)
INFERRED_OBSTACLE_COLOUR = (255, 150, 30)
#: An obstacle the map holds in an unknown cell (``eval --hide --figures``
#: draws the whole map, hidden obstacles too).
HIDDEN_OBSTACLE_COLOUR = (110, 170, 255)
#: The smoothed waypoints (``plan --smooth``): a polyline with a dot at each.
WAYPOINT_COLOUR = (40, 210, 90)
#: The dark ring round markers and waypoint dots, visible on white obstacles.
OUTLINE_COLOUR = (20, 20, 20)
#: The strip below the map holding the legend and the scale bar.
FOOTER_BACKGROUND = (48, 48, 48)
FOOTER_TEXT = (235, 235, 235)

#: The longest side, in pixels, of :func:`render_plan`'s map; a larger map is
#: drawn as an overview, each pixel a block of cells.
MAX_SIDE = 2048
#: Where cells are smaller than this many pixels, the start and goal are
#: discs of :data:`MARKER_RADIUS` pixels (outline included) centred on their cell.
MARKER_MIN_CELL = 8
MARKER_RADIUS = 7
WAYPOINT_RADIUS = 4
#: The least width of the path line, in pixels (where cells are narrower).
MIN_LINE_WIDTH = 3
#: The least width of a render, so that the legend has room beside a narrow map.
MIN_WIDTH = 256
#: The legend strip is enlarged 2, 3, ... times on pictures 2, 3, ... times this wide.
FOOTER_ZOOM_WIDTH = 768

_SUFFIXES = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG"}
_ALL_SUFFIXES = tuple(_SUFFIXES)


def scale_for(shape: tuple[int, int], target: int = 512) -> int:
    """Pixels per cell so the longer side is about ``target`` pixels (at least 1)."""
    return max(1, target // max(shape))


def _cell_colours(occupancy: np.ndarray, prob_map: np.ndarray, visible: np.ndarray | None,
                  inferred: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Each cell's colour (H, W, 3) uint8, and its rank (H, W) int8 for an
    overview: 4 obstacle, 3 inferred obstacle, 2 hidden obstacle, 1 unknown, 0 free."""
    obstacle = occupancy != 0
    grey = np.where(obstacle, 255, np.round(prob_map * MAX_FREE_GREY)).astype(np.uint8)
    image = np.repeat(grey[:, :, None], 3, axis=2)
    rank = np.where(obstacle, 4, 0).astype(np.int8)
    if visible is not None:
        unknown = visible == 0
        shade = prob_map[unknown][:, None] * np.array(UNKNOWN_P_COLOUR) + np.array(UNKNOWN_COLOUR)
        image[unknown] = np.round(shade).astype(np.uint8)
        rank[unknown] = 1
        image[unknown & obstacle] = HIDDEN_OBSTACLE_COLOUR
        rank[unknown & obstacle] = 2
    if inferred is not None:
        image[inferred] = INFERRED_OBSTACLE_COLOUR
        rank[inferred] = 3
    return image, rank


def render_path(occupancy: np.ndarray, prob_map: np.ndarray, path: np.ndarray | None,
                start: tuple[int, int], goal: tuple[int, int], *, scale: int | None = None,
                visible: np.ndarray | None = None, inferred: np.ndarray | None = None) -> np.ndarray:
    """An RGB uint8 image (H·scale, W·scale, 3) of the map, P, path, start and
    goal; ``visible`` (1 = observed) and ``inferred`` (the unknown cells P
    makes obstacles) draw a partly observed map (an obstacle of
    ``occupancy`` in an unknown cell: a hidden one)."""
    image, _ = _cell_colours(occupancy, prob_map, visible, inferred)
    if path is not None:
        image[path[:, 1], path[:, 0]] = PATH_COLOUR
    image[start[1], start[0]] = START_COLOUR
    image[goal[1], goal[0]] = GOAL_COLOUR
    factor = scale or scale_for(occupancy.shape)
    return np.repeat(np.repeat(image, factor, axis=0), factor, axis=1)


def plan_scale(shape: tuple[int, int], max_side: int = MAX_SIDE) -> tuple[int, int]:
    """``(pixels a cell, cells a pixel)`` of :func:`render_plan`: a map of up
    to 512 cells a side as :func:`scale_for` says (as the figures), one
    pixel a cell up to ``max_side``, and above it blocks of cells a pixel,
    so that the longer side is at most ``max_side`` pixels.

    >>> plan_scale((64, 64)), plan_scale((1504, 1536)), plan_scale((5000, 3000))
    ((8, 1), (1, 1), (1, 3))
    """
    longest = max(shape)
    if longest <= 512:
        return scale_for(shape), 1
    if longest <= max_side:
        return 1, 1
    return 1, -(-longest // max_side)


def _overview(occupancy: np.ndarray, prob_map: np.ndarray, visible: np.ndarray | None,
              inferred: np.ndarray | None, block: int) -> np.ndarray:
    """The map with each ``block`` × ``block`` cells one pixel: the colour of
    the block's highest-ranked cells (an obstacle before an inferred one,
    before a hidden one, before unknown, before free), averaged over them, so
    a single obstacle cell is never lost. Made a band of rows at a time."""
    height, width = occupancy.shape
    out_h, out_w = -(-height // block), -(-width // block)
    out = np.empty((out_h, out_w, 3), dtype=np.uint8)
    band = max(1, (1 << 22) // (block * block * out_w))  # output rows a band: about 4M cells
    for top in range(0, out_h, band):
        bottom = min(out_h, top + band)
        rows = slice(top * block, min(height, bottom * block))
        colours, rank = _cell_colours(occupancy[rows], prob_map[rows],
                                      None if visible is None else visible[rows],
                                      None if inferred is None else inferred[rows])
        shape = ((bottom - top) * block, out_w * block)
        padded_rank = np.full(shape, -1, dtype=np.int8)
        padded_rank[:rank.shape[0], :width] = rank
        padded = np.zeros(shape + (3,), dtype=np.uint8)
        padded[:rank.shape[0], :width] = colours
        blocks = padded_rank.reshape(bottom - top, block, out_w, block)
        best = blocks.max(axis=(1, 3))
        chosen = blocks == best[:, None, :, None]
        sums = (padded.reshape(bottom - top, block, out_w, block, 3).astype(np.uint32)
                * chosen[..., None]).sum(axis=(1, 3))
        counts = chosen.sum(axis=(1, 3))[..., None]
        out[top:bottom] = np.round(sums / counts).astype(np.uint8)
    return out


def line_width(size: tuple[int, int]) -> int:
    """The path line's width in pixels for a map picture of ``size`` (w, h):
    :data:`MIN_LINE_WIDTH`, wider on big pictures (about 1/300 of the longer side)."""
    return max(MIN_LINE_WIDTH, round(max(size) / 300))


def nice_scale(units_per_pixel: float, target_px: float, *, whole: bool) -> tuple[float, float]:
    """A scale bar about ``target_px`` pixels long (at most that, unless one
    unit is longer): ``(length in units, length in pixels)``, the length 1, 2
    or 5 times a power of ten (``whole``: at least 1, for cells).

    >>> nice_scale(1.0, 200, whole=True), nice_scale(0.05 / 8, 150, whole=False)
    ((200.0, 200.0), (0.5, 80.0))
    """
    raw = target_px * units_per_pixel
    power = 10.0 ** math.floor(math.log10(raw))
    length = max(step * power for step in (1, 2, 5) if step * power <= raw * (1 + 1e-9))
    length = float(f"{length:.12g}")
    if whole:
        length = max(1.0, length)
    return length, length / units_per_pixel


def scale_label(length: float, resolution: float | None) -> str:
    """The scale bar's words: ``"20 cells"``, or ``"1 m (20 cells)"`` on a map with a resolution."""
    if resolution is None:
        return f"{length:g} cell" + ("" if length == 1 else "s")
    cells = length / resolution
    return f"{length:g} m ({cells:.4g} cell{'' if cells == 1 else 's'})"


def _font():
    from PIL import ImageFont

    return getattr(ImageFont, "load_default_imagefont", ImageFont.load_default)()


def legend_entries(*, path: bool, waypoints: bool, visible: np.ndarray | None,
                   inferred: np.ndarray | None, occupancy: np.ndarray) -> list[tuple[str, str]]:
    """``(kind, label)`` of each legend entry a render needs, in order: what
    the picture holds (unknown, inferred and hidden cells only where there are some)."""
    entries = [("obstacle", "obstacle"), ("free", "free, lighter = higher P")]
    if visible is not None and (visible == 0).any():
        entries.append(("unknown", "unknown, by P"))
        hidden = (visible == 0) & (occupancy != 0)
        if inferred is not None:
            hidden &= ~inferred  # a planner's occupancy holds the obstacles P inferred: drawn orange
        if hidden.any():
            entries.append(("hidden", "hidden obstacle"))
    if inferred is not None and inferred.any():
        entries.append(("inferred", "inferred obstacle"))
    if path:
        entries.append(("path", "path"))
    if waypoints:
        entries.append(("waypoints", "smoothed"))
    entries += [("start", "start"), ("goal", "goal")]
    return entries


def _swatch(draw, kind: str, x: int, y: int) -> None:
    """A 14 × 10 pixel sample of ``kind`` with its top-left corner at (x, y)."""
    box = [x, y, x + 13, y + 9]
    if kind == "free":
        for i in range(14):
            grey = round(MAX_FREE_GREY * i / 13)
            draw.line([x + i, y, x + i, y + 9], fill=(grey, grey, grey))
    elif kind == "unknown":
        for i in range(14):
            colour = tuple(round(c + p * i / 13) for c, p in zip(UNKNOWN_COLOUR, UNKNOWN_P_COLOUR))
            draw.line([x + i, y, x + i, y + 9], fill=colour)
    elif kind in ("path", "waypoints"):
        colour = PATH_COLOUR if kind == "path" else WAYPOINT_COLOUR
        draw.line([x, y + 5, x + 13, y + 5], fill=colour, width=3)
        if kind == "waypoints":
            draw.ellipse([x + 4, y + 2, x + 10, y + 8], fill=colour, outline=OUTLINE_COLOUR)
    elif kind in ("start", "goal"):
        colour = START_COLOUR if kind == "start" else GOAL_COLOUR
        draw.ellipse([x + 2, y, x + 11, y + 9], fill=colour, outline=OUTLINE_COLOUR)
    else:
        colour = {"obstacle": (255, 255, 255), "hidden": HIDDEN_OBSTACLE_COLOUR,
                  "inferred": INFERRED_OBSTACLE_COLOUR}[kind]
        draw.rectangle(box, fill=colour)


def _footer(width: int, entries: list[tuple[str, str]], units_per_pixel: float, resolution: float | None,
            note: str):
    """The legend (entries wrapped to ``width``) and below it the scale bar and ``note``."""
    from PIL import Image, ImageDraw

    font = _font()
    measure = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    margin, row_height, gap = 6, 16, 12
    rows, x = [[]], margin
    for kind, label in entries:
        size = 14 + 4 + round(measure.textlength(label, font=font))
        if x + size > width - margin and rows[-1]:
            rows.append([])
            x = margin
        rows[-1].append((kind, label, x))
        x += size + gap
    height = margin + row_height * (len(rows) + 1) + margin
    footer = Image.new("RGB", (width, height), FOOTER_BACKGROUND)
    draw = ImageDraw.Draw(footer)
    for index, row in enumerate(rows):
        y = margin + index * row_height
        for kind, label, x in row:
            _swatch(draw, kind, x, y + 1)
            draw.text((x + 18, y), label, fill=FOOTER_TEXT, font=font)
    y = margin + len(rows) * row_height
    length, pixels = nice_scale(units_per_pixel, min(200, (width - 2 * margin) / 3),
                                whole=resolution is None)
    bar = max(1, round(pixels))
    draw.rectangle([margin, y + 4, margin + bar - 1, y + 6], fill=FOOTER_TEXT)
    draw.line([margin, y + 1, margin, y + 9], fill=FOOTER_TEXT)
    draw.line([margin + bar - 1, y + 1, margin + bar - 1, y + 9], fill=FOOTER_TEXT)
    text = scale_label(length, resolution) + (f"; {note}" if note else "")
    draw.text((margin + bar + 8, y), text, fill=FOOTER_TEXT, font=font)
    return footer


def render_plan(occupancy: np.ndarray, prob_map: np.ndarray, path: np.ndarray | None,
                start: tuple[int, int], goal: tuple[int, int], *, waypoints: np.ndarray | None = None,
                visible: np.ndarray | None = None, inferred: np.ndarray | None = None,
                resolution: float | None = None, scale: int | None = None, max_side: int = MAX_SIDE,
                legend: bool = True) -> np.ndarray:
    """The picture ``vikpath plan --render`` writes, an RGB uint8 array: the
    map at the top left, as :func:`render_path` draws it, and below it (with
    ``legend``) a strip with the legend and a scale bar (in metres when a
    ``resolution``, metres a cell, is given; else in cells).

    Pixels a cell: ``scale``, or :func:`plan_scale`'s (maps larger than
    ``max_side`` cells are an overview of blocks of cells, where an
    obstacle cell always shows). Where a cell is narrower than the path line
    (:func:`line_width`), the path is also a line through its cells' centres
    and, where it is narrower than :data:`MARKER_MIN_CELL` pixels, the start
    and goal are discs with a dark outline, so that both stay visible on a
    map of any size. ``waypoints`` ((K, 2) ``(x, y)`` cells, cell centres at
    whole numbers: the smoothed path) are drawn over the path as a green
    polyline with a dot at each waypoint. ``visible`` and ``inferred``: a
    partly observed map, as :func:`render_path`.
    """
    from PIL import Image, ImageDraw

    occupancy = np.asarray(occupancy)
    prob_map = np.asarray(prob_map)
    if scale is not None:
        per_cell, block = int(scale), 1
    else:
        per_cell, block = plan_scale(occupancy.shape, max_side)
    if block == 1:
        cells, _ = _cell_colours(occupancy, prob_map, visible, inferred)
        if path is not None:
            cells[path[:, 1], path[:, 0]] = PATH_COLOUR
        cells[start[1], start[0]] = START_COLOUR
        cells[goal[1], goal[0]] = GOAL_COLOUR
        base = np.repeat(np.repeat(cells, per_cell, axis=0), per_cell, axis=1)
    else:
        base = _overview(occupancy, prob_map, visible, inferred, block)
    pixels_per_cell = per_cell / block
    picture = Image.fromarray(base)
    draw = ImageDraw.Draw(picture)
    width = line_width(picture.size)

    def centre(x: float, y: float) -> tuple[float, float]:
        return (x + 0.5) * pixels_per_cell - 0.5, (y + 0.5) * pixels_per_cell - 0.5

    def disc(point, radius: float, colour) -> None:
        x, y = point
        draw.ellipse([x - radius, y - radius, x + radius, y + radius], fill=colour,
                     outline=OUTLINE_COLOUR if radius >= 3 else None, width=2 if radius >= 5 else 1)

    if path is not None and len(path) > 1 and pixels_per_cell < width:
        # a dark edge first, so that the line stands out on obstacles and light P too
        points = [centre(x, y) for x, y in np.asarray(path).tolist()]
        draw.line(points, fill=OUTLINE_COLOUR, width=width + 2, joint="curve")
        draw.line(points, fill=PATH_COLOUR, width=width, joint="curve")
    if waypoints is not None and len(waypoints):
        points = np.array([centre(x, y) for x, y in np.asarray(waypoints, dtype=float).tolist()])
        if len(points) > 1:
            # thinner than the path, so that the path shows on both sides of it
            thin = max(1, round((width if pixels_per_cell < width else pixels_per_cell) / 3))
            draw.line([tuple(point) for point in points], fill=WAYPOINT_COLOUR, width=thin, joint="curve")
            # dense waypoints get smaller dots, so that they do not hide the path
            spacing = float(np.median(np.hypot(*np.diff(points, axis=0).T)))
            radius = min(WAYPOINT_RADIUS, max(1.5, spacing / 4))
        else:
            radius = WAYPOINT_RADIUS
        for point in points:
            disc(point, radius, WAYPOINT_COLOUR)
    for cell, colour in ((start, START_COLOUR), (goal, GOAL_COLOUR)):
        if pixels_per_cell < MARKER_MIN_CELL:
            disc(centre(*cell), MARKER_RADIUS, colour)
        else:  # the cell itself, over the waypoints' ends
            x, y = cell[0] * per_cell, cell[1] * per_cell
            draw.rectangle([x, y, x + per_cell - 1, y + per_cell - 1], fill=colour)
    if not legend:
        return np.asarray(picture)
    note = (f"1 pixel = {block}x{block} cells" if block > 1 else
            f"{per_cell} pixels a cell" if per_cell > 1 else "1 pixel a cell")
    entries = legend_entries(path=path is not None, waypoints=waypoints is not None and len(waypoints) > 0,
                             visible=visible, inferred=inferred, occupancy=occupancy)
    units_per_pixel = (resolution or 1.0) / pixels_per_cell
    canvas_width = max(picture.width, MIN_WIDTH)
    # the bitmap font is about 11 pixels high: on a wide picture the strip is drawn smaller and enlarged
    zoom = max(1, canvas_width // FOOTER_ZOOM_WIDTH)
    footer = _footer(canvas_width // zoom, entries, units_per_pixel * zoom, resolution, note)
    if zoom > 1:
        footer = footer.resize((footer.width * zoom, footer.height * zoom), Image.Resampling.NEAREST)
    canvas = Image.new("RGB", (canvas_width, picture.height + footer.height), FOOTER_BACKGROUND)
    canvas.paste(picture, (0, 0))
    canvas.paste(footer, (0, picture.height))
    return np.asarray(canvas)


def render_format(path) -> str:
    """The image format of ``--render`` file ``path`` by its suffix: ``PNG``
    for ``.png``, ``JPEG`` for ``.jpg``/``.jpeg`` (any case); any other name
    is an :class:`InputError`.

    >>> render_format("out/x.JPG")
    'JPEG'
    >>> render_format("x.gif")
    Traceback (most recent call last):
    ...
    vikpath.core.errors.InputError: --render x.gif: expected a file name ending in .png, .jpg or .jpeg
    """
    from pathlib import Path

    suffix = Path(path).suffix.lower()
    if suffix not in _SUFFIXES:
        raise InputError(f"--render {path}: expected a file name ending in "
                         f"{', '.join(_ALL_SUFFIXES[:-1])} or {_ALL_SUFFIXES[-1]}")
    return _SUFFIXES[suffix]


def save_render(image: np.ndarray, path) -> None:
    """Write an RGB array to ``path`` as :func:`render_format` says (JPEG at
    quality 92 without chroma subsampling, so that thin coloured lines stay
    sharp), atomically; missing folders are made (:func:`~vikpath.io.store.atomic_path`)."""
    from PIL import Image

    image_format = render_format(path)
    options = {"quality": 92, "subsampling": 0} if image_format == "JPEG" else {}
    with atomic_path(path) as tmp:
        Image.fromarray(image).save(tmp, format=image_format, **options)


def save_png(image: np.ndarray, path) -> None:
    """Write an RGB array to ``path`` as PNG, atomically."""
    from PIL import Image

    with atomic_path(path) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")
