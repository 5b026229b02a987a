"""Every planner ``vikpath eval`` can run, by name, with its parameters.

A planner is configured once (:func:`make_planner`: name plus parameter
overrides), prepared once per map (:meth:`Baseline.prepare`, untimed: grids,
cost maps, inflation) and then answers queries through the returned
function, which is the only thing the evaluation times. All planners search
the 4-connected grid with unit steps, as VikPath does (paper Section 4.2),
unless a parameter says otherwise.

Names (see docs/baselines.md for sources and reconstructions):

============================  ==================================================
``astar``                     standard A*, Manhattan heuristic: the reference
``wastar``                    weighted A*, ``f = g + w·h`` (w = 4 by default)
``jps-safe``                  JPS with safety inflation (reconstruction)
``sail``                      SAIL-SL: greedy search on a learned cost-to-go (trained weights)
``bbastar``                   BB-A*: A* on a CNN's cost map (trained weights, supervised)
``fdw-astar``                 goal-facing, dynamically weighted A* (reconstruction)
``apf-astar``                 A* with a repulsive-potential step cost (reconstruction)
``vikpath``                   the paper's planner on the learned P
``vikpath-target``            the same on R(I), the target the learned P imitates (reference)
``vikpath-no-proximity``      Table 3: w_o = 0
``vikpath-no-smoothing``      Table 3: w_s = 0
``improved-astar``            Table 3: obstacle proximity from the geometric P, no turning term
============================  ==================================================
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.defaults import DEFAULT_W_H, DEFAULT_W_O, DEFAULT_W_S, GEOMETRIC, MAX_WEIGHT, TARGET, check_connectivity
from ..core.errors import InputError
from ..core.numbers import check_int, check_real, parse_int, parse_real
from ..costs.costmaps import geometric_prob_map, obstacle_distance
from ..planning.planner import Planner
from ..search.astar import search
from ..search.grid import prepare_grid
from .apf import repulsive_potential
from .bundled import BBASTAR_WEIGHTS, SAIL_WEIGHTS, weights_path
from .fdw import dynamic_weighted_search
from .jps import jump_point_search, padded_distance
from .names import PLANNER_NAMES


class MapContext:
    """What planners may use about one map. ``learned_p`` is ``None`` when
    the evaluation has no learned P.

    ``occupancy``: (H, W) uint8, 1 = obstacle; ``border``: what lies outside
    the map. On a partly observed map (``vikpath eval --hide``) ``visible``
    is 1 where a cell was observed, ``occupancy`` the observed map (unknown
    cells free), ``learned_p`` the model's P told which cells are unknown
    and ``blind_p`` its P of the observed map, not told. ``distance`` (the
    Euclidean distance to the nearest obstacle, with ``border``) and
    ``geometric_p`` are made on first use unless given: a drive's replans
    make a context at each one, and most planners need neither."""

    def __init__(self, occupancy: np.ndarray, distance: np.ndarray | None = None,
                 learned_p: np.ndarray | None = None, border: str = "free", *,
                 visible: np.ndarray | None = None, blind_p: np.ndarray | None = None) -> None:
        self.occupancy = occupancy
        self._distance = distance
        self.learned_p = learned_p
        self.border = border
        self.visible = visible
        self.blind_p = blind_p
        self._geometric_p: np.ndarray | None = None

    @property
    def distance(self) -> np.ndarray:
        if self._distance is None:
            self._distance = obstacle_distance(self.occupancy, border=self.border)
        return self._distance

    @property
    def geometric_p(self) -> np.ndarray:
        if self._geometric_p is None:
            self._geometric_p = geometric_prob_map(self.occupancy, distance=self.distance)
        return self._geometric_p


@dataclass(frozen=True)
class Attempt:
    """One query's answer. ``expanded``: states (for JPS, jump points) taken
    off the open list; ``scanned``: cells stepped over by jumps (JPS only,
    else 0); ``fell_back``: the planner's fallback was used (JPS without
    inflation, FDW without pruning). ``model_ms``: per-query network time
    inside the call, which the evaluation keeps out of the search latency."""

    found: bool
    path: np.ndarray | None
    expanded: int
    scanned: int = 0
    fell_back: bool = False
    model_ms: float = 0.0  # time spent in a per-query network (BB-A*), not searching


QueryFunction = Callable[[tuple[int, int], tuple[int, int]], Attempt]


class Baseline:
    """A named planner with parameters. Subclasses set ``defaults`` and
    implement :meth:`prepare`."""

    name: str = ""
    defaults: dict = {}
    needs_learned_p: bool = False  # True: cannot run without a learned P
    description: str = ""

    def __init__(self, **overrides) -> None:
        unknown = sorted(set(overrides) - set(self.defaults))
        if unknown:
            raise InputError(f"planner {self.name!r} has no parameter {unknown[0]!r} "
                             f"(it has: {', '.join(self.defaults) or 'none'})")
        params = dict(self.defaults)
        for key, value in overrides.items():
            params[key] = _coerce(self.name, key, value, self.defaults[key])
        self.params = params

    def unavailable_reason(self) -> str | None:
        """Why this planner cannot run here (e.g. no trained weights), or None."""
        return None

    def prepare(self, context: MapContext) -> QueryFunction:
        raise NotImplementedError

    def follow(self, context: MapContext) -> Follower:
        """What a drive (``eval --sensor``) plans with as the map it knows
        changes: by default the planner prepared again on each change."""
        return Follower(self, context)


class Follower:
    """A planner following a changing map: ``query(start, goal)`` on the map
    as known, and ``update(context, changed)`` when it is known better
    (``changed``: the rectangle ``(y0, y1, x0, x1)`` of cells newly observed)."""

    def __init__(self, baseline: Baseline, context: MapContext) -> None:
        self._baseline = baseline
        self.query = baseline.prepare(context)

    def update(self, context: MapContext, changed) -> None:
        self.query = self._baseline.prepare(context)


def _coerce(planner: str, key: str, value, default):
    """An override as the default's type, or :class:`InputError`."""
    if isinstance(default, str):
        return str(value)
    what = f"{planner}.{key}"
    if isinstance(value, str):  # from --set on the command line
        if isinstance(default, int):
            return parse_int(value, what, low=0)
        return parse_real(value, what, low=0.0, high=MAX_WEIGHT)
    if isinstance(default, int):
        return check_int(value, what, low=0)
    return check_real(value, what, low=0.0, high=MAX_WEIGHT)


