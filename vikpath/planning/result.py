"""What a planned query returns: :class:`PlanResult`, and how the compiled
query's arrays become one (:func:`query_result`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..search.clock import HAVE_CLOCK
from ..search.path_metrics import PATH_METRICS, exploration_reduction


@dataclass(frozen=True)
class PlanResult:
    """One planned query.

    ``path``: (N, 2) int array of ``(x, y)`` from start to goal, or ``None``
    when the goal is unreachable (then ``cost`` and ``length`` are ``inf``).
    ``expanded``: states taken off the open list, re-expansions included.
    ``latency_ms``: the search and its path alone (not P, not the
    metrics), timed inside the compiled call; NaN where the platform has no
    clock for it (:mod:`vikpath.search.clock`).
    ``metrics``: see :mod:`vikpath.search.path_metrics`; path metrics are ``None`` when
    no path was found, and only the timings are there with
    ``with_metrics=False``.
    ``error``: ``None``, or for a query :func:`vikpath.plan_many` could not
    run (a start on an obstacle, a goal off the map...) the one-line message
    :func:`plan` would have raised as :class:`InputError`; then ``found`` is
    False, ``path`` None and ``expanded`` 0.
    """

    found: bool
    path: np.ndarray | None
    cost: float
    length: float
    expanded: int
    latency_ms: float
    metrics: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    error: str | None = None

    def to_dict(self) -> dict:
        """A JSON-ready dict (non-finite numbers become ``None``); ``error``
        appears only on an error result."""
        answer = {
            "found": self.found,
            "path": None if self.path is None else self.path.tolist(),
            "length": finite_or_none(self.length),
            "cost": finite_or_none(self.cost),
            "expanded": self.expanded,
            "latency_ms": finite_or_none(self.latency_ms),  # NaN without a clock (search.clock)
            "metrics": {k: finite_or_none(v) for k, v in self.metrics.items()},
            "settings": self.settings,
        }
        if self.error is not None:
            answer["error"] = self.error
        return answer


_new_object = object.__new__


def _result(found: bool, path, cost: float, length: float, expanded: int, latency_ms: float,
            metrics: dict, settings: dict) -> PlanResult:
    """A :class:`PlanResult` (no error) without the frozen dataclass's
    ``__init__``, which sets each field through ``object.__setattr__``
    (1.4 µs a result against 0.4 µs): the same object, fields and all."""
    result = _new_object(PlanResult)
    result.__dict__.update(found=found, path=path, cost=cost, length=length, expanded=expanded,
                           latency_ms=latency_ms, metrics=metrics, settings=settings, error=None)
    return result


def query_result(expanded: int, cost: float, path, latency_ns: int, length: float, values,
                  reference_expanded: int, shortest: float, with_metrics: bool, prob_map_ms: float,
                  settings: dict) -> PlanResult:
    """The :class:`PlanResult` of what :func:`~vikpath.search.query.plan_query` returns."""
    latency_ms = latency_ns / 1e6 if HAVE_CLOCK else math.nan
    metrics = {"search_latency_ms": latency_ms, "prob_map_ms": prob_map_ms}
    if path.shape[0] == 0:
        return _result(False, None, math.inf, math.inf, expanded, latency_ms, metrics, settings)
    if with_metrics:
        metrics.update(_metric_values(values, reference_expanded, shortest, expanded))
    return _result(True, path, cost, length, expanded, latency_ms, metrics, settings)


def _metric_values(values, reference_expanded, shortest, expanded: int) -> dict:
    """The metrics dict from what the compiled metrics return."""
    answer = dict(zip(PATH_METRICS, values))
    answer["turns"] = int(answer["turns"])  # a count (the compiled metrics return floats)
    length = answer["path_length"]
    answer["node_exploration_reduction"] = exploration_reduction(expanded, reference_expanded)
    answer["reference_expanded"] = reference_expanded
    answer["shortest_path_length"] = shortest
    answer["length_ratio"] = length / shortest if shortest > 0 else 1.0
    return answer


def finite_or_none(value):
    # math, not numpy: np.isfinite on one Python float costs ~15x as much, and
    # to_dict calls this fifteen times a result
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def plan_settings(w_h: float, w_o: float, w_s: float, connectivity: int, cost: str, border: str, *,
                  prune_dominated: bool = True, turn_aware_heuristic: bool = True) -> dict:
    """The ``settings`` record of a :class:`PlanResult` (one layout for
    :class:`Planner`, the fast path of :func:`plan` and ``plan_many``)."""
    return {"w_h": w_h, "w_o": w_o, "w_s": w_s, "connectivity": connectivity, "cost": cost,
            "prune_dominated": prune_dominated, "turn_aware_heuristic": turn_aware_heuristic, "border": border}

