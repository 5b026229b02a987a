"""What ``vikpath plan`` does with file names: load the map and P, plan, render.

With ``world`` (a ROS map only), start and goal are metres in the map frame;
they are turned into cells here, and the report gives the path in metres too.
:func:`load_plan_map` and :func:`make_planner` are the once-per-map half,
which :mod:`vikpath.commands.plan_stream` does once for a whole stream of queries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..core.defaults import GEOMETRIC, TARGET
from ..core.errors import InputError
from ..core.numbers import is_integer, parse_pair
from ..costs.costmaps import BORDERS
from ..io.maps import HDF5_SUFFIXES, MapSpec, is_ros_map, load_map, read_array, read_ros, read_visible
from ..io.rosmap import UNKNOWN_POLICIES, MapGeometry, RosMap, cell_to_world, world_to_cell
from ..planning.planner import MIN_CLEARANCE, Planner, check_planner_options, clearance_limit, robot_radius_limit
from ..planning.result import PlanResult
from ..planning.smoothing import Waypoints, smooth_path

#: path_world is rounded to this many decimals of a metre: 1 nm, far below any
#: map's resolution, and it keeps float noise like 1.0250000000000001 out of the JSON.
WORLD_DECIMALS = 9


@dataclass(frozen=True)
class PlanReport:
    """What ``vikpath plan`` prints: the planner's result and the map it was
    planned on (:class:`PlanMap`: with ``--world`` the geometry that puts
    its cells in metres; a ROS map's resolution and unknown cells; the robot
    radius as given) and, with ``--smooth``, its waypoints."""

    result: PlanResult
    plan_map: PlanMap
    waypoints: Waypoints | None = None
    smooth: bool = False  # --smooth: the waypoint keys are there, null when no path was found
    cells: tuple | None = None  # ((sx, sy), (gx, gy)): the start and goal cells planned between

    @classmethod
    def of(cls, result: PlanResult, plan_map: PlanMap, planner: Planner | None = None, *,
           smooth: bool = False, cells: tuple | None = None) -> PlanReport:
        """The report of ``result``, with its smoothed waypoints when asked
        and a path was found (:mod:`vikpath.planning.smoothing`, on ``planner``'s
        border and obstacle distance, made once for every query)."""
        waypoints = None
        if smooth and result.found:
            # on the planner's map: a partly observed map's observed and inferred obstacles (with a
            # walled border the smoothing measures on the map inside its wall: its own distance)
            distance = planner.distance if planner.border == "free" else None
            waypoints = smooth_path(result.path, planner.occupancy, robot_radius=plan_map.robot_radius_cells or 0.0,
                                    border=planner.border, distance=distance)
        return cls(result, plan_map, waypoints, smooth, cells)

    @property
    def geometry(self) -> MapGeometry | None:
        return self.plan_map.geometry

    @property
    def unknown(self) -> str | None:  # how a ROS map's unknown cells were read
        return self.plan_map.unknown

    @property
    def path_world(self) -> np.ndarray | None:
        """The path as (N, 2) ``[x, y]`` metres of cell centres, or ``None``."""
        if self.geometry is None or self.result.path is None:
            return None
        x, y = cell_to_world(self.geometry, self.result.path[:, 0], self.result.path[:, 1])
        return np.round(np.stack([x, y], axis=1), WORLD_DECIMALS)

    @property
    def found(self) -> bool:
        """Whether a path was found."""
        return self.result.found

    @property
    def waypoints_world(self) -> np.ndarray | None:
        """The waypoints as (K, 3) ``[x, y, yaw]``: metres and radians in the map frame."""
        if self.geometry is None or self.waypoints is None:
            return None
        points = self.waypoints.points
        x, y = cell_to_world(self.geometry, points[:, 0], points[:, 1])
        return np.round(np.stack([x, y, self.waypoints.headings()], axis=1), WORLD_DECIMALS)

    def to_dict(self) -> dict:
        """The planner's JSON, plus ``path_world`` with ``--world``,
        ``settings.unknown`` for a ROS map, the robot radius as given, and the
        waypoints with ``--smooth``."""
        answer = self.result.to_dict()
        if self.unknown is not None:
            answer["settings"] = {**answer["settings"], "unknown": self.unknown}
        plan_map = self.plan_map
        if plan_map.prob_source is not None:
            answer["settings"] = {**answer["settings"], "prob_map": dict(plan_map.prob_source)}
        if plan_map.visible_source is not None:
            answer["settings"] = {**answer["settings"], "visible": plan_map.visible_source}
        if plan_map.reach is not None:
            answer["settings"] = {**answer["settings"], "clearance": plan_map.reach,
                                  "clearance_unit": plan_map.distance_unit,
                                  "clearance_cells": plan_map.cells(plan_map.reach)}
        if plan_map.robot_radius is not None:
            answer["settings"] = {**answer["settings"], "robot_radius": plan_map.robot_radius,
                                  "robot_radius_unit": plan_map.distance_unit,
                                  "robot_radius_cells": plan_map.robot_radius_cells}
        resolution = plan_map.resolution
        metrics = dict(answer.get("metrics", {}))
        if self.smooth:
            answer["settings"] = {**answer["settings"], "smooth": True}
            answer["waypoints"] = None
        if self.waypoints is not None:
            answer["waypoints"] = self.waypoints.points.tolist()
            metrics.update(smoothed_length=self.waypoints.length, smoothed_min_clearance=self.waypoints.min_clearance,
                           smoothed_turns=self.waypoints.turns)
        if resolution is not None:
            for name in ("min_clearance", "smoothed_min_clearance", "smoothed_length"):
                if metrics.get(name) is not None:
                    metrics[f"{name}_m"] = round(metrics[name] * resolution, WORLD_DECIMALS)
        if metrics:
            answer["metrics"] = metrics
        if self.geometry is not None:
            world = self.path_world
            answer["path_world"] = None if world is None else world.tolist()
            if self.smooth:
                answer["waypoints_world"] = None if self.waypoints is None else self.waypoints_world.tolist()
        return answer

    def csv_header(self) -> str:
        """The csv header of :meth:`path_lines`."""
        return "x,y,yaw" if self.waypoints is not None and self.geometry is not None else "x,y"

    def path_lines(self) -> list[str]:
        """The path one ``x,y`` a line: cells, or metres with ``--world``;
        with ``--smooth`` the waypoints (``x,y,yaw`` with ``--world``)."""
        if self.result.path is None:
            return []
        if self.waypoints is not None:
            if self.geometry is None:
                return [f"{x!r},{y!r}" for x, y in self.waypoints.points.tolist()]
            return [f"{x!r},{y!r},{yaw!r}" for x, y, yaw in self.waypoints_world.tolist()]
        if self.geometry is None:
            return [f"{x},{y}" for x, y in self.result.path.tolist()]
        return [f"{x!r},{y!r}" for x, y in self.path_world.tolist()]


def parse_metres(name: str, text: str) -> tuple[float, float]:
    """``"1.0,2.5"`` -> ``(1.0, 2.5)`` metres, by the strict number parser
    every option and query line uses (:func:`vikpath.core.numbers.parse_pair`:
    no ``1_0``, no full-width digits); anything else is an :class:`InputError`.

    >>> parse_metres("--goal", "0.7,0.25")
    (0.7, 0.25)
    >>> parse_metres("--goal", "0_7,0.25")
    Traceback (most recent call last):
    ...
    vikpath.core.errors.InputError: bad --goal '0_7,0.25': expected X,Y in metres (map frame), e.g. 1.0,2.5
    """
    return parse_pair(text, name, integers=False, example="1.0,2.5", unit="in metres (map frame)")


def load_prob_map(cost_spec: str, map_spec: MapSpec) -> tuple[np.ndarray, dict]:
    """P from a P store ``FILE.h5[:SPLIT/INDEX]`` or a ``.npy``/``.npz`` array
    (``FILE.npy:INDEX`` for one field of a stack), and what the answer
    records of it: ``{"file": ...}`` naming the field read, and for a P store
    the model that made it and the store's own attributes the plan checks
    (``unknown``, ``visible_source``).

    A store spec with no index takes the map's own split and index when the
    map came from a map store too (``vikpath probmap STORE.h5`` keeps them).
    """
    spec = MapSpec.parse(cost_spec)
    suffix = Path(spec.path).suffix.lower()
    if not Path(spec.path).is_file():
        raise InputError(f"--cost: no such file: {spec.path} (or use --cost model, geometric or target)")
    if suffix in HDF5_SUFFIXES:
        from ..io.store import read_prob_map

        split, index = spec.split, spec.index
        if index is None:
            # a map from a map store: the P field of the same split and index
            # (what `vikpath probmap STORE.h5` wrote); another map takes a
            # store of one field (what `vikpath probmap MAP` wrote), or must say
            if map_spec.index is not None and map_spec.path.lower().endswith(HDF5_SUFFIXES):
                split, index = map_spec.split, map_spec.index
            else:
                from ..io.store import PROB_FORMAT, open_store

                with open_store(spec.path, (PROB_FORMAT,)) as store:  # P's shape checked before it is counted
                    fields = [(name, store.dataset(name, "P").shape[0] if "P" in store.names(name) else 0)
                              for name in store.splits()]
                counts = [count for _, count in fields]
                if counts != [1]:
                    raise InputError(f"--cost {cost_spec}: it holds {sum(counts)} P fields, not one; say which, "
                                     f"e.g. {spec.path}:0")
                split, index = fields[0][0], 0
        from ..io.store import read_attributes

        prob_map = read_prob_map(spec.path, split or "test", index)
        attributes = read_attributes(spec.path)
        source = {"file": f"{spec.path}:{split or 'test'}/{index}"}
        if attributes.get("model_sha256"):
            source["model"] = (f"{Path(attributes.get('model_path', 'model')).name} "
                               f"sha256:{attributes['model_sha256'][:12]}")
        for key in ("unknown", "visible_source"):
            if key in attributes:
                source[key] = attributes[key]
        return prob_map, source
    if suffix in (".npy", ".npz"):
        from ..io.store import check_prob_field

        prob_map = check_prob_field(read_array(spec, what="P fields", key="P"), f"--cost {cost_spec}")
        return prob_map, {"file": cost_spec}
    raise InputError(f"--cost {cost_spec!r}: expected 'model', 'geometric', 'target', a P store .h5 or a .npy file")


#: What a start or goal on a ROS map's unknown cell is on, in cells or in metres.
NOT_KNOWN_FREE = "a cell not known to be free (use --unknown free to allow it)"


def _blocked_by(ros_map: RosMap, row: int, col: int) -> str:
    """What a cell ``occupancy`` blocks on a ROS map is: an obstacle, or not known to be free."""
    return "an obstacle" if ros_map.values[row, col] == 100 else NOT_KNOWN_FREE


def _world_cell(name: str, point: tuple[float, float], ros_map: RosMap,
                occupancy: np.ndarray) -> tuple[int, int]:
    """The free cell under ``point`` (metres), or an :class:`InputError` in metres."""
    geometry = ros_map.geometry
    col, row = world_to_cell(geometry, *point)
    x, y = point
    if not geometry.contains(col, row):
        x0, x1, y0, y1 = geometry.extent()
        raise InputError(f"{name} {x:g},{y:g} m is outside the map "
                         f"(x in [{x0:g}, {x1:g}), y in [{y0:g}, {y1:g}) m)")
    if occupancy[row, col]:
        raise InputError(f"{name} {x:g},{y:g} m (cell {col},{row}) is on {_blocked_by(ros_map, row, col)}")
    return col, row


@dataclass(frozen=True)
class PlanMap:
    """The map ``vikpath plan`` plans on: its occupancy and, for a ROS map,
    what metres need (``ros_map``; ``world`` says the queries are in metres)."""

    occupancy: np.ndarray  # the observed map when ``visible`` says some cells are unknown
    ros_map: RosMap | None = None
    unknown: str | None = None
    world: bool = False
    robot_radius: float | None = None  # as given: metres on a ROS map, else cells
    clearance: np.ndarray | None = None  # obstacle distance in cells, with a radius and --world
    reach: float | None = None  # --clearance as given: where P reaches 0, metres on a ROS map, else cells
    visible: np.ndarray | None = None  # 1 = observed (--unknown infer, --visible); None: all observed
    visible_source: str | None = None  # the --visible file, as given
    prob_map: np.ndarray | None = None  # --cost FILE: the P read from it
    prob_source: dict | None = None  # --cost FILE: which field, the model that made it (load_prob_map)

    @property
    def geometry(self) -> MapGeometry | None:
        """The map frame of a ``--world`` job, else ``None``."""
        return self.ros_map.geometry if self.world else None

    @property
    def resolution(self) -> float | None:
        """Metres a cell of a ROS map, else ``None``."""
        return self.ros_map.metadata.resolution if self.ros_map is not None else None

    @property
    def distance_unit(self) -> str:
        """The unit of distances given on the command line: metres on a ROS map, else cells."""
        return "m" if self.ros_map is not None else "cells"

    def cells(self, distance: float | None) -> float | None:
        """A distance given on the command line (metres on a ROS map) in cells."""
        if distance is None:
            return None
        return distance / self.resolution if self.ros_map is not None else distance

    @property
    def robot_radius_cells(self) -> float | None:
        """The robot radius the planner takes, in cells."""
        return self.cells(self.robot_radius)

    @property
    def _nearest(self) -> str:
        """What the robot radius keeps the robot from: on a ROS map whose unknown cells are obstacles, those too."""
        return "obstacle or unknown cell" if self.unknown == "obstacle" else "obstacle"

    def cell(self, name: str, point, planner: Planner | None = None) -> tuple[int, int]:
        """A query point as a cell: ``world`` turns metres into the free cell
        under them (or an :class:`InputError`, in metres, also for a point
        closer to an obstacle than the robot radius); a cell is passed on as
        it is, for the planner to check, except what the planner would word
        in its own terms (:meth:`_check_cell`). Given the ``planner`` (which
        knows the obstacles P infers in unknown space), its refusals are in
        metres too."""
        if not self.world:
            self._check_cell(name, point, planner)
            return point
        col, row = _world_cell(name, point, self.ros_map, self.occupancy)
        x, y = point
        if planner is not None and planner.inferred is not None and planner.inferred[row, col]:
            raise InputError(f"{name} {x:g},{y:g} m (cell {col},{row}) is an unknown cell that P makes an obstacle "
                             f"(P {planner.prob_map[row, col]:.3f})")
        clearance = self.clearance if planner is None or not self.robot_radius else planner.distance
        if clearance is not None and clearance[row, col] < self.robot_radius_cells:
            raise InputError(f"{name} {x:g},{y:g} m is {clearance[row, col] * self.resolution:.3g} m from "
                             f"the nearest {self._nearest}, closer than --robot-radius {self.robot_radius:g} m")
        return col, row

    def top_left_cell(self, at) -> tuple[int, int]:
        """An update's ``at``: a cell, or with ``world`` the cell under a point
        in metres; an :class:`InputError` for one off the map or not whole."""
        x, y = at
        if self.world:
            col, row = world_to_cell(self.ros_map.geometry, float(x), float(y))
            if not self.ros_map.geometry.contains(col, row):
                x0, x1, y0, y1 = self.ros_map.geometry.extent()
                raise InputError(f"update: at {x:g},{y:g} m is outside the map "
                                 f"(x in [{x0:g}, {x1:g}), y in [{y0:g}, {y1:g}) m)")
            return int(col), int(row)
        if not (is_integer(x) and is_integer(y)):
            raise InputError(f"update: at {x},{y} must be a cell: two integers")
        return int(x), int(y)

    def changed_to(self, planner: Planner) -> PlanMap:
        """This map after ``planner.update``: the planner's observed map and
        mask, for the checks of the queries that follow."""
        return replace(self, occupancy=planner.observed_map, visible=planner.visible, clearance=None)

    def _check_cell(self, name: str, point, planner: Planner | None) -> None:
        """The refusals of a cell ``point`` said as for metres: on a ROS map,
        a cell not known to be free (the planner sees an obstacle), and, given
        the ``planner``, a cell closer than ``--robot-radius`` as the radius
        was given (metres on a ROS map). Anything else wrong with the point
        is the planner's to say."""
        try:
            col, row = point
        except (TypeError, ValueError):
            return
        height, width = self.occupancy.shape
        if not (is_integer(col) and is_integer(row) and 0 <= col < width and 0 <= row < height):
            return
        if self.ros_map is not None and self.occupancy[row, col]:
            if self.ros_map.values[row, col] != 100:
                raise InputError(f"{name} ({col}, {row}) is on {NOT_KNOWN_FREE}")
            return
        if planner is None or not self.robot_radius or planner.occupancy[row, col]:
            return
        distance = planner.distance[row, col]
        if distance < self.robot_radius_cells:
            away = (f"{distance * self.resolution:.3g} m ({distance:.3g} cells)" if self.ros_map is not None
                    else f"{distance:.3g} cells")
            raise InputError(f"{name} ({col}, {row}) is {away} from the nearest {self._nearest}, closer than "
                             f"--robot-radius {self.robot_radius:g} {self.distance_unit}")


