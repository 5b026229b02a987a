"""VikPath's planner: the public entry point for planning on one map.

:class:`Planner` does the per-map work once (validation, P, the obstacle
distance, the search layout); :meth:`Planner.plan` answers queries on it.
:func:`plan` is the one-call form of both.

Coordinates are ``(x, y)``: x = column, y = row, origin top-left. Occupancy is
1 = obstacle, 0 = free.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .costmaps import geometric_prob_map, obstacle_distance, proximity_target
from .errors import InputError
from .occupancy import validate_occupancy
from .metrics import exploration_reduction, path_metrics
from .search.astar import load_kernels, search
from .search.grid import prepare_grid
from .search.workspace import SearchWorkspace

#: The paper's settings (Section 4.2).
DEFAULT_W_H = 1.0
DEFAULT_W_O = 0.5
DEFAULT_W_S = 0.2
DEFAULT_CONNECTIVITY = 4

#: ``prob_map=GEOMETRIC`` asks for the analytic P (no model, no torch).
GEOMETRIC = "geometric"
#: ``prob_map=TARGET`` asks for R(I), the proximity target the model is
#: trained to reproduce (``costmaps.proximity_target``): the reference a
#: learned P is held against.
TARGET = "target"


@dataclass(frozen=True)
class PlanResult:
    """One planned query.

    ``path``: (N, 2) int array of ``(x, y)`` from start to goal, or ``None``
    when the goal is unreachable (then ``cost`` and ``length`` are ``inf``).
    ``expanded``: states taken off the open list, re-expansions included.
    ``latency_ms``: the search alone (not P, not the metrics).
    ``metrics``: see :mod:`vikpath.metrics`; path metrics are ``None`` when
    no path was found.
    """

    found: bool
    path: np.ndarray | None
    cost: float
    length: float
    expanded: int
    latency_ms: float
    metrics: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """A JSON-ready dict (non-finite numbers become ``None``)."""
        return {
            "found": self.found,
            "path": None if self.path is None else self.path.tolist(),
            "length": _finite_or_none(self.length),
            "cost": _finite_or_none(self.cost),
            "expanded": self.expanded,
            "latency_ms": self.latency_ms,
            "metrics": {k: _finite_or_none(v) for k, v in self.metrics.items()},
            "settings": self.settings,
        }


def _finite_or_none(value):
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _check_weight(name: str, value, minimum: float = 0.0) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(number) or number < minimum:
        raise InputError(f"{name} must be a finite number >= {minimum:g}, got {value!r}")
    return number


def validate_prob_map(prob_map, shape: tuple[int, int]) -> np.ndarray:
    """``prob_map`` as float64 in [0, 1] of the map's shape, or :class:`InputError`."""
    array = np.asarray(prob_map, dtype=np.float64)
    if array.shape != tuple(shape):
        raise InputError(f"prob_map has shape {array.shape}, the map has shape {tuple(shape)}")
    non_finite = np.count_nonzero(~np.isfinite(array))
    if non_finite:
        raise InputError(f"prob_map must hold values in [0, 1]; found {non_finite} NaN or infinite")
    if array.min() < 0.0 or array.max() > 1.0:
        raise InputError("prob_map must hold values in [0, 1]; "
                         f"found range [{array.min():g}, {array.max():g}]")
    return np.ascontiguousarray(array)


def _check_point(name: str, point, occupancy: np.ndarray) -> tuple[int, int]:
    try:
        x, y = point
        if isinstance(x, bool) or isinstance(y, bool) or int(x) != x or int(y) != y:
            raise TypeError
        x, y = int(x), int(y)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a pair of integers (x, y), got {point!r}") from None
    height, width = occupancy.shape
    if not (0 <= x < width and 0 <= y < height):
        raise InputError(f"{name} ({x}, {y}) is outside the {width}x{height} map "
                         f"(x in 0..{width - 1}, y in 0..{height - 1})")
    if occupancy[y, x]:
        raise InputError(f"{name} ({x}, {y}) is on an obstacle")
    return x, y


def learned_prob_map(occupancy: np.ndarray, model=None) -> tuple[np.ndarray, str, float]:
    """P from a trained Vision Kansformer (``model``: a file, or None for the
    bundled one), with a label naming the model and the inference time in ms.
    torch is imported here, on first use, and the model is cached."""
    from .model.inference import load_model, model_attributes, predict_prob_maps

    network = load_model(model)
    began = time.perf_counter()
    prob_map = predict_prob_maps(network, occupancy)
    elapsed_ms = (time.perf_counter() - began) * 1e3
    info = model_attributes(network)
    name = Path(info.get("model_path", "model")).name
    return prob_map, f"model {name} sha256:{info['model_sha256'][:12]}", elapsed_ms