def _cell_search(grid, w_h: float, w_s: float) -> QueryFunction:
    def query(start, goal):
        outcome = search(grid, start, goal, w_h=w_h, w_s=w_s)
        return Attempt(outcome.found, outcome.path, outcome.expanded)
    return query


class AStar(Baseline):
    name = "astar"
    defaults = {}
    description = "standard A*, 4-connected, unit steps, Manhattan heuristic"

    def prepare(self, context):
        return _cell_search(prepare_grid(context.occupancy), 1.0, 0.0)


class WeightedAStar(Baseline):
    name = "wastar"
    defaults = {"w": 4.0}
    description = "weighted A*, f = g + w*h (Neural A*'s weighted baseline is w = 4)"

    def prepare(self, context):
        return _cell_search(prepare_grid(context.occupancy), self.params["w"], 0.0)


class ApfAStar(Baseline):
    name = "apf-astar"
    defaults = {"d0": 3.0, "eta": 4.0}
    description = "A*, step cost 1 + U_rep(d) (repulsive potential), Manhattan heuristic"

    def __init__(self, **overrides) -> None:
        super().__init__(**overrides)
        if not self.params["d0"] > 0:
            raise InputError(f"apf-astar.d0 (the influence distance) must be > 0, got {self.params['d0']!r}")

    def prepare(self, context):
        potential = repulsive_potential(context.distance, influence_distance=self.params["d0"],
                                        gain=self.params["eta"])
        return _cell_search(prepare_grid(context.occupancy, potential), 1.0, 0.0)


class JpsSafe(Baseline):
    name = "jps-safe"
    defaults = {"r": 1.0, "r_s": 2.0, "k_s": 1.0}
    description = ("JPS (4-connected) on the map with free cells at d <= r blocked "
                   "(start/goal kept; r = 0 when that disconnects them), "
                   "priority g + h + k_s*max(0, r_s - d)")

    def prepare(self, context):
        plain = prepare_grid(context.occupancy)
        inflated_occupancy = context.occupancy | ((context.distance <= self.params["r"])
                                                  & (context.occupancy == 0))
        inflated = prepare_grid(inflated_occupancy.astype(np.uint8))
        distance = padded_distance(plain, context.distance)
        passable = inflated.passable
        r_s, k_s = self.params["r_s"], self.params["k_s"]

        def query(start, goal):
            cells = (inflated.cell(start), inflated.cell(goal))
            saved = passable[list(cells)].copy()
            passable[list(cells)] = 1  # start and goal stay usable inside the inflation
            try:
                outcome = jump_point_search(inflated, distance, start, goal,
                                            safety_radius=r_s, safety_weight=k_s)
            finally:
                passable[list(cells)] = saved
            if outcome.found:
                return Attempt(True, outcome.path, outcome.expanded, outcome.scanned)
            retry = jump_point_search(plain, distance, start, goal,
                                      safety_radius=r_s, safety_weight=k_s)
            return Attempt(retry.found, retry.path, outcome.expanded + retry.expanded,
                           outcome.scanned + retry.scanned, fell_back=True)

        return query