def check_options(*, cost: str, model: Path | None, unknown: str | None, border: str = "free") -> None:
    """Option errors found before any file is read."""
    if border not in BORDERS:
        raise InputError(f"bad --border {border!r}: expected free or obstacle")
    if model is not None and cost != "model":
        raise InputError(f"--model needs --cost model (got --cost {cost})")
    if unknown is not None and unknown not in UNKNOWN_POLICIES:
        raise InputError(f"bad --unknown {unknown!r}: expected obstacle, free or infer")


def load_plan_map(map_spec: str, *, invert: bool = False, threshold: int = 128,
                  unknown: str | None = None, world: bool = False,
                  robot_radius: float | None = None, reach: float | None = None,
                  visible: str | None = None, cost: str | None = None) -> PlanMap:
    """Read ``map_spec`` as ``vikpath plan`` does (``unknown`` and ``world``:
    ROS maps only; ``world`` also needs a map with origin yaw 0;
    ``robot_radius``: metres on a ROS map, cells on any other). A partly
    observed map: ``unknown="infer"`` on a ROS map, ``visible`` (a mask
    file, :func:`vikpath.io.maps.read_visible`) on any other. ``cost``: a P
    file (``--cost FILE``) is read too and checked against the map as read
    here (its size, and for a P store how it read the unknown cells)."""
    plan_map = _read_plan_map(map_spec, invert=invert, threshold=threshold, unknown=unknown, world=world,
                              robot_radius=robot_radius, reach=reach, visible=visible)
    if cost is None or cost in ("model", GEOMETRIC, TARGET):
        return plan_map
    prob_map, source = load_prob_map(cost, MapSpec.parse(map_spec))
    if prob_map.shape != plan_map.occupancy.shape:
        (h, w), (mh, mw) = prob_map.shape[-2:], plan_map.occupancy.shape
        raise InputError(f"--cost {cost}: its P field is {w}x{h}, the map is {mw}x{mh} "
                         "(a P computed for another map?)")
    _check_unknown_agrees(cost, source, plan_map)
    return replace(plan_map, prob_map=prob_map, prob_source=source)


