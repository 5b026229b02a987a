"""``vikpath eval --figures DIR``: the paper's qualitative figure ("Selected
Pathfinding Results"), one PNG per query.

Each PNG is a grid of panels, :data:`COLUMNS` to a row: one per evaluated
planner, in the evaluation's order, and last the P the evaluation used (the
learned P, or the geometric P when it had none; the panel says which). A
panel is a strip with its label (the default bitmap font of Pillow) above the
map, scaled up ``scale`` pixels per cell, drawn as the paper draws it:
obstacles white, free cells black (shaded by P on the P panel, lighter =
closer to an obstacle), the path red, the start cyan, the goal yellow. A
planner that found no path says "no path" under its name. With ``--hide``
the unknown cells are blue and the obstacles hidden in them light blue, so
a path through a hidden wall shows.

The PNG's text chunk ``vikpath-figure`` holds the settings as JSON (planner
names and parameters, data file and hash, split, task and map index, P).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import InputError

#: Panels per row at most.
COLUMNS = 4
#: Grey pixels around and between panels.
GAP = 4
#: Height of the label strip above each map: two lines of the bitmap font.
LABEL_HEIGHT = 28
#: The longer side of a map is scaled to about this many pixels ...
TARGET_SIDE = 384
#: ... with at most this many pixels per cell (and at least 1).
MAX_SCALE = 8
DEFAULT_COUNT = 4
TEXT_KEY = "vikpath-figure"

BACKGROUND = (96, 96, 96)
LABEL_BACKGROUND = (24, 24, 24)
LABEL_TEXT = (255, 255, 255)
NO_PATH_TEXT = (255, 110, 110)


@dataclass
class FigureQuery:
    """One query to draw: its map, the P of the evaluation, start and goal
    as (x, y), and ``paths`` (planner name -> (N, 2) array of (x, y), or
    ``None`` when that planner found no path), in the evaluation's order."""

    task: int
    map_index: int
    occupancy: np.ndarray
    prob_map: np.ndarray
    start: tuple[int, int]
    goal: tuple[int, int]
    paths: dict[str, np.ndarray | None]
    visible: np.ndarray | None = None  # --hide: the map's mask (unknown cells drawn blue)