class FdwAStar(Baseline):
    name = "fdw-astar"
    defaults = {"epsilon": 1.0, "connectivity": 4}
    description = ("A* over goal-facing moves only (all moves at a dead end), "
                   "f = g + (1 + epsilon*h/h_start)*h")

    def prepare(self, context):
        check_connectivity(self.params["connectivity"], "fdw-astar.connectivity")
        grid = prepare_grid(context.occupancy, connectivity=self.params["connectivity"])
        epsilon = self.params["epsilon"]

        def query(start, goal):
            outcome = dynamic_weighted_search(grid, start, goal, epsilon=epsilon)
            return Attempt(outcome.found, outcome.path, outcome.expanded,
                           fell_back=outcome.fell_back)

        return query


class VikPath(Baseline):
    """The paper's planner (Section 3.3) with P from ``p``: "learned",
    "geometric" or "target" (R(I), the P the model is trained to imitate),
    or "blind": on a partly observed map, the learned P of the observed map
    with the model not told which cells are unknown (elsewhere the learned
    P). On a partly observed map the learned P (at ``w_o`` > 0) makes the
    unknown cells it is sure of obstacles, as ``vikpath plan`` does
    (:mod:`vikpath.costs.observed`), with its last resort.
    ``robot_radius`` (cells, default 0): cells closer than that to an
    obstacle are not entered, as ``vikpath plan --robot-radius`` does; a
    task whose start or goal lies among them counts as not found."""

    name = "vikpath"
    defaults = {"w_h": DEFAULT_W_H, "w_o": DEFAULT_W_O, "w_s": DEFAULT_W_S, "p": "learned", "robot_radius": 0.0}
    needs_learned_p = True
    description = "VikPath: step 1 + w_o*P + w_s*turn angle, f = g + w_h*h, learned P"

    def __init__(self, **overrides) -> None:
        super().__init__(**overrides)
        if self.params["p"] not in ("learned", "geometric", "target", "blind"):
            raise InputError(f"{self.name}.p must be 'learned', 'geometric', 'target' or 'blind', "
                             f"got {self.params['p']!r}")
        self.needs_learned_p = self.params["p"] in ("learned", "blind") and self.params["w_o"] > 0

    def prepare(self, context):
        """The shipped :class:`~vikpath.planning.planner.Planner`, with the
        options a user passes: the P named by ``p`` (the learned P the
        evaluation made for the map in one batch, given as an array; the
        geometric P or R(I) by name, as ``vikpath plan --cost`` makes them),
        the visibility mask of a partly observed map (the learned P infers
        the unknown cells it is sure of as obstacles and has its last
        resort; "blind" is not told the mask), the robot radius, the border.
        A task the Planner refuses (its start or goal too close to an
        obstacle for the robot, or on an unknown cell P makes an obstacle)
        counts as not found."""
        return _planner_query(self._planner(context))

    def follow(self, context: MapContext) -> Follower:
        """The same Planner through the drive, following each change with
        :meth:`Planner.update <vikpath.planning.planner.Planner.update>`
        (exact: the paths are a new Planner's)."""
        return _VikPathFollower(self, context)

    def _prob_source(self, context: MapContext):
        """``(prob_map, visible)`` for the Planner: the P ``p`` names and the mask it is told."""
        p, w_o = self.params["p"], self.params["w_o"]
        visible = context.visible
        if p in ("geometric", "target"):
            prob_map = GEOMETRIC if p == "geometric" else TARGET
        elif w_o == 0:
            prob_map = np.zeros(context.occupancy.shape)  # P is unused at w_o = 0: no model needed
        elif p == "blind" and context.blind_p is not None:
            prob_map, visible = context.blind_p, None  # the model's P of the observed map, not told
        elif context.learned_p is not None:
            prob_map = context.learned_p
        else:
            raise InputError(f"planner {self.name!r} needs a learned P (--probmap or --model)")
        return prob_map, visible

    def _planner(self, context: MapContext) -> Planner:
        prob_map, visible = self._prob_source(context)
        return Planner(context.occupancy, prob_map=prob_map, w_h=self.params["w_h"], w_o=self.params["w_o"],
                       w_s=self.params["w_s"], border=context.border,
                       robot_radius=self.params["robot_radius"] or None, visible=visible)


