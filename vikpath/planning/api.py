"""The one-call API: :func:`plan` (one query, no Planner kept) and
:func:`plan_many` (many queries, on every core; one map or a stack).

``vikpath.plan``, ``vikpath.plan_many``, ``vikpath.Planner`` and
``vikpath.PlanResult`` are these.
"""


from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from ..core.arrays import KERNEL_DTYPES, check_visible, prob_array
from ..core.defaults import (
    DEFAULT_CONNECTIVITY,
    DEFAULT_W_H,
    DEFAULT_W_O,
    DEFAULT_W_S,
    GEOMETRIC,
    TARGET,
    check_connectivity,
    check_weight,
    check_workers,
    prob_source,
)
from ..core.errors import InputError
from ..core.memory import check_plan_memory
from ..core.numbers import check_int
from ..costs.costmaps import check_border, cost_stack
from ..model.prob_maps import learned_prob_stack
from ..search.astar import load_kernels, search_states, state_slots
from ..search.grid import prepare_into, zero_cost
from ..search.workspace import default_workspace
from .chunks import ChunkSearch, check_points, chunk_runner, integer_points, points_of, run_chunks
from .planner import Planner, answer_query, plain_point, plain_weight, search_layout
from .result import PlanResult, plan_settings

__all__ = ["plan", "plan_many", "Planner", "PlanResult"]

_FLOAT64 = np.dtype(np.float64)
_BOOL = np.dtype(np.bool_)


def _plan_once(occupancy, start, goal, prob_map, w_h, w_o, w_s, connectivity, with_metrics,
               border) -> PlanResult | None:
    """:func:`plan` for an array P without a :class:`Planner`: the same
    checks, kernels and result, with the padded grid and the column
    distances in the thread's scratch arrays of the last map shape
    (:meth:`SearchWorkspace.map_buffers`) and no per-map objects. Returns
    None for anything it does not take as plainly valid (an unusual type, a
    bad value): then :class:`Planner` runs, which raises the error or plans
    as before."""
    if (type(occupancy) is not np.ndarray or occupancy.ndim != 2 or prob_map.dtype != _FLOAT64
            or occupancy.dtype not in KERNEL_DTYPES
            or prob_map.shape != occupancy.shape or occupancy.size == 0
            or type(connectivity) is not int or (connectivity != 4 and connectivity != 8)
            or (border != "free" and border != "obstacle")):
        return None
    w_h, w_o, w_s = plain_weight(w_h), plain_weight(w_o), plain_weight(w_s)
    if w_h is None or w_o is None or w_s is None:
        return None
    height, width = occupancy.shape
    start = plain_point(start, height, width)
    goal = plain_point(goal, height, width)
    if start is None or goal is None:
        return None
    ws = default_workspace()
    passable, enter_cost, column_sq = ws.map_buffers(height, width)
    raw = occupancy.view(np.uint8) if occupancy.dtype == _BOOL else occupancy
    bad, bad_prob = prepare_into(raw, prob_map, w_o, passable, enter_cost)
    stride = width + 2
    start_cell = (start[1] + 1) * stride + start[0] + 1
    goal_cell = (goal[1] + 1) * stride + goal[0] + 1
    if bad or bad_prob or not passable[start_cell] or not passable[goal_cell]:
        return None
    load_kernels()  # at once when loaded
    directional = w_s > 0.0
    n_slots = state_slots(connectivity, directional)
    search_map = search_layout(passable, enter_cost, height, width, connectivity, n_slots)
    metrics = ((column_sq, False, border == "obstacle", prob_map, zero_cost(passable.shape[0]))
               if with_metrics else None)
    return answer_query(search_map, start_cell, goal_cell, (w_h, w_s, w_s, directional, True),
                   search_states(passable.shape[0], connectivity, directional), ws, metrics, 0.0,
                   plan_settings(w_h, w_o, w_s, connectivity, "prob_map", border))