def _check_unknown_agrees(cost: str, source: dict, plan_map: PlanMap) -> None:
    """An :class:`InputError` when the P store was made reading the unknown
    cells otherwise than this plan does: P of a map whose unknown cells were
    obstacles (or free) says nothing of what they hide, and a P inferred
    with the mask belongs to a plan that knows the mask."""
    made_with_mask = "visible_source" in source
    plans_with_mask = plan_map.visible is not None
    if plan_map.unknown is not None and "unknown" in source and source["unknown"] != plan_map.unknown:
        raise InputError(f"--cost {cost}: its P was made with --unknown {source['unknown']}, this plan reads "
                         f"the map with --unknown {plan_map.unknown}: make P with the same setting")
    if plans_with_mask and not made_with_mask:
        how = "--unknown infer" if plan_map.unknown == "infer" else f"--visible {plan_map.visible_source}"
        raise InputError(f"--cost {cost}: its P was made without the unknown cells ({how} here): the P "
                         f"of a partly observed map must be made told which they are (vikpath probmap MAP {how})")
    if made_with_mask and not plans_with_mask:
        raise InputError(f"--cost {cost}: its P was made for a partly observed map ({source['visible_source']}): "
                         f"plan with the same {source['visible_source'].split()[0]}")


def _read_plan_map(map_spec: str, *, invert: bool, threshold: int, unknown: str | None, world: bool,
                   robot_radius: float | None, reach: float | None, visible: str | None) -> PlanMap:
    """:func:`load_plan_map` without the P file."""
    if robot_radius is not None and not (math.isfinite(robot_radius) and robot_radius >= 0):
        raise InputError(f"bad --robot-radius {robot_radius!r}: expected a distance >= 0")
    if reach is not None and not (math.isfinite(reach) and reach > 0):
        raise InputError(f"bad --clearance {reach!r}: expected a distance > 0")
    if is_ros_map(map_spec):
        ros_map = read_ros(map_spec, invert=invert, threshold=threshold)
        unknown = unknown or "obstacle"
        if world:
            world_to_cell(ros_map.geometry, 0.0, 0.0)  # refuses a turned map at once
        if visible is not None:
            raise InputError(f"{map_spec}: a ROS map says which cells are unknown itself: use --unknown infer, "
                             "not --visible")
        occupancy = ros_map.occupancy(unknown)
        clearance = None
        if world and robot_radius:
            from ..costs.costmaps import obstacle_distance

            clearance = obstacle_distance(occupancy)
        observed = ros_map.observed() if unknown == "infer" else None
        plan_map = PlanMap(occupancy, ros_map, unknown, world, robot_radius, clearance, reach, observed)
        return _checked_distances(plan_map)
    # both options describe a ROS map; elsewhere they would be silently ignored
    if world:
        raise InputError(f"--world needs a ROS map (MAP.yaml): {map_spec} has no map frame")
    if unknown is not None:
        raise InputError(f"--unknown applies to ROS maps (MAP.yaml) only, not {map_spec}"
                         + (" (for another map, --visible MASK says which cells are unknown)"
                            if unknown == "infer" else ""))
    occupancy = load_map(map_spec, invert=invert, threshold=threshold)
    mask = None if visible is None else read_visible(visible, occupancy.shape)
    if mask is not None:
        occupancy = occupancy * mask  # the observed map: what the map says of an unknown cell is not read
    return _checked_distances(PlanMap(occupancy, robot_radius=robot_radius, reach=reach, visible=mask,
                                      visible_source=visible))


