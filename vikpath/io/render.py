"""Pictures of a planned path, in the style of the paper's Figure 3:
obstacles white, free space shaded by P (black = open, lighter = closer to
obstacles), the path red, the start cyan, the goal yellow. On a partly
observed map unknown cells are shaded blue by the P inferred there, the
unknown cells P makes obstacles (:mod:`vikpath.costs.observed`) are orange, and
obstacles hidden in unknown cells (a figure of ``eval --hide``) light blue."""

from __future__ import annotations

import numpy as np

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


def scale_for(shape: tuple[int, int], target: int = 512) -> int:
    """Pixels per cell so the longer side is about ``target`` pixels (at least 1)."""
    return max(1, target // max(shape))


def render_path(occupancy: np.ndarray, prob_map: np.ndarray, path: np.ndarray | None,
                start: tuple[int, int], goal: tuple[int, int], *, scale: int | None = None,
                visible: np.ndarray | None = None, inferred: np.ndarray | None = None) -> np.ndarray:
    """An RGB uint8 image (H·scale, W·scale, 3) of the map, P, path, start and
    goal; ``visible`` (1 = observed) and ``inferred`` (the unknown cells P
    makes obstacles) draw a partly observed map (an obstacle of
    ``occupancy`` in an unknown cell: a hidden one)."""
    grey = np.where(occupancy != 0, 255, np.round(prob_map * MAX_FREE_GREY)).astype(np.uint8)
    image = np.repeat(grey[:, :, None], 3, axis=2)
    if visible is not None:
        unknown = visible == 0
        shade = prob_map[unknown][:, None] * np.array(UNKNOWN_P_COLOUR) + np.array(UNKNOWN_COLOUR)
        image[unknown] = np.round(shade).astype(np.uint8)
        image[unknown & (occupancy != 0)] = HIDDEN_OBSTACLE_COLOUR
    if inferred is not None:
        image[inferred] = INFERRED_OBSTACLE_COLOUR
    if path is not None:
        image[path[:, 1], path[:, 0]] = PATH_COLOUR
    image[start[1], start[0]] = START_COLOUR
    image[goal[1], goal[0]] = GOAL_COLOUR
    factor = scale or scale_for(occupancy.shape)
    return np.repeat(np.repeat(image, factor, axis=0), factor, axis=1)


def save_png(image: np.ndarray, path) -> None:
    """Write an RGB array to ``path`` as PNG, atomically."""
    from PIL import Image

    with atomic_path(path) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")
