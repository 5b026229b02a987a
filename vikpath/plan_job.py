"""What ``vikpath plan`` does with file names: load the map and P, plan, render."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import InputError
from .maps import HDF5_SUFFIXES, MapSpec, load_map, read_array
from .planner import GEOMETRIC, Planner, PlanResult


def load_prob_map(cost_spec: str, map_spec: MapSpec) -> np.ndarray:
    """P from a P store ``FILE.h5[:SPLIT/INDEX]`` or a ``.npy``/``.npz`` array
    (``FILE.npy:INDEX`` for one field of a stack).

    A store spec with no index takes the map's own split and index when the
    map came from a store too.
    """
    spec = MapSpec.parse(cost_spec)
    suffix = Path(spec.path).suffix.lower()
    if not Path(spec.path).is_file():
        raise InputError(f"--cost: no such file: {spec.path} (or use --cost model or geometric)")
    if suffix in HDF5_SUFFIXES:
        from .store import read_prob_map

        split, index = spec.split, spec.index
        if index is None:
            if map_spec.index is None:
                raise InputError(f"--cost {cost_spec}: say which P field, e.g. {spec.path}:0")
            split, index = map_spec.split, map_spec.index
        return read_prob_map(spec.path, split or "test", index)
    if suffix in (".npy", ".npz"):
        return read_array(spec, what="P fields", key="P")
    raise InputError(f"--cost {cost_spec!r}: expected 'model', 'geometric', a P store .h5 or a .npy file")


def plan_on_map(map_spec: str, start, goal, *, cost: str = "model", model: Path | None = None,
                w_h: float, w_o: float, w_s: float, connectivity: int,
                render: Path | None = None, invert: bool = False, threshold: int = 128) -> PlanResult:
    """Load ``map_spec``, plan from ``start`` to ``goal``, optionally render.

    ``cost``: ``model`` (P from ``model``, or the bundled model), ``geometric``,
    or a P file (see :func:`load_prob_map`).
    """
    if model is not None and cost != "model":
        raise InputError(f"--model needs --cost model (got --cost {cost})")
    occupancy = load_map(map_spec, invert=invert, threshold=threshold)
    if cost == "model":
        prob_map = None
    elif cost == GEOMETRIC:
        prob_map = GEOMETRIC
    else:
        prob_map = load_prob_map(cost, MapSpec.parse(map_spec))
    planner = Planner(occupancy, prob_map=prob_map, model=model, w_h=w_h, w_o=w_o, w_s=w_s,
                      connectivity=connectivity)
    result = planner.plan(start, goal)
    if render is not None:
        from .render import render_path, save_png

        save_png(render_path(occupancy, planner.prob_map, result.path, start, goal), render)
    return result