def plan(occupancy, start, goal, *, prob_map=None, model=None, w_h: float = DEFAULT_W_H,
         w_o: float = DEFAULT_W_O, w_s: float = DEFAULT_W_S,
         connectivity: int = DEFAULT_CONNECTIVITY, with_metrics: bool = True,
         border: str = "free", max_memory: int | None = None,
         robot_radius: float | None = None, clearance: float | None = None,
         visible=None) -> PlanResult:
    """Plan a safe, smooth path on ``occupancy`` (1 = obstacle) from ``start``
    to ``goal``, both ``(x, y)``. See :class:`Planner` for the options; by
    default P comes from the bundled Vision Kansformer. ``with_metrics=False``
    skips the path metrics (and the standard A* they compare with).

    >>> import numpy as np
    >>> occupancy = np.zeros((3, 5), dtype=np.uint8); occupancy[0:2, 2] = 1
    >>> result = plan(occupancy, (0, 0), (4, 0), prob_map="geometric")
    >>> result.found, result.path.tolist()
    (True, [[0, 0], [0, 1], [0, 2], [1, 2], [2, 2], [3, 2], [4, 2], [4, 1], [4, 0]])
    >>> plan(occupancy, (2, 0), (4, 0), prob_map="geometric")
    Traceback (most recent call last):
    ...
    vikpath.core.errors.InputError: start (2, 0) is on an obstacle
    """
    if (model is None and max_memory is None and robot_radius is None and clearance is None
            and visible is None and type(prob_map) is np.ndarray):
        # the common case, without a Planner
        result = _plan_once(occupancy, start, goal, prob_map, w_h, w_o, w_s, connectivity,
                            with_metrics, border)
        if result is not None:
            return result
    return Planner(occupancy, prob_map=prob_map, model=model, w_h=w_h, w_o=w_o, w_s=w_s,
                   connectivity=connectivity, border=border, max_memory=max_memory,
                   robot_radius=robot_radius, clearance=clearance, visible=visible).plan(
        start, goal, with_metrics=with_metrics)


def plan_many(occupancy, starts, goals, *, prob_map=None, model=None, w_h: float = DEFAULT_W_H,
              w_o: float = DEFAULT_W_O, w_s: float = DEFAULT_W_S,
              connectivity: int = DEFAULT_CONNECTIVITY, with_metrics: bool = True,
              workers: int | None = None, border: str = "free",
              max_memory: int | None = None, robot_radius: float | None = None,
              clearance: float | None = None, visible=None) -> list[PlanResult]:
    """Plan query i from ``starts[i]`` to ``goals[i]`` for every i, on every core.

    ``occupancy``: one (H, W) map (every query on it: it and P are prepared
    once, as by :meth:`Planner.plan_many <vikpath.planning.planner.Planner.plan_many>`)
    or an (N, H, W) stack (query i on map i). ``starts``, ``goals``:
    (N, 2) arrays of ``(x, y)``. ``prob_map``: as in :func:`vikpath.plan`
    (``None`` for the learned P, computed for the whole stack in one batch;
    ``"geometric"``; ``"target"``; or an array shaped like ``occupancy``).
    ``workers``: threads (default: up to 2 cores; 1 runs in this thread).
    ``max_memory``: bytes for the searches, one per thread (default: what
    is available; see :class:`~vikpath.planning.planner.Planner`); ``robot_radius``
    and ``clearance`` as there. ``visible``: the visibility mask of a
    partly observed map, shaped like ``occupancy`` (one per map of a stack;
    :mod:`vikpath.costs.observed`). The other options are :func:`vikpath.plan`'s.

    Returns one :class:`~vikpath.planning.result.PlanResult` per query, in query
    order, each equal to what :func:`vikpath.plan` gives for it (timings
    aside). A query :func:`vikpath.plan` would refuse with an
    :class:`InputError` gets a result with that message in ``error``;
    arguments that concern every query (the shapes, the weights,
    ``connectivity``, ``border``, a single map or its P) raise it.
    """
    occupancy = np.asarray(occupancy)
    if occupancy.ndim not in (2, 3):
        raise InputError(f"occupancy must be one (H, W) map or an (N, H, W) stack, got shape {occupancy.shape}")
    stack = occupancy.ndim == 3
    if occupancy.shape[-1] == 0 or occupancy.shape[-2] == 0:
        raise InputError(f"occupancy is empty (shape {occupancy.shape})")
    starts = check_points("starts", starts, len(occupancy) if stack else None)
    goals = check_points("goals", goals, len(starts))
    connectivity = check_connectivity(connectivity)
    w_h, w_o, w_s = (check_weight(name, value) for name, value in (("w_h", w_h), ("w_o", w_o), ("w_s", w_s)))
    check_border(border)
    workers = check_workers(workers)
    if model is not None and prob_map is not None:
        raise InputError("give either prob_map or model, not both")
    if isinstance(prob_map, str) and prob_map not in (GEOMETRIC, TARGET):
        raise InputError(f"prob_map must be an array, None, {GEOMETRIC!r} or {TARGET!r}, got {prob_map!r}")
    if max_memory is not None:
        max_memory = check_int(max_memory, "max_memory", low=1)
    options = dict(w_h=w_h, w_o=w_o, w_s=w_s, connectivity=connectivity, border=border, max_memory=max_memory,
                   robot_radius=robot_radius, clearance=clearance)
    if visible is not None and (stack or len(starts) == 0):  # one map's mask: its Planner checks it
        visible = check_visible(visible, occupancy.shape)
    if len(starts) == 0:
        return []
    check_plan_memory(*occupancy.shape[-2:], connectivity=connectivity, directional=w_s > 0.0,
                      cost=prob_source(prob_map),
                      with_metrics=with_metrics, max_memory=max_memory, copies=min(workers, len(starts)))
    if not stack:
        planner = Planner(occupancy, prob_map=prob_map, model=model, visible=visible, **options)
        chunks = planner.chunks(starts, goals, with_metrics=with_metrics, workers=workers)
    else:
        chunks = _stack_chunks(occupancy, starts, goals, prob_map, model, options, with_metrics, workers, visible)
    return [result for chunk in chunks for result in chunk]


