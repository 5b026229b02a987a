"""Partly observed maps: which cells are known, and what P infers about the rest.

A visibility mask (``visible``, the map's shape, 1 = observed, 0 = unknown)
says which cells of a map were seen: a SLAM map's unknown space, the part of
a building not yet explored, a sensor's dropout. The occupancy of an unknown
cell is not read at all; the planner treats it as follows:

- the learned P is inferred with the mask (the bundled model was trained to
  reconstruct R(I) of whole maps from maps with hidden cells, told which
  they are) and clipped to what the observed cells prove
  (:func:`vikpath.model.inference.bounded_by_known`);
- the search may enter an unknown cell, at the cost its P gives, unless P
  says it is an obstacle: an unknown cell whose P is at least
  :func:`obstacle_threshold` (0.9 with R(I)'s default rings: halfway between
  the first ring's 0.8 and an obstacle's 1, the only value of R(I) above it)
  is an *inferred obstacle* and is not entered, as an observed one;
- the geometric P and R(I) are of the observed map (unknown cells free):
  they infer nothing, so no unknown cell becomes an obstacle with them.

The metrics, a robot radius and ``--smooth`` see the observed obstacles and the inferred
ones: the map as the planner believes it.
"""

from __future__ import annotations

import numpy as np

from .costmaps import DEFAULT_RING_WEIGHTS


def obstacle_threshold(ring_weights=DEFAULT_RING_WEIGHTS) -> float:
    """The P from which an unknown cell is an inferred obstacle: halfway
    between R(I)'s first ring and an obstacle's 1."""
    first = ring_weights[0] if len(ring_weights) else 0.0
    return (1.0 + first) / 2.0


def inferred_obstacles(prob_map: np.ndarray, visible: np.ndarray, threshold: float) -> np.ndarray:
    """The unknown cells whose P is at least ``threshold`` (bool, the map's shape)."""
    return (visible == 0) & (prob_map >= threshold)


def with_inferred_obstacles(observed: np.ndarray, prob_map: np.ndarray, visible: np.ndarray,
                            ring_weights=DEFAULT_RING_WEIGHTS) -> tuple[np.ndarray, np.ndarray, float]:
    """The map the search sees: ``observed`` (uint8, unknown cells free) with
    the inferred obstacles of ``prob_map`` added; and those (bool) and the
    threshold (:func:`obstacle_threshold` of ``ring_weights``)."""
    threshold = obstacle_threshold(ring_weights)
    inferred = inferred_obstacles(prob_map, visible, threshold)
    return np.maximum(observed, inferred.view(np.uint8)), inferred, threshold