def _planner_query(planner: Planner) -> QueryFunction:
    """The evaluation's query function of a Planner: a refused endpoint is not found."""
    def query(start, goal):
        try:
            result = planner.plan(start, goal, with_metrics=False)
        except InputError:  # an endpoint the robot or P rules out
            return Attempt(False, None, 0)
        return Attempt(result.found, result.path, result.expanded)
    return query


class _VikPathFollower(Follower):
    """VikPath's drive: with the geometric P or R(I), one Planner updated
    where the robot saw new cells (they refresh there); with a learned P,
    which the drive makes afresh for the new mask, a new Planner on it."""

    def __init__(self, baseline: VikPath, context: MapContext) -> None:
        self._baseline = baseline
        self._planner = baseline._planner(context)
        self.query = _planner_query(self._planner)

    def update(self, context: MapContext, changed) -> None:
        prob_map, visible = self._baseline._prob_source(context)
        if isinstance(prob_map, str):  # made by the Planner from the map: the changed cells only
            if changed is None:
                return
            y0, y1, x0, x1 = changed
            self._planner.update(context.occupancy[y0:y1, x0:x1], at=(x0, y0),
                                 visible=None if visible is None else visible[y0:y1, x0:x1])
        else:  # a P array made afresh for the whole map as now known: a new Planner is the cheaper way
            self._planner = self._baseline._planner(context)
            self.query = _planner_query(self._planner)


class VikPathNoProximity(VikPath):
    name = "vikpath-no-proximity"
    defaults = {**VikPath.defaults, "w_o": 0.0}
    description = "VikPath without the obstacle-proximity term (w_o = 0)"


class VikPathNoSmoothing(VikPath):
    name = "vikpath-no-smoothing"
    defaults = {**VikPath.defaults, "w_s": 0.0}
    description = "VikPath without the turning term (w_s = 0)"


class VikPathTarget(VikPath):
    name = "vikpath-target"
    defaults = {**VikPath.defaults, "p": "target"}
    description = ("VikPath on P = R(I), the proximity target the model learns: the reference "
                   "for the learned P")


class VikPathGeometric(VikPath):
    name = "vikpath-geometric"
    defaults = {**VikPath.defaults, "p": "geometric"}
    description = "VikPath on the geometric P (the obstacle distance's, no model)"


class VikPathBlind(VikPath):
    name = "vikpath-blind"
    defaults = {**VikPath.defaults, "p": "blind"}
    description = ("VikPath on the learned P of the observed map, the model not told which cells are "
                   "unknown (--hide; elsewhere the learned P)")


class ImprovedAStar(VikPath):
    name = "improved-astar"
    defaults = {**VikPath.defaults, "w_s": 0.0, "p": "geometric"}
    description = "'Improved A*': step 1 + w_o*P on the geometric P, no turning term"


class LearnedBaseline(Baseline):
    """A baseline with trained weights: parameter ``weights`` is a file or
    "bundled" (the package's, trained on the MP training split)."""

    defaults = {"weights": "bundled"}
    bundled_name = ""  # the file in vikpath/bundled/

    def weights_file(self) -> Path:
        return weights_path(self.params["weights"], self.bundled_name)

    def unavailable_reason(self):
        if not self.weights_file().is_file():
            return f"no trained weights at {self.weights_file()}"
        return None


class Sail(LearnedBaseline):
    name = "sail"
    bundled_name = SAIL_WEIGHTS
    description = "SAIL-SL: greedy search on an MLP's cost-to-go estimate (17 features)"

    def prepare(self, context):
        from .sail import greedy_search, load_weights, obstacle_features

        weights = load_weights(str(self.weights_file()))
        grid = prepare_grid(context.occupancy)
        obstacle = obstacle_features(context.occupancy)

        def query(start, goal):
            path, expanded, _ = greedy_search(grid, obstacle, weights, start, goal)
            return Attempt(path is not None, path, expanded)

        return query