def _stack_chunks(occupancy: np.ndarray, starts: np.ndarray, goals: np.ndarray, prob_map, model,
                  options: dict, with_metrics: bool, workers: int,
                  visible: np.ndarray | None = None) -> Iterator[list[PlanResult]]:
    """Query i on map i of the stack, in query order."""
    border = options["border"]
    points = points_of(starts, goals)
    learned, probs, prob_map_ms = None, None, 0.0
    if prob_map is None:
        learned = learned_prob_stack(occupancy, model, border, visible)
        probs, label, prob_map_ms = learned[0], learned[1], learned[2]
    elif isinstance(prob_map, str):
        label = prob_map  # computed chunk by chunk, on the threads
    else:
        probs = np.ascontiguousarray(prob_array(prob_map))
        if probs.shape != occupancy.shape:
            raise InputError(f"prob_map has shape {probs.shape}, the maps have shape {occupancy.shape}")
        label = "prob_map"
    w_h, w_o, w_s = float(options["w_h"]), float(options["w_o"]), float(options["w_s"])
    settings = plan_settings(w_h, w_o, w_s, options["connectivity"], label, border)
    maps = occupancy.view(np.uint8) if occupancy.dtype == np.bool_ else occupancy
    if maps.dtype not in KERNEL_DTYPES or options.get("robot_radius") or options.get("clearance") is not None \
            or visible is not None:
        # (with a robot radius, a clearance or a mask each map's own Planner lays out its grid and P)
        maps = None  # not for the kernel: every query goes through Planner, which refuses or converts it
    else:
        maps = np.ascontiguousarray(maps)

    def plan_alone(i: int) -> PlanResult:
        if learned is not None and learned[3][i] is not None:
            raise InputError(learned[3][i])
        planner = Planner(occupancy[i], prob_map=prob_map if probs is None else probs[i],
                          visible=None if visible is None else visible[i], **options)
        planner.prob_map_ms = prob_map_ms
        planner._settings["cost"] = label
        return planner.plan(*points(i), with_metrics=with_metrics)

    def chunk_maps(first: int, stop: int):
        chunk = maps[first:stop]
        chunk_probs = probs[first:stop] if probs is not None else cost_stack(chunk, prob_map, border=border)
        return chunk, chunk_probs, np.arange(stop - first)

    search = ChunkSearch(w_h, w_o, w_s, w_s, options["connectivity"], True, border == "obstacle", occupancy.shape[-2:])
    run = chunk_runner(
        search, chunk_maps=None if maps is None else chunk_maps, start_xy=integer_points(starts),
        goal_xy=integer_points(goals), prepared=None, with_metrics=with_metrics, plan_alone=plan_alone,
        settings=settings, prob_map_ms=prob_map_ms)
    return run_chunks(run, len(starts), workers, occupancy[0].size)


def _register_on_package() -> None:
    """Put the public API on the ``vikpath`` package itself:
    ``vikpath/__init__.py`` imports it lazily through a module
    ``__getattr__`` that runs again (an import statement, ~2 µs) on every
    ``vikpath.plan`` until the name is a real attribute."""
    import sys

    package = sys.modules.get(__name__.partition(".")[0])
    if package is not None:
        for name in ("plan", "plan_many", "Planner", "PlanResult"):
            vars(package).setdefault(name, globals()[name])


_register_on_package()
