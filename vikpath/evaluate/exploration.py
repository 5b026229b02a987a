"""``vikpath eval --hide ... --sensor R``: drive each plan on the whole map,
replanning as the robot sees more of it.

A path planned on a partly observed map may run into a hidden wall; how
long it is says little until the robot has driven it. Here the robot, at
the start, knows the observed map and sees every cell within ``R`` cells
of itself (centre to centre, Euclidean; walls do not occlude: an
idealised range sensor; at least :data:`MIN_SENSOR_RADIUS`, so that it
sees the next cell of its plan before it moves there). It plans, then moves along the plan one cell at a
time, seeing as it goes; when a cell it sees is an obstacle on the plan
still ahead, it replans from where it stands on what it knows now, with its
P made afresh from the new mask (the learned P told the new mask, R(I) and
the geometric P of the newly observed map, and so on for each planner).
It stops at the goal, when its planner finds no path, or after
:data:`MAX_REPLANS` replans.

What a drive reports: whether it reached the goal, the length driven
(1 a side step, sqrt(2) a diagonal one), the number of replans and the
mean time of a replan (following the change and planning again). The
rows compare the driven length with the whole map's shortest path.

A planner follows the map through the drive
(:meth:`~vikpath.baselines.planners.Baseline.follow`): VikPath's Planner is
updated where the robot saw new cells
(:meth:`Planner.update <vikpath.planning.planner.Planner.update>`, exact:
the drive is the one a new Planner at each replan gives); the others are
prepared again.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np

from ..baselines.planners import MapContext

#: A drive that has replanned this often is stopped (it counts as not reaching the goal).
MAX_REPLANS = 200
#: The least sensor radius (cells): a diagonal neighbour's centre is sqrt(2) away.
MIN_SENSOR_RADIUS = 1.5


@dataclass(frozen=True)
class Drive:
    """A drive: whether it reached the goal, its length, its replans, and
    the cells it passed (``(x, y)`` from the start on)."""

    reached: bool
    length: float
    replans: int
    cells: list
    replan_ms: float = math.nan  # the mean time of a replan: following the change, then planning


class Knowledge:
    """What the robot knows of one map: the cells it has observed, and the
    P each planner needs of it, made on demand (``learned(visible)`` gives
    the learned P told the mask and ``blind(observed)`` the learned P of the
    observed map; either may be None when the evaluation has no model)."""

    def __init__(self, occupancy: np.ndarray, visible: np.ndarray, border: str, learned=None, blind=None):
        self.occupancy = occupancy
        self.visible = visible.copy()
        self.border = border
        self._learned, self._blind = learned, blind
        self._changed = None  # the rectangle of cells observed since take_changes

    def see(self, cell: tuple[int, int], radius: float) -> None:
        """Observe every cell within ``radius`` of ``cell`` ``(x, y)``."""
        x, y = cell
        height, width = self.visible.shape
        disc = _disc(radius)  # only the sensor's square: a drive sees a few cells a step
        reach = disc.shape[0] // 2
        y0, y1, x0, x1 = max(0, y - reach), min(height, y + reach + 1), max(0, x - reach), min(width, x + reach + 1)
        window = self.visible[y0:y1, x0:x1]
        np.bitwise_or(window, disc[y0 - y + reach:y1 - y + reach, x0 - x + reach:x1 - x + reach], out=window)
        # the sensor's square, not its new cells: Planner.update finds those (and it is one step of many)
        old = self._changed
        self._changed = (y0, y1, x0, x1) if old is None else (min(old[0], y0), max(old[1], y1),
                                                              min(old[2], x0), max(old[3], x1))

    def take_changes(self):
        """A rectangle ``(y0, y1, x0, x1)`` that holds every cell observed since the last call, or None."""
        changed, self._changed = self._changed, None
        return changed

    def context(self, p_source: str | None) -> MapContext:
        """The map as known now, with the learned P ``p_source`` names
        (``"learned"``: told the mask, ``"blind"``: not told, None: neither)."""
        observed = self.occupancy * self.visible
        learned = self._learned(self.visible) if p_source == "learned" and self._learned else None
        blind = self._blind(observed) if p_source == "blind" and self._blind else None
        return MapContext(observed, None, learned, self.border, visible=self.visible.copy(), blind_p=blind)


@functools.lru_cache(maxsize=8)
def _disc(radius: float) -> np.ndarray:
    """The cells within ``radius`` of the centre of a (2r + 1)-square, r = floor(radius) (read-only)."""
    reach = int(math.floor(radius))
    rows, cols = np.ogrid[-reach:reach + 1, -reach:reach + 1]
    disc = cols * cols + rows * rows <= radius * radius
    disc.flags.writeable = False
    return disc


def drive(planner, knowledge: Knowledge, start: tuple[int, int], goal: tuple[int, int],
          sensor_radius: float) -> Drive:
    """Drive ``planner`` (a :class:`~vikpath.baselines.planners.Baseline`)
    from ``start`` to ``goal`` on ``knowledge``'s map (see the module doc)."""
    p_source = planner.params.get("p") if planner.needs_learned_p else None
    here, length, replans, cells = start, 0.0, 0, [start]
    knowledge.see(here, sensor_radius)
    knowledge.take_changes()  # in the first context
    follower = planner.follow(knowledge.context(p_source))
    replan_s: list[float] = []

    def done(reached: bool) -> Drive:
        return Drive(reached, length, replans, cells, 1e3 * sum(replan_s) / len(replan_s) if replan_s else math.nan)

    began = None
    while True:
        attempt = follower.query(here, goal)
        if began is not None:
            replan_s.append(time.perf_counter() - began)
        if not attempt.found:
            return done(False)
        path_xy = np.asarray(attempt.path, dtype=np.int64).reshape(-1, 2)
        path = path_xy.tolist()
        # the plan's cells that are obstacles: whether the robot knows it yet is what it sees
        obstacles = np.flatnonzero(knowledge.occupancy[path_xy[:, 1], path_xy[:, 0]] != 0).tolist()
        visible = knowledge.visible
        blocked = False
        for step in range(1, len(path)):
            x, y = path[step]
            length += math.hypot(x - here[0], y - here[1])
            here = (x, y)
            cells.append(here)
            knowledge.see(here, sensor_radius)
            while obstacles and obstacles[0] <= step:  # passed (a drive stops before one it knows)
                obstacles.pop(0)
            if any(visible[path[index][1], path[index][0]] for index in obstacles):
                blocked = True
                break
        if not blocked:
            return done(here == goal)
        replans += 1
        if replans >= MAX_REPLANS:
            return done(False)
        began = time.perf_counter()
        follower.update(knowledge.context(p_source), knowledge.take_changes())