def figure_scale(shape: tuple[int, int]) -> int:
    """Pixels per cell: a 64x64 map becomes 384x384, small maps at most 8 px
    a cell, large ones at least 1."""
    return max(1, min(MAX_SCALE, TARGET_SIDE // max(shape)))


def figure_layout(n_panels: int, shape: tuple[int, int], scale: int) -> dict:
    """Columns, rows, one panel's size and the whole image's size (pixels)."""
    columns = min(n_panels, COLUMNS)
    rows = math.ceil(n_panels / columns)
    panel_width = shape[1] * scale
    panel_height = LABEL_HEIGHT + shape[0] * scale
    return {"columns": columns, "rows": rows, "panel_width": panel_width,
            "panel_height": panel_height,
            "width": columns * panel_width + (columns + 1) * GAP,
            "height": rows * panel_height + (rows + 1) * GAP}


def map_origin(index: int, layout: dict) -> tuple[int, int]:
    """Pixel (x, y) of the top-left corner of panel ``index``'s map."""
    row, column = divmod(index, layout["columns"])
    return (GAP + column * (layout["panel_width"] + GAP),
            GAP + row * (layout["panel_height"] + GAP) + LABEL_HEIGHT)


def p_label(settings: dict) -> tuple[str, str]:
    """The P panel's two label lines, from the evaluation's settings."""
    source = (settings.get("learned_p") or {}).get("source", "none")
    if source == "probmap":
        return "P: learned", "from the P store"
    if source == "model":
        return "P: learned", "from the model"
    if source.startswith("geometric"):
        return "P: geometric", "stand-in for learned"
    return "P: geometric", "no learned P"


def render_figure(query: FigureQuery, p_lines: tuple[str, str], *,
                  scale: int | None = None) -> np.ndarray:
    """The figure of one query as an RGB uint8 array."""
    from PIL import Image, ImageDraw, ImageFont

    from ..io.render import render_path

    occupancy = np.asarray(query.occupancy)
    scale = scale or figure_scale(occupancy.shape)
    panels = list(query.paths.items())
    layout = figure_layout(len(panels) + 1, occupancy.shape, scale)
    canvas = Image.new("RGB", (layout["width"], layout["height"]), BACKGROUND)
    draw = ImageDraw.Draw(canvas)
    font = getattr(ImageFont, "load_default_imagefont", ImageFont.load_default)()
    free = np.zeros(occupancy.shape)
    labels = [(name, "no path" if path is None else f"length {_length(path):.1f}")
              for name, path in panels] + [p_lines]
    images = [render_path(occupancy, free, path, query.start, query.goal, scale=scale, visible=query.visible)
              for _, path in panels]
    images.append(render_path(occupancy, query.prob_map, None, query.start, query.goal, scale=scale,
                              visible=query.visible))
    for index, (image, (first, second)) in enumerate(zip(images, labels)):
        x, y = map_origin(index, layout)
        draw.rectangle([x, y - LABEL_HEIGHT, x + layout["panel_width"] - 1, y - 1],
                       fill=LABEL_BACKGROUND)
        width = layout["panel_width"] - 6
        draw.text((x + 3, y - LABEL_HEIGHT + 2), _fit(draw, first, font, width),
                  fill=LABEL_TEXT, font=font)
        draw.text((x + 3, y - LABEL_HEIGHT + 15), _fit(draw, second, font, width),
                  fill=NO_PATH_TEXT if second == "no path" else LABEL_TEXT, font=font)
        canvas.paste(Image.fromarray(image), (x, y))
    return np.asarray(canvas)


def _length(path: np.ndarray) -> float:
    steps = np.diff(np.asarray(path, dtype=float), axis=0)
    return float(np.hypot(steps[:, 0], steps[:, 1]).sum())


def _fit(draw, text: str, font, width: int) -> str:
    """``text``, cut short (ending in '..') to fit ``width`` pixels."""
    if draw.textlength(text, font=font) <= width:
        return text
    while text and draw.textlength(text + "..", font=font) > width:
        text = text[:-1]
    return text + ".."


def figure_name(query: FigureQuery) -> str:
    return f"query-{query.task:04d}-map-{query.map_index}.png"


def write_figures(queries: list[FigureQuery], folder, settings: dict, *,
                  scale: int | None = None) -> list[Path]:
    """One PNG per query in ``folder`` (made if missing), written atomically,
    with the settings in its text chunk. Returns the paths written."""
    from PIL import Image, PngImagePlugin

    from ..io.store import atomic_path

    folder = Path(folder)
    first, second = p_label(settings)
    written = []
    for query in queries:
        image = render_figure(query, (first, second), scale=scale)
        record = {"vikpath_version": settings.get("vikpath_version"),
                  "data": settings.get("data"), "data_sha256": settings.get("data_sha256"),
                  "split": settings.get("split"), "task": query.task,
                  "map_index": query.map_index, "start": list(query.start),
                  "goal": list(query.goal), "planners": list(query.paths),
                  "planner_params": {name: (settings.get("planners") or {}).get(name)
                                     for name in query.paths},
                  "found": {name: path is not None for name, path in query.paths.items()},
                  "p": f"{first} ({second})", "learned_p": settings.get("learned_p"),
                  "panel_order": list(query.paths) + ["P"]}
        info = PngImagePlugin.PngInfo()
        info.add_text(TEXT_KEY, json.dumps(record, sort_keys=True, default=str))
        info.add_text("Software", f"vikpath {settings.get('vikpath_version', '')}".strip())
        target = folder / figure_name(query)
        with atomic_path(target) as tmp:
            Image.fromarray(image).save(tmp, format="PNG", pnginfo=info, optimize=True)
        written.append(target)
    return written


def check_figure_options(figures, figure_count: int | None, *, merging: bool) -> int:
    """The number of figures to draw (0 without ``--figures``), or
    :class:`InputError` for options that do not go together."""
    if figures is None:
        if figure_count is not None:
            raise InputError("--figure-count needs --figures DIR")
        return 0
    if merging:
        raise InputError("--figures needs the maps: run on DATA.h5, not with --merge")
    count = DEFAULT_COUNT if figure_count is None else figure_count
    if count < 1:
        raise InputError(f"--figure-count must be >= 1, got {count}")
    if Path(figures).exists() and not Path(figures).is_dir():
        raise InputError(f"--figures {figures}: is a file, not a folder")
    existing = Path(figures).absolute()
    while not existing.exists():  # fail now, not after the evaluation
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"--figures {figures}: cannot make or write a folder there ({existing})")
    return count
