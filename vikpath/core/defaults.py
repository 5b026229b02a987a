"""The defaults every layer shares, written once: the paper's weights and
connectivity (Section 4.2), the names of the P sources, the border of the
learned P, and the checks of those options."""

from __future__ import annotations

import os

from .errors import InputError
from .numbers import check_int, check_real

#: The paper's settings (Section 4.2).
DEFAULT_W_H = 1.0
DEFAULT_W_O = 0.5
DEFAULT_W_S = 0.2
DEFAULT_CONNECTIVITY = 4
CONNECTIVITIES = (4, 8)

#: The largest w_h, w_o and w_s taken. A path's cost is a float64 sum of up to
#: 2^31 moves of at most sqrt(2) + w_o + pi·w_s each; below this bound such a
#: sum stays under 2^53, so a unit step still counts in full and no cost
#: overflows to infinity (which would read as "no path"). Useful weights are
#: below 100.
MAX_WEIGHT = 1e5

#: ``prob_map=GEOMETRIC`` asks for the analytic P (no model, no torch).
GEOMETRIC = "geometric"
#: ``prob_map=TARGET`` asks for R(I), the proximity target the model is
#: trained to reproduce (``costmaps.proximity_target``): the reference a
#: learned P is held against.
TARGET = "target"

#: With ``border="obstacle"`` the learned P is inferred on the map inside a
#: ring of obstacles this wide, then cropped: as wide as R(I)'s rings (the
#: four of ``costmaps.DEFAULT_RING_WEIGHTS``), the reach of an obstacle in
#: the target the model imitates, so the model sees the edge as a wall at
#: least as thick as anything that could show inside the map.
LEARNED_BORDER_WIDTH = 4


def check_weight(name: str, value) -> float:
    """A weight ``w_h``, ``w_o`` or ``w_s`` as a float in [0, :data:`MAX_WEIGHT`]."""
    return check_real(value, name, low=0.0, high=MAX_WEIGHT)


def check_connectivity(value, what: str = "connectivity") -> int:
    """``value`` as the int 4 or 8 (not 8.0, not True); ``what`` names it in the message."""
    number = check_int(value, what)
    if number not in CONNECTIVITIES:
        raise InputError(f"{what} must be 4 or 8, got {value!r}")
    return number


def default_workers() -> int:
    """Threads or processes when a call names none: up to two cores."""
    return min(2, os.cpu_count() or 1)


def check_workers(workers, what: str = "workers") -> int:
    """``workers`` as an int >= 1, or :func:`default_workers` for None."""
    if workers is None:
        return default_workers()
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InputError(f"{what} must be an integer >= 1, got {workers!r}")
    return workers


def prob_source(prob_map) -> str:
    """What makes P for a ``prob_map`` option, as :func:`vikpath.core.memory.plan_bytes` counts it."""
    return "model" if prob_map is None else prob_map if isinstance(prob_map, str) else "prob_map"

