"""Smooth waypoints: the grid path as a few straight segments (``--smooth``).

A grid path is a staircase of one-cell moves; a robot controller wants a few
waypoints and headings. :func:`smooth_path` pulls the string: from each
waypoint it goes straight to the farthest later cell of the path whose
segment keeps its clearance, and the cells in between are dropped.

Clearance here is continuous: the distance from every *point* of a segment
to the nearest obstacle cell centre (the metric the grid path's clearance
uses at cell centres; obstacles include the outside with
``border="obstacle"``, and a ROS map's unknown cells where ``--unknown``
makes them obstacles). A shortcut is taken only when its clearance is at
least ``required``: the larger of the robot radius and the grid path's own
least clearance (measured the same way, along its one-cell moves), so the
smoothed path is never closer to an obstacle than the grid path or the
robot radius. A 4-connected grid path's one-cell moves are closest to an
obstacle at their end cells, so there the grid path's clearance is its
``min_clearance`` metric; an 8-connected diagonal move can pass a little
closer than its two cells.

The clearance of a segment is exact (:func:`_segment_clearance`): obstacle
cells are enumerated around sample points half a cell apart along it,
skipping the stretches whose nearest cell is farther from every obstacle
than the required clearance plus the sampling slack (the obstacle distance
of the cells says so), and the exact point-to-segment distance is taken for
each obstacle found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..costs.costmaps import obstacle_distance, with_border

#: Sample points along a segment, this far apart (cells).
_STEP = 0.5
#: A point of the segment is within _STEP / 2 of a sample, and a sample within
#: sqrt(2) / 2 of its nearest cell centre.
_SLACK = _STEP / 2 + math.sqrt(0.5)


@njit(cache=True, nogil=True)
def _segment_clearance(ax, ay, bx, by, stop_below, within, occupancy, distance):
    """The least distance from the segment (ax, ay)-(bx, by) (cell
    coordinates: x = column, y = row) to an obstacle cell centre of
    ``occupancy`` that is ``within`` of it (inf if none), or a value below
    ``stop_below`` as soon as one is found (then the search stops).
    ``distance``: the obstacle distance of each cell of ``occupancy``."""
    height, width = occupancy.shape
    dx, dy = bx - ax, by - ay
    length_sq = dx * dx + dy * dy
    n = int(math.ceil(math.sqrt(length_sq) / _STEP)) + 1
    reach = within + _SLACK
    window = int(math.ceil(reach))
    best = np.inf
    last_x, last_y = -1, -1
    for k in range(n):
        t = k / (n - 1) if n > 1 else 0.0
        cx = int(math.floor(ax + t * dx + 0.5))
        cy = int(math.floor(ay + t * dy + 0.5))
        if cx == last_x and cy == last_y:
            continue
        last_x, last_y = cx, cy
        if distance[cy, cx] >= reach:
            continue  # no obstacle near this stretch
        for oy in range(max(0, cy - window), min(height, cy + window + 1)):
            for ox in range(max(0, cx - window), min(width, cx + window + 1)):
                if occupancy[oy, ox] == 0:
                    continue
                # exact distance from the obstacle centre to the segment
                u = 0.0
                if length_sq > 0.0:
                    u = ((ox - ax) * dx + (oy - ay) * dy) / length_sq
                    u = min(1.0, max(0.0, u))
                px, py = ax + u * dx - ox, ay + u * dy - oy
                d = math.sqrt(px * px + py * py)
                if d < best:
                    best = d
                    if best < stop_below:
                        return best
    return best


@njit(cache=True, nogil=True)
def segment_clearance(a, b, occupancy, distance):
    """The exact least distance from segment a-b (cell ``(x, y)``) to an
    obstacle cell centre: never more than at its ends, so the obstacles
    within that (plus the sampling slack) of it are all there is to check."""
    within = min(distance[a[1], a[0]], distance[b[1], b[0]])
    return min(within, _segment_clearance(float(a[0]), float(a[1]), float(b[0]), float(b[1]), -1.0, within,
                                          occupancy, distance))


@njit(cache=True, nogil=True)
def _pull_string(path, required, occupancy, distance):
    """Indices into ``path`` of the waypoints: from each, the farthest later
    cell whose segment has clearance >= ``required`` (found by halving
    between the next cell, always taken, and the farthest that passed)."""
    n = path.shape[0]
    keep = np.empty(n, dtype=np.int64)
    count = 0
    i = 0
    keep[count] = 0
    count += 1
    while i < n - 1:
        best = i + 1
        low, high = i + 2, n - 1
        while low <= high:
            middle = (low + high) // 2
            clearance = _segment_clearance(float(path[i, 0]), float(path[i, 1]), float(path[middle, 0]),
                                           float(path[middle, 1]), required, required, occupancy, distance)
            if clearance >= required:
                best = middle
                low = middle + 1
            else:
                high = middle - 1
        keep[count] = best
        count += 1
        i = best
    return keep[:count]


@dataclass(frozen=True)
class Waypoints:
    """A smoothed path: ``points`` (K, 2) int64 ``(x, y)`` cells of the grid
    path (their centres are the waypoints; start and goal included); ``length`` in cells;
    ``min_clearance``, the least distance of any of its points to an
    obstacle cell centre; ``turns``, its corners (K - 2); ``required``, the
    clearance every shortcut kept."""

    points: np.ndarray
    length: float
    min_clearance: float
    turns: int
    required: float

    def headings(self) -> np.ndarray:
        """The heading of each waypoint in radians, map-frame style (x to
        the right, y up, counter-clockwise from +x): the direction of the
        segment leaving it; the goal keeps the heading it arrives with."""
        if len(self.points) < 2:
            return np.zeros(len(self.points))
        step = np.diff(self.points, axis=0)
        yaw = np.arctan2(-step[:, 1], step[:, 0])  # rows grow downwards, y upwards
        return np.append(yaw, yaw[-1])


def smooth_path(path: np.ndarray, occupancy: np.ndarray, *, robot_radius: float = 0.0,
                border: str = "free", distance: np.ndarray | None = None) -> Waypoints:
    """The waypoints of grid ``path`` ((N, 2) int ``(x, y)``, start to goal)
    on ``occupancy`` (1 = obstacle): see the module doc. ``distance``: the
    map's :func:`~vikpath.costs.costmaps.obstacle_distance`, when the caller has
    it (used with ``border="free"``; a walled map is measured inside its
    wall, on a distance made here)."""
    path = np.ascontiguousarray(path, dtype=np.int64)
    walled = border == "obstacle"
    grid = with_border(occupancy, 1) if walled else np.ascontiguousarray(occupancy, dtype=np.uint8)
    if distance is None or walled:
        distance = obstacle_distance(grid)
    cells = path + (1 if walled else 0)
    # the grid path's own clearance, along its one-cell moves
    own = min((segment_clearance(a, b, grid, distance) for a, b in zip(cells[:-1], cells[1:])),
              default=float(distance[cells[0, 1], cells[0, 0]]))
    required = max(float(robot_radius), own)
    keep = _pull_string(cells, required, grid, distance)
    kept = cells[keep]
    least = min((segment_clearance(a, b, grid, distance) for a, b in zip(kept[:-1], kept[1:])), default=own)
    points = path[keep]
    length = float(np.sum(np.hypot(*np.diff(points, axis=0).T))) if len(points) > 1 else 0.0
    return Waypoints(points, length, float(least), max(len(points) - 2, 0), required)
