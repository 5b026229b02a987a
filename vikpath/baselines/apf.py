"""The artificial-potential-field step cost of the ``apf-astar`` baseline.

A reconstruction of Zhang et al. 2024 (docs/baselines.md): entering a cell
costs ``1 + U_rep`` with the classic repulsive potential

    U_rep(d) = 1/2 · eta · (1/d - 1/d0)^2   for d <= d0, else 0,

d the Euclidean distance to the nearest obstacle. Free cells have d >= 1,
but d is clipped at 1 from below anyway so the potential stays finite and
bounded by 1/2 · eta · (1 - 1/d0)^2 even if a caller passes obstacle cells.
"""

from __future__ import annotations

import numpy as np

DEFAULT_INFLUENCE_DISTANCE = 3.0  # d0
DEFAULT_REPULSION_GAIN = 4.0  # eta


def repulsive_potential(distance: np.ndarray, *, influence_distance: float = DEFAULT_INFLUENCE_DISTANCE,
                        gain: float = DEFAULT_REPULSION_GAIN) -> np.ndarray:
    """U_rep for every cell of ``distance`` (float64, same shape).

    >>> repulsive_potential(np.array([1.0, 2.0, 3.0, 5.0]), influence_distance=3.0, gain=4.0).round(4)
    array([0.8889, 0.0556, 0.    , 0.    ])
    """
    d = np.maximum(np.asarray(distance, dtype=np.float64), 1.0)
    potential = 0.5 * gain * (1.0 / d - 1.0 / influence_distance) ** 2
    return np.where(d <= influence_distance, potential, 0.0)