def _checked_distances(plan_map: PlanMap) -> PlanMap:
    """``plan_map``, or an :class:`InputError` for a ``--clearance`` or
    ``--robot-radius`` outside what the :class:`Planner` takes on this map,
    said in the unit it was given (metres on a ROS map, else cells)."""
    shape, unit = plan_map.occupancy.shape, plan_map.distance_unit
    size = f"{shape[1]}x{shape[0]}"
    scale = plan_map.resolution if plan_map.ros_map is not None else 1.0
    cells = plan_map.cells(plan_map.reach)
    if cells is not None and cells < MIN_CLEARANCE:
        raise InputError(f"--clearance {plan_map.reach:g} {unit} is less than one cell")
    if cells is not None and cells > clearance_limit(shape):
        raise InputError(f"--clearance {plan_map.reach:g} {unit} is more than the {size} map's longer side "
                         f"({clearance_limit(shape) * scale:g} {unit})")
    cells = plan_map.robot_radius_cells
    if cells is not None and cells > robot_radius_limit(shape):
        raise InputError(f"--robot-radius {plan_map.robot_radius:g} {unit} is more than the {size} map's width "
                         f"+ height ({robot_radius_limit(shape) * scale:g} {unit})")
    return plan_map


def make_planner(plan_map: PlanMap, map_spec: str, *, cost: str = "model", model: Path | None = None,
                 w_h: float, w_o: float, w_s: float, connectivity: int, border: str = "free",
                 max_memory: int | None = None, live: bool = False) -> Planner:
    """The :class:`Planner` for ``plan_map`` with P from ``cost`` (see :func:`plan_on_map`;
    ``live`` as for the Planner)."""
    from .startup import announce_first_compile, announce_large_prob_map

    if cost == "model":
        prob_map = None
    elif cost in (GEOMETRIC, TARGET):
        prob_map = cost
    elif plan_map.prob_map is not None:  # read with the map (load_plan_map with cost=)
        prob_map = plan_map.prob_map
    else:  # a caller's mistake, not the user's
        raise ValueError(f"make_planner: the P file {cost!r} is read with the map (load_plan_map(..., cost=...))")
    # every refusal before the notices, so that a bad option is one line
    check_planner_options(plan_map.occupancy.shape, prob_map=prob_map, w_h=w_h, w_o=w_o, w_s=w_s,
                          connectivity=connectivity, max_memory=max_memory, live=live,
                          masked=plan_map.visible is not None and not plan_map.visible.all(),
                          clearance=plan_map.cells(plan_map.reach), border=border)
    announce_first_compile(model=cost == "model")
    if cost == "model":
        announce_large_prob_map(*plan_map.occupancy.shape, alternative="; --cost geometric needs no model")
    return Planner(plan_map.occupancy, prob_map=prob_map, model=model, w_h=w_h, w_o=w_o, w_s=w_s,
                   connectivity=connectivity, border=border, max_memory=max_memory,
                   robot_radius=plan_map.robot_radius_cells, clearance=plan_map.cells(plan_map.reach),
                   visible=plan_map.visible, live=live)