class BBAStar(LearnedBaseline):
    name = "bbastar"
    bundled_name = BBASTAR_WEIGHTS
    description = ("BB-A*: A* (f = g + 2h) on a cost map a CNN predicts from the map, start "
                   "and goal; trained on expert paths by black-box differentiation")

    def prepare(self, context):
        from .bbastar import HEURISTIC_WEIGHT, load_encoder, predict_costs

        network = load_encoder(str(self.weights_file()))
        grid = prepare_grid(context.occupancy, np.zeros(context.occupancy.shape))
        interior = grid.enter_cost.reshape(grid.height + 2, grid.row_stride)[1:-1, 1:-1]

        def query(start, goal):
            began = time.perf_counter()
            interior[...] = predict_costs(network, context.occupancy, start, goal)
            model_ms = (time.perf_counter() - began) * 1e3
            outcome = search(grid, start, goal, w_h=HEURISTIC_WEIGHT)
            return Attempt(outcome.found, outcome.path, outcome.expanded, model_ms=model_ms)

        return query


#: Every planner, in the order tables list them (:data:`~.names.PLANNER_NAMES`).
PLANNERS: dict[str, type[Baseline]] = {
    cls.name: cls for cls in sorted((AStar, WeightedAStar, JpsSafe, Sail, BBAStar, FdwAStar, ApfAStar, VikPath,
                                     VikPathTarget, VikPathGeometric, VikPathBlind, VikPathNoProximity,
                                     VikPathNoSmoothing, ImprovedAStar), key=lambda cls: PLANNER_NAMES.index(cls.name))
}
if tuple(PLANNERS) != PLANNER_NAMES:  # a planner without a name there, or a name without a planner
    raise ImportError(f"baselines.names.PLANNER_NAMES {PLANNER_NAMES} does not name the planners {tuple(PLANNERS)}")

#: The planners of the paper's Table 1 that we have, and those of Table 3.
TABLE1_PLANNERS = ("wastar", "jps-safe", "sail", "bbastar", "fdw-astar", "apf-astar", "vikpath")
ABLATION_PLANNERS = ("improved-astar", "vikpath-no-proximity", "vikpath-no-smoothing", "vikpath")
#: Planners that need no learned model of any kind.
NON_LEARNED_PLANNERS = ("astar", "wastar", "jps-safe", "fdw-astar", "apf-astar", "improved-astar", "vikpath-target",
                        "vikpath-geometric")
#: Planners that differ from another only on partly observed maps: named, or in
#: ``hidden``, not in ``all``.
HIDDEN_ONLY_PLANNERS = ("vikpath-blind",)
#: VikPath on each P a partly observed map can have (``vikpath eval --hide``).
HIDDEN_PLANNERS = ("vikpath", "vikpath-blind", "vikpath-target", "vikpath-geometric")


def make_planner(name: str, **overrides) -> Baseline:
    """The planner called ``name``, with ``overrides`` of its parameters."""
    if name not in PLANNERS:
        raise InputError(f"unknown planner {name!r} (known: {', '.join(PLANNERS)})")
    return PLANNERS[name](**overrides)


def parse_planner_list(text: str) -> list[str]:
    """``"astar,wastar"``, ``"all"``, ``"table1"`` or ``"ablation"`` to planner names."""
    groups = {"all": [name for name in PLANNERS if name not in HIDDEN_ONLY_PLANNERS],
              "table1": list(TABLE1_PLANNERS),
              "ablation": list(ABLATION_PLANNERS), "non-learned": list(NON_LEARNED_PLANNERS),
              "hidden": list(HIDDEN_PLANNERS)}
    names: list[str] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        for name in groups.get(part, [part]):
            if name not in PLANNERS:
                raise InputError(f"unknown planner {name!r} (known: {', '.join(PLANNERS)}, "
                                 "or all, table1, ablation, non-learned, hidden)")
            if name not in names:
                names.append(name)
    if not names:
        raise InputError(f"--planners {text!r} names no planner")
    return names


def parse_overrides(assignments: list[str]) -> dict[str, dict[str, str]]:
    """``["wastar.w=2", "jps-safe.r=0"]`` to ``{"wastar": {"w": "2"}, ...}``."""
    result: dict[str, dict[str, str]] = {}
    for text in assignments:
        target, sep, value = text.partition("=")
        planner, dot, key = target.partition(".")
        if not sep or not dot or not key or not value:
            raise InputError(f"bad --set {text!r}: expected PLANNER.PARAMETER=VALUE, e.g. wastar.w=2")
        if planner not in PLANNERS:
            raise InputError(f"--set {text!r}: unknown planner {planner!r}")
        result.setdefault(planner, {})[key] = value
    return result
