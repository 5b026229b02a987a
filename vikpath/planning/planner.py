"""VikPath's planner: the public entry point for planning on one map.

:class:`Planner` does the per-map work once (validation, P, the search
layout, the first pass of the obstacle distance); :meth:`Planner.plan`
answers queries on it (:meth:`Planner.chunks`: many at once, through the
chunk engine of :mod:`vikpath.planning.chunks`). :func:`vikpath.plan` is the
one-call form of both and :func:`vikpath.plan_many` runs many queries on
every core (:mod:`vikpath.planning.api`).

The per-map work of an array P is one compiled call
(:func:`vikpath.search.grid.prepare_checked`: check the map and P, lay out
the padded grid); a query is one more
(:func:`vikpath.search.query.plan_query`: the search and its path, timed,
and with the metrics the path metrics and the standard A* they compare
with), after one per map for what the metrics need of it
(:func:`vikpath.search.grid.column_distances`, the first pass of the
obstacle distance: the second is done at the path's cells only).

Coordinates are ``(x, y)``: x = column, y = row, origin top-left. Occupancy is
1 = obstacle, 0 = free.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace

import numpy as np

from ..core.arrays import KERNEL_DTYPES, check_visible, prob_array, validate_occupancy, validate_prob_map
from ..core.defaults import (
    DEFAULT_CONNECTIVITY,
    DEFAULT_W_H,
    DEFAULT_W_O,
    DEFAULT_W_S,
    GEOMETRIC,
    MAX_WEIGHT,
    TARGET,
    check_connectivity,
    check_weight,
    check_workers,
    prob_source,
)
from ..core.errors import InputError
from ..core.memory import check_plan_memory
from ..core.numbers import check_int, check_real, whole_number
from ..costs.costmaps import (
    DEFAULT_CLEARANCE_RADIUS,
    DEFAULT_RING_WEIGHTS,
    check_border,
    distance_field,
    geometric_prob_map,
    ring_weights_reaching,
    target_field,
)
from ..costs.local import changed_rect, distance_near, geometric_near, grown, target_near, union
from ..costs.observed import inferred_obstacles, obstacle_threshold, with_inferred_obstacles
from ..model.prob_maps import learned_field, learned_prob_map, resampled_cells
from ..search.astar import load_kernels, search_query, search_states, state_slots
from ..search.grid import (
    STEP_LENGTHS,
    TURN_ANGLE,
    TURN_BOUND,
    column_distances,
    column_distances_into,
    grid_from_padded,
    move_tables,
    prepare_checked,
    zero_cost,
)
from ..search.query import plan_query
from ..search.workspace import SearchWorkspace, default_workspace
from .chunks import ChunkSearch, check_points, chunk_runner, integer_points, points_of, run_chunks
from .result import PlanResult, plan_settings, query_result

#: The integer types a point's coordinates may have on the fast path.
_PLAIN_INTEGERS = frozenset({int, np.int64, np.int32, np.intp, np.int16, np.int8,
                             np.uint64, np.uint32, np.uint16, np.uint8})


#: The least ``clearance`` (cells): P must reach at least the next cell.
MIN_CLEARANCE = 1.0


def robot_radius_limit(shape: tuple[int, int]) -> float:
    """The largest ``robot_radius`` (cells) a map of ``shape`` takes: its width + height."""
    return float(sum(shape))


def clearance_limit(shape: tuple[int, int]) -> float:
    """The largest ``clearance`` (cells) a map of ``shape`` takes: its longer side."""
    return float(max(shape))


def _slices(rect) -> tuple[slice, slice]:
    """A rectangle ``(y0, y1, x0, x1)`` of map cells as index slices."""
    return slice(rect[0], rect[1]), slice(rect[2], rect[3])


def _padded(rect) -> tuple[slice, slice]:
    """The same rectangle in the (H + 2, W + 2) padded layout of the search."""
    return slice(rect[0] + 1, rect[1] + 1), slice(rect[2] + 1, rect[3] + 1)


def plain_point(point, height: int, width: int):
    """``point`` as ``(x, y)`` of Python ints when it is a tuple or list of
    two integers (Python's or numpy's, not bools) or an integer array of
    two, inside a ``width`` x ``height`` map; else None (then
    :func:`_check_point` decides, and names what is wrong)."""
    kind = type(point)
    if kind is tuple or kind is list:
        if len(point) != 2:
            return None
        x, y = point
        if type(x) not in _PLAIN_INTEGERS or type(y) not in _PLAIN_INTEGERS:
            return None
        x, y = int(x), int(y)
    elif kind is np.ndarray and point.shape == (2,) and point.dtype.kind in "iu":
        x, y = int(point[0]), int(point[1])
    else:
        return None
    if 0 <= x < width and 0 <= y < height:
        return x, y
    return None


def plain_weight(value):
    """``value`` as a float when it is a Python int or float in
    [0, :data:`MAX_WEIGHT`], else None (then :func:`check_weight` decides)."""
    if type(value) is float or type(value) is int:
        if 0.0 <= value <= MAX_WEIGHT:
            return float(value)
    return None


def _check_point(name: str, point, occupancy: np.ndarray, inferred: np.ndarray | None = None,
                 prob: np.ndarray | None = None) -> tuple[int, int]:
    """``point`` as ``(x, y)`` of a free cell of ``occupancy``, or
    :class:`InputError` naming what is wrong; ``inferred`` (with its ``prob``):
    the unknown cells P makes obstacles, named as such."""
    try:
        x, y = (whole_number(value) for value in point)
    except (TypeError, ValueError):  # not a pair
        x = y = None
    if x is None or y is None:
        raise InputError(f"{name} must be a pair of integers (x, y), got {point!r}")
    height, width = occupancy.shape
    if not (0 <= x < width and 0 <= y < height):
        raise InputError(f"{name} ({x}, {y}) is outside the {width}x{height} map "
                         f"(x in 0..{width - 1}, y in 0..{height - 1})")
    if inferred is not None and inferred[y, x]:
        raise InputError(f"{name} ({x}, {y}) is an unknown cell that P makes an obstacle "
                         f"(P {prob[y, x]:.3f}); give a point P leaves free, or a map that observes it")
    if occupancy[y, x]:
        raise InputError(f"{name} ({x}, {y}) is on an obstacle")
    return x, y


def _raw_occupancy(occupancy) -> tuple[np.ndarray, bool]:
    """``occupancy`` as an array the compiled pass can check, and whether it
    is already known to be valid (an unusual dtype goes through
    :func:`validate_occupancy`, which refuses it or makes it uint8)."""
    array = np.asarray(occupancy)
    if array.ndim == 2 and array.size and array.dtype in KERNEL_DTYPES:
        return (array.view(np.uint8) if array.dtype == np.bool_ else array), False
    return validate_occupancy(array), True


class Planner:
    """VikPath's obstacle- and smoothness-aware weighted A* on one map.

    ``prob_map``, the obstacle probability map P:

    - ``None`` (the default): the learned P from ``model``, a trained Vision
      Kansformer file, or the model bundled with vikpath when ``model`` is
      ``None`` too;
    - ``"geometric"``: the analytic P from the obstacle distance
      (:func:`vikpath.costs.costmaps.geometric_prob_map`; no torch involved);
    - ``"target"``: R(I), the proximity target the model is trained on;
    - an array of the map's shape with values in [0, 1].

    Move cost ``d_step + w_o·P(next) + w_s·turn angle``; priority
    ``g + w_h·h`` with h the paper's h0 (Manhattan for 4-connected, octile
    for 8-connected) plus, by default, a lower bound on the turning still needed.
    ``prune_dominated=False`` and ``turn_aware_heuristic=False`` turn off
    the two exact speed-ups of :mod:`vikpath.search.astar` (both off:
    Algorithm 1 as printed, with the paper's h0; same cost, more states
    expanded).

    ``border``: what lies outside the map. ``"free"`` (the default, the
    paper's convention, which R(I) and training assume) or ``"obstacle"``
    for a map whose edge is a wall: then the outside counts as obstacle for
    the obstacle distance, the geometric P, R(I), the metrics and the learned
    P (see :data:`LEARNED_BORDER_WIDTH`). An array P is used as given.

    ``workspace``: the search's scratch arrays (default: the process-wide
    one). A Planner is not thread-safe unless each thread plans with its own
    workspace (:meth:`plan` takes one per call).

    ``robot_radius``: the robot's radius in cells (default none: a point).
    Cells whose centre is closer than this to an obstacle cell's centre
    (Euclidean) cannot be entered; a start or goal among them is refused,
    naming its distance to the nearest obstacle. P and the metrics still see
    the map's own obstacles; the metrics' ``min_clearance`` is then at least
    the radius.

    ``clearance``: the distance in cells at which the P vikpath makes
    reaches 0 (default: the paper's, 6 cells for the geometric P, R(I)'s 5
    dilation steps for R(I) and the learned P). The geometric P and R(I)
    take it directly; the learned P is inferred on the map resampled so that
    the model's reach spans it, then interpolated back (cheaper on fine
    maps: a clearance of 15 cells infers on a ninth of the cells).

    ``visible``: for a partly observed map, its visibility mask (the map's
    shape, 1 = observed, 0 = unknown; default: all observed). What the
    occupancy says of an unknown cell is ignored. The learned P is inferred
    there (told which cells are unknown) and the search may enter an
    unknown cell unless P makes it an inferred obstacle; the geometric P and
    R(I) are of the observed map. :mod:`vikpath.costs.observed` has the rules;
    ``settings["observed"]`` counts the unknown cells and the inferred
    obstacles, and :attr:`inferred` holds the latter.

    ``max_memory``: bytes the planner may use (default: what the machine has
    available now). A map whose estimated need is larger
    (:func:`vikpath.core.memory.plan_bytes`, about 79 bytes a cell 4-connected
    and 134 8-connected with the turning term) is refused with the estimate
    before anything is allocated.

    ``live``: a planner you will :meth:`update`. With the learned P it keeps
    what made P (every window's scores, P's bounds: about 12 bytes a cell
    more while it lives, 29 on a partly observed map; ``max_memory``
    counts them) from the start, so that its first update is as
    fast as the later ones; without it the first update makes them, about
    as long as making P. Nothing changes for the other P sources.
    """

    def __init__(self, occupancy, *, prob_map=None, model=None, w_h: float = DEFAULT_W_H,
                 w_o: float = DEFAULT_W_O, w_s: float = DEFAULT_W_S,
                 connectivity: int = DEFAULT_CONNECTIVITY, prune_dominated: bool = True,
                 turn_aware_heuristic: bool = True, workspace: SearchWorkspace | None = None,
                 border: str = "free", max_memory: int | None = None,
                 robot_radius: float | None = None, clearance: float | None = None,
                 visible=None, live: bool = False) -> None:
        raw, checked = _raw_occupancy(occupancy)
        # what update() rebuilds from: the options as given (the map and mask are kept below)
        self._options = dict(prob_map=prob_map, model=model, w_h=w_h, w_o=w_o, w_s=w_s, connectivity=connectivity,
                             prune_dominated=prune_dominated, turn_aware_heuristic=turn_aware_heuristic,
                             workspace=workspace, border=border, max_memory=max_memory, robot_radius=robot_radius,
                             clearance=clearance, live=live)
        self._visible = None  # the visibility mask (uint8), None when every cell is observed
        if visible is not None:
            visible = check_visible(visible, raw.shape)
            if visible.all():
                visible = None  # nothing unknown: the plain map
            else:
                raw = (validate_occupancy(raw) if not checked else raw) * visible  # unknown cells read free
                checked = True
        self.robot_radius = 0.0 if robot_radius is None else check_real(
            robot_radius, "robot_radius", low=0.0, high=robot_radius_limit(raw.shape))
        self.clearance = None if clearance is None else check_real(
            clearance, "clearance", low=MIN_CLEARANCE, high=clearance_limit(raw.shape))
        connectivity, self.w_h, self.w_o, self.w_s = check_planner_options(
            raw.shape, prob_map=prob_map, w_h=w_h, w_o=w_o, w_s=w_s, connectivity=connectivity,
            max_memory=max_memory, live=live, masked=visible is not None, clearance=self.clearance, border=border)
        self.border = border
        self._walled = check_border(border)
        self.connectivity = connectivity
        self.prune_dominated = bool(prune_dominated)
        self.turn_aware_heuristic = bool(turn_aware_heuristic)
        self.prob_map_ms = 0.0  # time to infer a learned P (not part of the search latency)
        self._distance = None
        self._max_memory = max_memory
        # R(I)'s rings at this clearance: R(I) as a P, and the rule for P's obstacles in unknown space
        self._rings = DEFAULT_RING_WEIGHTS if self.clearance is None else ring_weights_reaching(self.clearance)
        if model is not None and prob_map is not None:
            raise InputError("give either prob_map or model, not both")
        learned_parts = None  # what made a learned P, kept for updates when live
        if isinstance(prob_map, str) or prob_map is None:
            if prob_map not in (GEOMETRIC, TARGET, None):
                raise InputError(f"prob_map must be an array, None, {GEOMETRIC!r} or {TARGET!r}, "
                                 f"got {prob_map!r}")
            raw = validate_occupancy(raw) if not checked else raw  # P is made from it
            checked = True
            if prob_map == GEOMETRIC:
                distance = distance_field(raw, walled=self._walled)
                prob = geometric_prob_map(raw, distance=distance, radius=self.clearance or DEFAULT_CLEARANCE_RADIUS)
                if self.robot_radius > 0:  # the zone needs it too; otherwise not kept, 8 bytes a cell
                    self._distance = distance
                self.cost_source = prob_map
            elif prob_map == TARGET:
                prob = target_field(raw, self._rings, walled=self._walled).astype(np.float64)
                self.cost_source = prob_map
            elif live:  # P made as a field that updates refresh in part
                learned_parts, self.cost_source, self.prob_map_ms = learned_field(
                    raw, model, border=border, clearance=self.clearance, visible=visible)
                prob = learned_parts.prob.astype(np.float64)
            else:
                learned, self.cost_source, self.prob_map_ms = learned_prob_map(
                    raw, model, border=border, clearance=self.clearance, visible=visible)
                prob = learned.astype(np.float64)  # the model's P is checked finite; prepare_checked below checks the range
        else:
            if self.clearance is not None:
                raise InputError("clearance sets where the P vikpath makes reaches 0: it does not apply "
                                 "to a prob_map array (make that P with the clearance you want)")
            prob = prob_array(prob_map)
            if prob.shape != raw.shape:
                raise InputError(f"prob_map has shape {prob.shape}, the map has shape {raw.shape}")
            self.cost_source = "prob_map"
        self._visible = visible
        self._observed_map = raw  # the observed map, before P's inferred obstacles (for update)
        self._owned = False  # whether the arrays are this planner's own, not the caller's (update copies first)
        # the learned P's parts (LearnedField or ResampledField): made by the first update, or now when live
        self._learned_field = learned_parts
        #: the unknown cells P makes obstacles (bool, the map's shape), or None
        self.inferred = None
        self._through_inferred = None  # the Planner of last resort: inferred obstacles passable
        if visible is not None:
            threshold = None
            if prob_map is None or not isinstance(prob_map, str):  # a P that infers: the model's or given
                self._observed = raw  # a bad P is refused below
                raw, self.inferred, threshold = with_inferred_obstacles(raw, prob, visible, self._rings)
            observed_settings = {"unknown_cells": int(visible.size - np.count_nonzero(visible)),
                                 "inferred_obstacles": 0 if self.inferred is None else int(self.inferred.sum()),
                                 "obstacle_threshold": threshold}
        bad, bad_prob, passable, enter_cost = prepare_checked(raw, prob, self.w_o)
        if bad:
            validate_occupancy(raw)  # raises, naming the first bad value
        if bad_prob:
            validate_prob_map(prob, raw.shape)  # raises, with the count or the range
        self.occupancy = raw if raw.dtype == np.uint8 else raw.astype(np.uint8)  # 0/1 by now
        self.occupancy = np.ascontiguousarray(self.occupancy)
        self.prob_map = np.ascontiguousarray(prob)
        # which arrays may be the caller's own (update copies those before it writes)
        self._borrowed = (np.may_share_memory(self.occupancy, occupancy)
                          or np.may_share_memory(self._observed_map, occupancy),
                          isinstance(prob_map, np.ndarray) and np.may_share_memory(self.prob_map, prob_map))
        height, width = self.occupancy.shape
        self._height, self._width = height, width
        self._obstacle_passable = passable  # the map's own obstacles: the metrics' clearance
        if self.robot_radius > 0:  # self.distance is kept for the start and goal messages
            passable = passable.copy()
            passable.reshape(height + 2, width + 2)[1:-1, 1:-1][self.distance < self.robot_radius] = 0
        self._grid = grid_from_padded(height, width, connectivity, passable, enter_cost)
        grid = self._grid
        directional = self.w_s > 0.0
        n_slots = state_slots(connectivity, directional)
        self._n_states = search_states(grid.passable.shape[0], connectivity, directional)
        # plan_query's arguments, laid out once per map
        self._search_map = search_layout(grid.passable, grid.enter_cost, height, width, connectivity, n_slots)
        self._search_settings = (self.w_h, self.w_s, self.w_s if self.turn_aware_heuristic else 0.0,
                                 directional, self.prune_dominated)
        # What the metrics need of the map; the column distances are made on
        # the first query that asks for metrics.
        self._metrics_map = (self._walled, self.prob_map, zero_cost(grid.passable.shape[0]))
        self._column_sq = None
        self._workspace = workspace
        self._settings = plan_settings(self.w_h, self.w_o, self.w_s, self.connectivity, self.cost_source, border,
                                       prune_dominated=self.prune_dominated,
                                       turn_aware_heuristic=self.turn_aware_heuristic)
        if self.robot_radius > 0:
            self._settings["robot_radius"] = self.robot_radius
        if self.clearance is not None:
            self._settings["clearance"] = self.clearance
        if visible is not None:
            self._settings["observed"] = observed_settings
        load_kernels()  # keep numba's one-off loading out of the first latency

    @property
    def settings(self) -> dict:
        return dict(self._settings)

    @property
    def distance(self) -> np.ndarray:
        """The exact obstacle distance of every cell (with this planner's
        border), made on first use: the metrics need it only at a path's
        cells and work it out there."""
        if self._distance is None:
            self._distance = distance_field(self.occupancy, walled=self._walled)
        return self._distance

    def update(self, patch, at=(0, 0), *, visible=None, prob_map=None) -> tuple[int, int, int, int] | None:
        """Change the map: ``patch`` (a 2-D 0/1 array, 1 = obstacle) replaces
        the occupancy from cell ``at`` = ``(x, y)`` (its top-left corner) on;
        ``visible`` (the patch's shape, 1 = observed) the same cells of the
        visibility mask of a partly observed map; ``prob_map`` (the patch's
        shape, in [0, 1]) the same cells of P for a planner made with a P
        array (which vikpath cannot remake).

        Afterwards the planner answers exactly as a :class:`Planner` made
        from scratch on the changed map would: the same P to the last bit,
        the same paths, costs and metrics. The geometric P, R(I), a P array,
        the robot-radius zone, the obstacle distances the metrics start from
        and the search's arrays are refreshed only where the change reaches
        (the P's radius or rings, the robot radius). The learned P too: the
        model's windows that hold a changed cell are scored again and
        blended where they lie (:class:`~vikpath.model.prob_maps.LearnedField`;
        when the change moves the map's lowest or highest score, every cell's
        P is normalised again from the kept scores: a pass over memory, not
        the model); its first update makes those parts once, as long as
        making P. A learned P with ``clearance`` the same way on its
        resampled map (:class:`~vikpath.model.prob_maps.ResampledField`: the
        coarse cells over the change made again, their windows re-scored,
        the fine cells that read them interpolated again). The inferred
        obstacles of a partly observed map (a learned P or a P array told
        the mask) follow P where it changed. Only a map that becomes (or
        stops being) partly observed is made again whole. An update that is
        refused (a rebuild that would not fit in ``max_memory``) or fails
        leaves the planner on the map as it was. Returns the
        rectangle of cells whose occupancy or visibility changed,
        ``(y0, y1, x0, x1)`` half-open, or None when nothing did.

        >>> import numpy as np
        >>> planner = Planner(np.zeros((3, 5), dtype=np.uint8), prob_map="geometric")
        >>> planner.plan((0, 1), (4, 1)).path.tolist()
        [[0, 1], [1, 1], [2, 1], [3, 1], [4, 1]]
        >>> planner.update(np.ones((2, 1), dtype=np.uint8), at=(2, 0))  # a wall from the top
        (0, 2, 2, 3)
        >>> planner.plan((0, 1), (4, 1)).path.tolist()
        [[0, 1], [0, 2], [1, 2], [2, 2], [3, 2], [4, 2], [4, 1]]
        """
        height, width = self._height, self._width
        patch = validate_occupancy(patch)
        x, y = at if isinstance(at, tuple | list) and len(at) == 2 else (None, None)
        if not (type(x) in _PLAIN_INTEGERS and type(y) in _PLAIN_INTEGERS):
            raise InputError(f"at must be a pair of integers (x, y), got {at!r}")
        rows, cols = patch.shape
        if not (0 <= x and 0 <= y and x + cols <= width and y + rows <= height):
            raise InputError(f"a {cols}x{rows} patch at ({x}, {y}) does not fit the {width}x{height} map")
        if visible is not None:
            visible = check_visible(visible, patch.shape, name="visible")
        if prob_map is not None:
            if self._options["prob_map"] is None or isinstance(self._options["prob_map"], str):
                raise InputError("prob_map patches are for a planner made with a P array; this one makes its P")
            prob_map = validate_prob_map(prob_map, patch.shape)
        elif self.cost_source == "prob_map":
            raise InputError("this planner plans on the P array it was given: give the patch's P (prob_map=)")
        self._own_arrays()
        was_masked = self._visible is not None
        window = (slice(y, y + rows), slice(x, x + cols))
        visible_array = self._visible
        before_visible = None if self._visible is None else self._visible[window].copy()
        if visible is not None and self._visible is None and not visible.all():
            self._visible = np.ones((height, width), dtype=np.uint8)
        if visible is not None and self._visible is not None:
            self._visible[window] = visible
        mask = None if self._visible is None else self._visible[window]
        observed = patch if mask is None else patch * mask
        before = self._observed_map[window].copy()
        self._observed_map[window] = observed
        changed = union(changed_rect(before, observed, (y, x)),
                        None if before_visible is None and mask is None else
                        changed_rect(np.ones_like(patch) if before_visible is None else before_visible,
                                     np.ones_like(patch) if mask is None else mask, (y, x)))
        before_p = None
        if prob_map is not None:
            changed_p = changed_rect(self.prob_map[window], prob_map, (y, x))
            before_p = self.prob_map[window].copy()
            self.prob_map[window] = prob_map
        else:
            changed_p = None
        if changed is None and changed_p is None:
            return None
        if self._visible is not None and self._visible.all():
            self._visible = None  # as a planner made on this map: the plain map
        rebuild = was_masked != (self._visible is not None)  # a map that became (or stopped being) partly observed
        try:
            if rebuild:
                self._rebuild()
            else:
                self._local_update(changed, changed_p)
        except Exception:  # refused (a rebuild that would not fit in memory) or failed: the map as it was
            self._observed_map[window] = before
            if visible_array is not None:
                visible_array[window] = before_visible
            self._visible = visible_array
            if before_p is not None:
                self.prob_map[window] = before_p
            if not rebuild:  # a refresh cut short: what it had refreshed made again from the map as it was
                self._rebuild()
            raise
        return changed if changed is not None else changed_p

    def update_cells(self, cells, values, *, visible=None, prob_map=None) -> tuple[int, int, int, int] | None:
        """Change single cells, such as a laser scan's hits: ``cells`` an
        (N, 2) integer array of ``(x, y)``, ``values`` their N occupancies
        (0/1, 1 = obstacle); ``visible`` their N visibilities on a partly
        observed map (1 = observed; None: the mask as it is), ``prob_map``
        their N values of P for a planner made with a P array. A cell given
        twice takes its last values. The same as :meth:`update` of the
        rectangle that holds the cells, every other cell of it as it is;
        returns what :meth:`update` returns.

        >>> import numpy as np
        >>> planner = Planner(np.zeros((3, 5), dtype=np.uint8), prob_map="geometric")
        >>> planner.update_cells([[2, 0], [2, 1]], [1, 1])  # a wall from the top
        (0, 2, 2, 3)
        >>> planner.plan((0, 1), (4, 1)).path.tolist()
        [[0, 1], [0, 2], [1, 2], [2, 2], [3, 2], [4, 2], [4, 1]]
        """
        cells = np.asarray(cells)
        if cells.ndim != 2 or cells.shape[1] != 2 or len(cells) == 0 or cells.dtype.kind not in "iu":
            raise InputError(f"cells must be a non-empty (N, 2) array of integer (x, y), got shape {cells.shape} "
                             f"of {cells.dtype}")
        xs, ys = cells[:, 0].astype(np.int64), cells[:, 1].astype(np.int64)  # past int64: negative, off the map
        off = np.flatnonzero((xs < 0) | (xs >= self._width) | (ys < 0) | (ys >= self._height))
        if off.size:
            i = int(off[0])
            x, y = cells[i].tolist()
            raise InputError(f"cells[{i}] ({x}, {y}) is off the {self._width}x{self._height} map")
        given = {"values": _cell_values("values", values, len(cells))}
        given.update({name: _cell_values(name, value, len(cells), p=name == "prob_map")
                      for name, value in (("visible", visible), ("prob_map", prob_map)) if value is not None})
        # the last of a cell given twice: np.unique keeps the first of the reversed order
        _, first_reversed = np.unique((ys * self._width + xs)[::-1], return_index=True)
        last = len(cells) - 1 - first_reversed
        y0, x0 = int(ys.min()), int(xs.min())
        window = (slice(y0, int(ys.max()) + 1), slice(x0, int(xs.max()) + 1))
        rows, cols = ys[last] - y0, xs[last] - x0
        patch = self._observed_map[window].copy()
        patch[rows, cols] = given["values"][last]
        mask = patch_p = None
        if "visible" in given:
            mask = np.ones_like(patch) if self._visible is None else self._visible[window].copy()
            mask[rows, cols] = given["visible"][last]
        if "prob_map" in given:
            patch_p = self.prob_map[window].copy()
            patch_p[rows, cols] = given["prob_map"][last]
        return self.update(patch, at=(x0, y0), visible=mask, prob_map=patch_p)

    def _own_arrays(self) -> None:
        """The map, P and mask as this planner's own copies (they may be the
        caller's arrays until the first update), every reference moved to them."""
        if self._owned:
            return
        borrowed_map, borrowed_p = self._borrowed
        observed = validate_occupancy(self._observed_map)
        if borrowed_map:
            observed = observed.copy()
        occupancy = self.occupancy if self.inferred is not None else observed
        prob = self.prob_map.copy() if borrowed_p else self.prob_map
        if getattr(self, "_observed", None) is not None:
            self._observed = observed
        self._observed_map, self.occupancy, self.prob_map = observed, occupancy, prob
        self._metrics_map = (self._metrics_map[0], prob, self._metrics_map[2])
        self._visible = None if self._visible is None else self._visible.copy()
        self._owned = True

    def _rebuild(self) -> None:
        """The planner made again from its map and options (what :meth:`update`
        does where it cannot refresh in part), keeping this object."""
        options = dict(self._options)
        if not (options["prob_map"] is None or isinstance(options["prob_map"], str)):
            options["prob_map"] = self.prob_map
        fresh = Planner(self._observed_map, visible=self._visible, **options)
        fresh._options = self._options
        self.__dict__.update(fresh.__dict__)
        self._own_arrays()

    def _local_update(self, changed, changed_p) -> None:
        """Refresh what the change of ``changed`` (the observed map or the
        mask) and ``changed_p`` (a P array's cells) reaches."""
        source = self._options["prob_map"]
        shape = (self._height, self._width)
        if source is None:  # the learned P, refreshed where the change reaches
            changed_p = self._refresh_learned(changed)
        elif isinstance(source, str) and changed is not None:  # the geometric P or R(I) within its reach
            if source == GEOMETRIC:
                radius = self.clearance or DEFAULT_CLEARANCE_RADIUS
                reach = grown(changed, math.ceil(radius), shape)
                self.prob_map[_slices(reach)] = geometric_near(self._observed_map, reach, radius, walled=self._walled)
            else:
                reach = grown(changed, len(self._rings) + 1, shape)
                self.prob_map[_slices(reach)] = target_near(self._observed_map, reach, self._rings,
                                                            walled=self._walled)
            changed_p = union(changed_p, reach)
        search_changed = changed  # the cells of the map the search sees that may have changed
        if self.inferred is not None:  # P's inferred obstacles (a learned P or a P array told a mask) follow it
            search_changed = union(changed, changed_p)
            cells = _slices(search_changed)
            self.inferred[cells] = inferred_obstacles(self.prob_map[cells], self._visible[cells],
                                                      obstacle_threshold(self._rings))
            self.occupancy[cells] = np.maximum(self._observed_map[cells], self.inferred[cells].view(np.uint8))
        else:  # the geometric P and R(I) infer nothing, nor does any P on a fully observed map
            self.occupancy = self._observed_map
        self._refresh_search(union(changed_p, changed), search_changed)

    def _refresh_learned(self, changed):
        """The learned P after a change of ``changed``: its windows, blend and
        bounds refreshed where the change reaches (:class:`LearnedField`, made
        on the first update: then P is made once more, whole); the rectangle
        of cells whose P may have changed."""
        if self._learned_field is None:
            self._learned_field, _, _ = learned_field(self._observed_map, self._options["model"], border=self.border,
                                                      visible=self._visible, clearance=self.clearance)
            changed_p = (0, self._height, 0, self._width)
        else:
            changed_p = self._learned_field.update(self._observed_map, self._visible, changed)
        cells = _slices(changed_p)
        self.prob_map[cells] = self._learned_field.prob[cells]
        return changed_p

    def _refresh_search(self, refresh, search_changed) -> None:
        """The search's arrays on ``refresh`` (cells whose P or map may have
        changed), the robot-radius zone and the metrics' column distances
        around ``search_changed`` (cells of the map the search sees)."""
        shape = (self._height, self._width)
        height, width = shape
        occupancy = self.occupancy
        obstacle_passable = self._obstacle_passable.reshape(height + 2, width + 2)
        if refresh is not None:  # as prepare_checked lays them out: passable where free, w_o·P to enter
            obstacle_passable[_padded(refresh)] = occupancy[_slices(refresh)] == 0
            self._grid.enter_cost.reshape(height + 2, width + 2)[_padded(refresh)] = \
                self.w_o * self.prob_map[_slices(refresh)]
        if search_changed is not None:
            if self.robot_radius > 0:  # the zone within the radius of the changed cells
                zone = grown(search_changed, math.ceil(self.robot_radius), shape)
                far = distance_near(occupancy, zone, self.robot_radius, walled=self._walled) >= self.robot_radius
                passable = self._grid.passable.reshape(height + 2, width + 2)
                passable[_padded(zone)] = obstacle_passable[_padded(zone)] & far
            if self._column_sq is not None:  # the metrics' column distances, column by column
                x0, x1 = search_changed[2], search_changed[3]
                block = np.ascontiguousarray(obstacle_passable[:, x0:x1 + 2]).ravel()
                columns = np.empty((height, x1 - x0), dtype=self._column_sq.dtype)
                column_distances_into(block, height, x1 - x0, self._walled, columns)
                self._column_sq[:, x0:x1] = columns
            self._distance = None  # the whole map's distance, made again when asked
        self._through_inferred = None
        self._observed_settings()

    def _observed_settings(self) -> None:
        """``settings["observed"]`` as a planner made on the map now would have it."""
        if self._visible is None:
            self._settings.pop("observed", None)
            return
        observed = self._settings.get("observed", {"obstacle_threshold": None})
        self._settings["observed"] = {
            "unknown_cells": int(self._visible.size - np.count_nonzero(self._visible)),
            "inferred_obstacles": 0 if self.inferred is None else int(self.inferred.sum()),
            "obstacle_threshold": observed["obstacle_threshold"]}

    @property
    def observed_map(self) -> np.ndarray:
        """The map as observed (1 = obstacle; unknown cells free), before the
        obstacles P infers in unknown space (:attr:`occupancy` holds those too)."""
        return self._observed_map

    @property
    def visible(self) -> np.ndarray | None:
        """The visibility mask (1 = observed), None when every cell is."""
        return self._visible

    def _column_distances(self) -> np.ndarray:
        """The map's column distances the metrics start from, made on first use."""
        if self._column_sq is None:
            grid = self._grid
            self._column_sq = column_distances(self._obstacle_passable, grid.height, grid.width, self._walled)
        return self._column_sq

    def plan(self, start, goal, *, with_metrics: bool = True,
             workspace: SearchWorkspace | None = None) -> PlanResult:
        """Plan from ``start`` to ``goal`` (``(x, y)`` each, free cells of the map).

        ``with_metrics=False`` skips the path metrics and the standard A*
        they compare with (``metrics`` then holds the timings only).
        ``workspace``: scratch arrays for this call (one per thread when
        threads share a Planner); default: the planner's.

        On a partly observed map, when the unknown cells P makes obstacles
        leave no way to the goal, the search runs again with them passable
        at the cost P gives (the last resort of a robot that must explore);
        ``settings["observed"]["through_inferred_obstacles"]`` then says so.
        """
        return self._or_last_resort(self._plan(start, goal, with_metrics, workspace), start, goal,
                                    with_metrics, workspace)

    def _or_last_resort(self, result: PlanResult, start, goal, with_metrics: bool,
                        workspace: SearchWorkspace | None) -> PlanResult:
        """``result``, or where it found no path because the unknown cells P
        makes obstacles leave no way, the search through them (see :meth:`plan`)."""
        if result.found or result.error is not None or self.inferred is None or not self.inferred.any():
            return result
        # P's obstacles leave no way: the last resort takes them as passable at their cost
        if self._through_inferred is None:
            self._through_inferred = Planner(
                self._observed, prob_map=self.prob_map, w_h=self.w_h, w_o=self.w_o, w_s=self.w_s,
                connectivity=self.connectivity, prune_dominated=self.prune_dominated,
                turn_aware_heuristic=self.turn_aware_heuristic, border=self.border,
                robot_radius=self.robot_radius or None, workspace=self._workspace, max_memory=self._max_memory)
        last_resort = self._through_inferred._plan(start, goal, with_metrics, workspace)
        if not last_resort.found:
            return result
        settings = dict(self._settings, observed=dict(self._settings["observed"], through_inferred_obstacles=True))
        return replace(last_resort, settings=settings)

    def _plan(self, start, goal, with_metrics: bool, workspace: SearchWorkspace | None) -> PlanResult:
        """:meth:`plan` on this planner's own map."""
        stride = self._width + 2
        passable = self._grid.passable
        start_cell = self._cell("start", start, passable, stride)
        goal_cell = self._cell("goal", goal, passable, stride)
        ws = workspace or self._workspace or default_workspace()
        metrics = (self._column_distances(), True, *self._metrics_map) if with_metrics else None
        return answer_query(self._search_map, start_cell, goal_cell, self._search_settings, self._n_states, ws,
                       metrics, self.prob_map_ms, self._settings.copy())

    def _cell(self, name: str, point, passable: np.ndarray, stride: int) -> int:
        """``point`` as a padded flat cell the search may start or end in, or
        :class:`InputError` naming what is wrong with it."""
        plain = plain_point(point, self._height, self._width)
        if plain is None or not passable[(plain[1] + 1) * stride + plain[0] + 1]:
            # raises, or a point of another type
            plain = _check_point(name, point, self.occupancy, self.inferred, self.prob_map)
            cell = (plain[1] + 1) * stride + plain[0] + 1
            if not passable[cell]:  # free, but too close for the robot
                x, y = plain
                raise InputError(f"{name} ({x}, {y}) is {self.distance[y, x]:.3g} cells from the nearest "
                                 f"obstacle, closer than the robot radius {self.robot_radius:g}")
            return cell
        return (plain[1] + 1) * stride + plain[0] + 1

    def plan_many(self, starts, goals, *, with_metrics: bool = True,
                  workers: int | None = None) -> list[PlanResult]:
        """:meth:`plan` for query i from ``starts[i]`` to ``goals[i]``, for every
        i, on every core: ``starts``, ``goals`` (N, 2) arrays of ``(x, y)``,
        ``workers`` threads (default: up to 2 cores). The map is laid out
        once, here, and shared by the threads. Returns one
        :class:`PlanResult` per query, in query order; a query :meth:`plan`
        would refuse gets a result with its message in ``error`` and the
        rest go on (as :func:`vikpath.plan_many`, which this is for one map).
        """
        chunks = self.chunks(starts, goals, with_metrics=with_metrics, workers=workers)
        return [result for chunk in chunks for result in chunk]

    def chunks(self, starts, goals, *, with_metrics: bool = True,
               workers: int | None = None) -> Iterator[list[PlanResult]]:
        """:meth:`plan_many`, lazily: the results chunk by chunk, in query
        order, each chunk as soon as it is done, while the threads plan the
        chunks after it (the query stream writes each chunk's answers as
        they come). The chunk engine (:mod:`vikpath.planning.chunks`) runs
        the queries on this planner's own padded grid, laid out once and
        shared by the threads read only."""
        starts = check_points("starts", starts, None)
        goals = check_points("goals", goals, len(starts))
        workers = check_workers(workers)
        points = points_of(starts, goals)
        grid = self._grid
        column_distance = np.zeros((1, 1), dtype=np.float32)  # unused without the metrics (column_dtype's)
        if with_metrics:
            column_distance = self._column_distances()

        def plan_alone(i: int) -> PlanResult:
            # this thread's workspace, not one the Planner may have been given: threads run this at once
            return self.plan(*points(i), with_metrics=with_metrics, workspace=default_workspace())

        search = ChunkSearch(self.w_h, self.w_o, self.w_s, self._search_settings[2], self.connectivity,
                             self.prune_dominated, self._walled, self.occupancy.shape)
        run = chunk_runner(
            search, chunk_maps=lambda first, stop: (self.occupancy[None], self.prob_map[None],
                                                    np.zeros(stop - first, dtype=np.int64)),
            start_xy=integer_points(starts), goal_xy=integer_points(goals),
            prepared=(grid.passable, grid.enter_cost, column_distance), zero=self._metrics_map[2],
            with_metrics=with_metrics, plan_alone=plan_alone, settings=self._settings,
            prob_map_ms=self.prob_map_ms)
        chunks = run_chunks(run, len(starts), workers, self.occupancy.size)
        if self.inferred is None or not self.inferred.any():
            return chunks
        # the compiled chunks search the believed map only: a query they find no way for takes
        # the last resort here, as plan() does (this thread's workspace)
        return ([self._or_last_resort(result, *points(first + k), with_metrics, default_workspace())
                 for k, result in enumerate(chunk)] for first, chunk in _numbered(chunks))


def _cell_values(name: str, values, n: int, *, p: bool = False) -> np.ndarray:
    """:meth:`Planner.update_cells`' ``values``, ``visible`` (0/1) or
    ``prob_map`` (in [0, 1]): ``n`` of them, or an :class:`InputError` naming ``name``."""
    array = np.asarray(values)
    if array.shape != (n,) or array.dtype.kind not in ("iuf" if p else "iub"):
        raise InputError(f"{name} must be {n} {'numbers in [0, 1]' if p else 'values of 0 or 1'}, one a cell, "
                         f"got shape {array.shape} of {array.dtype}")
    if p:
        if not (np.isfinite(array).all() and array.min() >= 0 and array.max() <= 1):
            raise InputError(f"{name} must be finite numbers in [0, 1]")
        return array.astype(np.float64)
    if array.min() < 0 or array.max() > 1:
        raise InputError(f"{name} must hold only 0 and 1")
    return array.astype(np.uint8)


def _plain_clearance(clearance) -> bool:
    """Whether ``clearance`` is one the memory estimate can resample for (the
    Planner refuses any other with its own message)."""
    return isinstance(clearance, int | float) and math.isfinite(clearance) and clearance >= MIN_CLEARANCE


def check_planner_options(shape: tuple[int, int], *, prob_map=None, w_h=DEFAULT_W_H, w_o=DEFAULT_W_O,
                          w_s=DEFAULT_W_S, connectivity=DEFAULT_CONNECTIVITY,
                          max_memory: int | None = None, live: bool = False, masked: bool = False,
                          clearance: float | None = None, border: str = "free") -> tuple[int, float, float, float]:
    """What :class:`Planner` checks of its options before it makes anything:
    the connectivity, the weights, and whether a map of ``shape`` fits in
    memory (``max_memory``, or what is available; ``live`` and ``masked``:
    a live planner on a partly observed map keeps more; ``clearance`` (cells,
    checked) and ``border``: a learned P is inferred on the map resampled
    for it). Returns ``(connectivity,
    w_h, w_o, w_s)``; :class:`InputError` for the first that is wrong. The
    command line calls it before its notices, so a refusal is its one line."""
    connectivity = check_connectivity(connectivity)
    weights = tuple(check_weight(name, value) for name, value in (("w_h", w_h), ("w_o", w_o), ("w_s", w_s)))
    check_plan_memory(*shape, connectivity=connectivity, directional=weights[2] > 0.0, cost=prob_source(prob_map),
                      max_memory=None if max_memory is None else check_int(max_memory, "max_memory", low=1),
                      live=live, masked=masked,
                      resampled_cells=resampled_cells(shape, clearance, border) if prob_map is None and
                      _plain_clearance(clearance) else None)
    return (connectivity, *weights)


def search_layout(passable: np.ndarray, enter_cost: np.ndarray, height: int, width: int, connectivity: int,
                  n_slots: int) -> tuple:
    """A padded map's arguments of :func:`~vikpath.search.astar.search_query`
    before the start and goal cells (the move tables of its width and
    connectivity): what :meth:`Planner.__init__` lays out once and
    :func:`vikpath.plan` per call, for :func:`answer_query`."""
    offsets, move_rows, move_cols, corner_b = move_tables(connectivity, width + 2)
    return (passable, enter_cost, height, width, offsets, move_rows, move_cols, corner_b, STEP_LENGTHS[connectivity],
            TURN_ANGLE, TURN_BOUND[connectivity], n_slots)


def answer_query(search_map: tuple, start_cell: int, goal_cell: int, search_settings: tuple, n_states: int,
            ws: SearchWorkspace, metrics: tuple | None, prob_map_ms: float, settings: dict) -> PlanResult:
    """The one place a query runs the compiled search, for :meth:`Planner.plan`
    and :func:`plan`: ``search_map`` and ``search_settings`` as
    :meth:`Planner.__init__` lays them out (the arguments of
    :func:`~vikpath.search.astar.search_query` before and after the two
    cells), ``n_states`` the states the workspace must hold; ``metrics``:
    None for none, or ``(column_sq, columns_ready, border_obstacle,
    prob_map, zero_cost)`` for :func:`~vikpath.search.query.plan_query`."""
    generation = ws.begin(n_states)
    if metrics is None:
        expanded, cost, path, latency_ns, length, ws.generation = search_query(
            *search_map, start_cell, goal_cell, *search_settings, ws.g, ws.parent_move, ws.stamp,
            generation, ws.heap_items, ws.heap_keys, ws.heap_position)
        return query_result(expanded, cost, path, latency_ns, length, None, 0, math.inf, False,
                             prob_map_ms, settings)
    expanded, cost, path, latency_ns, length, values, reference_expanded, shortest, ws.generation = plan_query(
        *search_map, start_cell, goal_cell, *search_settings, *metrics, ws.g, ws.parent_move, ws.stamp,
        generation, ws.heap_items, ws.heap_keys, ws.heap_position)
    return query_result(expanded, cost, path, latency_ns, length, values, reference_expanded, shortest,
                         True, prob_map_ms, settings)


def _numbered(chunks: Iterator[list[PlanResult]]) -> Iterator[tuple[int, list[PlanResult]]]:
    """Each chunk of results with the index of its first query."""
    first = 0
    for chunk in chunks:
        yield first, chunk
        first += len(chunk)