def answer_on_map(plan_map: PlanMap, planner: Planner, start, goal, *, smooth: bool = False,
                 names: tuple[str, str] = ("start", "goal")) -> PlanReport:
    """One query on a map made ready (:func:`load_plan_map`, :func:`make_planner`):
    ``start`` and ``goal`` as given (metres with ``--world``) turned into
    cells (refusals naming them as ``names`` say), planned, and reported
    (with waypoints when ``smooth``)."""
    start = plan_map.cell(names[0], start, planner)
    goal = plan_map.cell(names[1], goal, planner)
    return PlanReport.of(planner.plan(start, goal), plan_map, planner, smooth=smooth, cells=(start, goal))


def plan_on_map(map_spec: str, start, goal, *, cost: str = "model", model: Path | None = None,
                w_h: float, w_o: float, w_s: float, connectivity: int,
                render: Path | None = None, invert: bool = False, threshold: int = 128,
                unknown: str | None = None, world: bool = False, border: str = "free",
                max_memory: int | None = None, robot_radius: float | None = None,
                smooth: bool = False, clearance: float | None = None,
                visible: str | None = None) -> PlanReport:
    """Load ``map_spec``, plan from ``start`` to ``goal``, optionally render.

    ``cost``: ``model`` (P from ``model``, or the bundled model), ``geometric``,
    or a P file (see :func:`load_prob_map`). ``unknown`` (ROS maps only):
    ``obstacle`` (the default) or ``free``. ``world`` (ROS maps only):
    ``start`` and ``goal`` are ``(x, y)`` metres in the map frame.
    ``border``: what lies outside the map, ``free`` or ``obstacle``
    (:class:`~vikpath.planning.planner.Planner`). ``max_memory``: bytes the search
    may take (default: what is available). ``robot_radius``: cells whose
    centre is closer than this to an obstacle (or, on a ROS map, a cell
    ``unknown`` makes one) are not entered; metres on a ROS map, else cells.
    ``smooth``: add the path's waypoints (:mod:`vikpath.planning.smoothing`).
    ``clearance``: where P reaches 0 (metres on a ROS map, else cells).
    ``visible``: a mask file of the cells observed (not for ROS maps, whose
    unknown cells ``unknown="infer"`` hands to the model). ``render``: a
    ``.png`` or ``.jpg``/``.jpeg`` file to draw the plan in
    (:func:`vikpath.io.render.render_plan`; its folders are made).
    """
    check_options(cost=cost, model=model, unknown=unknown, border=border)
    if render is not None:
        from ..io.render import render_format

        render_format(render)  # a name it cannot write is refused before any work
    plan_map = load_plan_map(map_spec, invert=invert, threshold=threshold, unknown=unknown, world=world,
                             robot_radius=robot_radius, reach=clearance, visible=visible, cost=cost)
    # metres are checked before P is made, so that a bad point fails at once, and
    # again on the planner, which knows what P makes of unknown cells
    plan_map.cell("--start", start)
    plan_map.cell("--goal", goal)
    planner = make_planner(plan_map, map_spec, cost=cost, model=model, w_h=w_h, w_o=w_o, w_s=w_s,
                           connectivity=connectivity, border=border, max_memory=max_memory)
    report = answer_on_map(plan_map, planner, start, goal, smooth=smooth, names=("--start", "--goal"))
    if render is not None:
        from ..io.render import render_plan, save_render

        waypoints = None if report.waypoints is None else report.waypoints.points
        save_render(render_plan(planner.occupancy, planner.prob_map, report.result.path, *report.cells,
                                waypoints=waypoints, visible=plan_map.visible, inferred=planner.inferred,
                                resolution=plan_map.resolution), render)
    return report