class Planner:
    """VikPath's obstacle- and smoothness-aware weighted A* on one map.

    ``prob_map``, the obstacle probability map P:

    - ``None`` (the default): the learned P from ``model``, a trained Vision
      Kansformer file, or the model bundled with vikpath when ``model`` is
      ``None`` too;
    - ``"geometric"``: the analytic P from the obstacle distance
      (:func:`vikpath.costmaps.geometric_prob_map`; no torch involved);
    - an array of the map's shape with values in [0, 1].

    Move cost ``d_step + w_o·P(next) + w_s·turn angle``; priority
    ``g + w_h·h`` with h the paper's h0 (Manhattan for 4-connected, octile
    for 8-connected) plus, by default, a lower bound on the turning still needed.
    ``prune_dominated=False`` and ``turn_aware_heuristic=False`` turn off
    the two exact speed-ups of :mod:`vikpath.search.astar` (both off:
    Algorithm 1 as printed, with the paper's h0; same cost, more states
    expanded).
    """

    def __init__(self, occupancy, *, prob_map=None, model=None, w_h: float = DEFAULT_W_H,
                 w_o: float = DEFAULT_W_O, w_s: float = DEFAULT_W_S,
                 connectivity: int = DEFAULT_CONNECTIVITY, prune_dominated: bool = True,
                 turn_aware_heuristic: bool = True, workspace: SearchWorkspace | None = None) -> None:
        self.occupancy = validate_occupancy(occupancy)
        if connectivity not in (4, 8):
            raise InputError(f"connectivity must be 4 or 8, got {connectivity!r}")
        self.w_h = _check_weight("w_h", w_h)
        self.w_o = _check_weight("w_o", w_o)
        self.w_s = _check_weight("w_s", w_s)
        self.connectivity = connectivity
        self.prune_dominated = bool(prune_dominated)
        self.turn_aware_heuristic = bool(turn_aware_heuristic)
        self.distance = obstacle_distance(self.occupancy)
        self.prob_map_ms = 0.0  # time to infer a learned P (not part of the search latency)
        if model is not None and prob_map is not None:
            raise InputError("give either prob_map or model, not both")
        if isinstance(prob_map, str):
            if prob_map == GEOMETRIC:
                self.prob_map = geometric_prob_map(self.occupancy, distance=self.distance)
            elif prob_map == TARGET:
                self.prob_map = proximity_target(self.occupancy).astype(np.float64)
            else:
                raise InputError(f"prob_map must be an array, None, {GEOMETRIC!r} or {TARGET!r}, "
                                 f"got {prob_map!r}")
            self.cost_source = prob_map
        elif prob_map is None:
            learned, self.cost_source, self.prob_map_ms = learned_prob_map(self.occupancy, model)
            self.prob_map = validate_prob_map(learned, self.occupancy.shape)
        else:
            self.prob_map = validate_prob_map(prob_map, self.occupancy.shape)
            self.cost_source = "prob_map"
        self._grid = prepare_grid(self.occupancy, self.w_o * self.prob_map,
                                  connectivity=connectivity)
        # Standard A* on the same map: the reference for exploration and length.
        self._reference_grid = replace(self._grid, enter_cost=np.zeros_like(self._grid.enter_cost))
        self._workspace = workspace
        load_kernels()  # keep numba's one-off loading out of the first latency

    @property
    def settings(self) -> dict:
        return {"w_h": self.w_h, "w_o": self.w_o, "w_s": self.w_s,
                "connectivity": self.connectivity, "cost": self.cost_source,
                "prune_dominated": self.prune_dominated,
                "turn_aware_heuristic": self.turn_aware_heuristic}

    def plan(self, start, goal, *, with_metrics: bool = True) -> PlanResult:
        """Plan from ``start`` to ``goal`` (``(x, y)`` each, free cells of the map)."""
        start = _check_point("start", start, self.occupancy)
        goal = _check_point("goal", goal, self.occupancy)
        began = time.perf_counter()
        outcome = search(self._grid, start, goal, w_h=self.w_h, w_s=self.w_s,
                         prune_dominated=self.prune_dominated,
                         turn_aware_heuristic=self.turn_aware_heuristic, workspace=self._workspace)
        latency_ms = (time.perf_counter() - began) * 1e3
        metrics = {"search_latency_ms": latency_ms, "prob_map_ms": self.prob_map_ms}
        length = float("inf")
        if outcome.found:
            path_values = path_metrics(outcome.path, self.distance, self.prob_map)
            length = path_values["path_length"]
            if with_metrics:
                metrics.update(path_values)
                metrics.update(self._reference_metrics(start, goal, outcome.expanded, length))
        return PlanResult(outcome.found, outcome.path, outcome.cost, length,
                          outcome.expanded, latency_ms, metrics, self.settings)

    def _reference_metrics(self, start, goal, expanded: int, length: float) -> dict:
        reference = search(self._reference_grid, start, goal, w_h=1.0, w_s=0.0,
                           workspace=self._workspace)
        shortest = path_metrics(reference.path, self.distance, self.prob_map)["path_length"]
        return {
            "node_exploration_reduction": exploration_reduction(expanded, reference.expanded),
            "reference_expanded": reference.expanded,
            "shortest_path_length": shortest,
            "length_ratio": length / shortest if shortest > 0 else 1.0,
        }


def plan(occupancy, start, goal, *, prob_map=None, model=None, w_h: float = DEFAULT_W_H,
         w_o: float = DEFAULT_W_O, w_s: float = DEFAULT_W_S,
         connectivity: int = DEFAULT_CONNECTIVITY) -> PlanResult:
    """Plan a safe, smooth path on ``occupancy`` (1 = obstacle) from ``start``
    to ``goal``, both ``(x, y)``. See :class:`Planner` for the options; by
    default P comes from the bundled Vision Kansformer.

    >>> import numpy as np
    >>> occupancy = np.zeros((3, 5), dtype=np.uint8); occupancy[0:2, 2] = 1
    >>> result = plan(occupancy, (0, 0), (4, 0), prob_map="geometric")
    >>> result.found, result.path.tolist()
    (True, [[0, 0], [0, 1], [0, 2], [1, 2], [2, 2], [3, 2], [4, 2], [4, 1], [4, 0]])
    >>> plan(occupancy, (2, 0), (4, 0), prob_map="geometric")
    Traceback (most recent call last):
    ...
    vikpath.errors.InputError: start (2, 0) is on an obstacle
    """
    return Planner(occupancy, prob_map=prob_map, model=model, w_h=w_h, w_o=w_o, w_s=w_s,
                   connectivity=connectivity).plan(start, goal)
