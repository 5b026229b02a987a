"""Cost fields of a few cells, recomputed where a change of the map reaches.

When some cells of a map change (a door closes, a sensor reveals a room),
the obstacle distance, the geometric P and R(I) change only near them: the
geometric P within its radius, R(I) within its rings, a robot's radius zone
within the radius. The functions here compute those fields on a window of
the map grown by that reach, with the outside of the map an obstacle where
``walled`` says so, exactly as the whole-map functions of
:mod:`vikpath.costs.costmaps` would there (the same kernels, on integer
squared distances and integer steps: the same values to the last bit).

Rectangles are ``(y0, y1, x0, x1)``, half-open, in map cells. Maps are
checked 0/1 arrays (the callers have checked them).
"""

from __future__ import annotations

import math

import numpy as np

from .costmaps import distance_field, geometric_prob_map, target_field

__all__ = ["Rect", "grown", "changed_rect", "union", "distance_near", "geometric_near", "target_near"]

Rect = tuple[int, int, int, int]


def grown(rect: Rect, by: int, shape: tuple[int, int]) -> Rect:
    """``rect`` grown by ``by`` cells on every side, within a map of ``shape``."""
    y0, y1, x0, x1 = rect
    height, width = shape
    return max(0, y0 - by), min(height, y1 + by), max(0, x0 - by), min(width, x1 + by)


def union(first: Rect | None, second: Rect | None) -> Rect | None:
    """The smallest rectangle holding both (None is empty)."""
    if first is None:
        return second
    if second is None:
        return first
    return (min(first[0], second[0]), max(first[1], second[1]), min(first[2], second[2]), max(first[3], second[3]))


def changed_rect(before: np.ndarray, after: np.ndarray, offset: tuple[int, int] = (0, 0)) -> Rect | None:
    """The smallest rectangle of the cells where ``before`` and ``after``
    differ (the same shape), moved by ``offset`` ``(y, x)``; None if none does.

    >>> a = np.zeros((4, 5), dtype=np.uint8); b = a.copy(); b[1, 2] = b[2, 3] = 1
    >>> changed_rect(a, b, (10, 20))
    (11, 13, 22, 24)
    """
    rows = np.flatnonzero((before != after).any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero((before != after).any(axis=0))
    return offset[0] + int(rows[0]), offset[0] + int(rows[-1]) + 1, offset[1] + int(cols[0]), offset[1] + int(cols[-1]) + 1


def _window(occupancy: np.ndarray, rect: Rect, walled: bool) -> np.ndarray:
    """``occupancy`` on ``rect`` with a ring of one cell around it: an
    obstacle where the ring lies outside the map and ``walled``, else free
    (a free ring changes nothing: the window's outside reads free)."""
    y0, y1, x0, x1 = rect
    height, width = occupancy.shape
    window = np.zeros((y1 - y0 + 2, x1 - x0 + 2), dtype=np.uint8)
    window[1:-1, 1:-1] = occupancy[y0:y1, x0:x1]
    if walled:
        if y0 == 0:
            window[0] = 1
        if y1 == height:
            window[-1] = 1
        if x0 == 0:
            window[:, 0] = 1
        if x1 == width:
            window[:, -1] = 1
    return window


def distance_near(occupancy: np.ndarray, rect: Rect, reach: float, *, walled: bool = False) -> np.ndarray:
    """The obstacle distance of the cells of ``rect``, exact where it is
    below ``reach`` (and at least ``reach`` where it is not): the map's
    :func:`~vikpath.costs.costmaps.distance_field` there, computed on
    ``rect`` grown by ``ceil(reach)`` cells."""
    by = math.ceil(reach)
    outer = grown(rect, by, occupancy.shape)
    field = distance_field(_window(occupancy, outer, walled))[1:-1, 1:-1]
    y0, y1, x0, x1 = rect
    return field[y0 - outer[0]:y1 - outer[0], x0 - outer[2]:x1 - outer[2]]


def geometric_near(occupancy: np.ndarray, rect: Rect, radius: float, *, walled: bool = False) -> np.ndarray:
    """The geometric P (:func:`~vikpath.costs.costmaps.geometric_prob_map`) of
    the cells of ``rect``, as the whole map's: it is 0 from ``radius`` on,
    so the distance is needed only below it."""
    return geometric_prob_map(None, distance=distance_near(occupancy, rect, radius, walled=walled), radius=radius)


def target_near(occupancy: np.ndarray, rect: Rect, ring_weights, *, walled: bool = False) -> np.ndarray:
    """R(I) (:func:`~vikpath.costs.costmaps.target_field`, 8-connected rings)
    of the cells of ``rect``, as the whole map's: a cell's value depends on
    the obstacles within its rings, so the window grows by their number + 1."""
    outer = grown(rect, len(ring_weights) + 1, occupancy.shape)
    field = target_field(_window(occupancy, outer, walled), ring_weights)[1:-1, 1:-1]
    y0, y1, x0, x1 = rect
    return field[y0 - outer[0]:y1 - outer[0], x0 - outer[2]:x1 - outer[2]]
