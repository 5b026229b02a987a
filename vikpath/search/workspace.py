"""Per-state arrays that searches reuse between queries.

A query touches only the states it reaches. Instead of clearing arrays of
size (number of states) before every query, each query gets a new
*generation* number, and a state's entries count only where
``stamp[state] == generation``; anything else reads as "not seen yet".
"""

from __future__ import annotations

import numpy as np

_GENERATION_LIMIT = np.iinfo(np.int32).max
_STATE_LIMIT = np.iinfo(np.int32).max  # states are int32 indices


class SearchWorkspace:
    """Scratch arrays for up to ``capacity`` states; grows on demand.

    Not thread-safe: give each thread its own workspace (evaluation uses
    processes, each with the module default).
    """

    def __init__(self, capacity: int = 0) -> None:
        self.capacity = 0
        self.generation = 0
        self._allocate(capacity)

    def _allocate(self, capacity: int) -> None:
        self.capacity = capacity
        self.g = np.empty(capacity, dtype=np.float64)
        self.parent = np.empty(capacity, dtype=np.int32)
        self.stamp = np.zeros(capacity, dtype=np.int32)
        self.heap_position = np.empty(capacity, dtype=np.int32)
        self.heap_items = np.empty(capacity, dtype=np.int32)
        self.heap_keys = np.empty(capacity, dtype=np.float64)
        self.generation = 0

    def begin(self, n_states: int) -> int:
        """Make room for ``n_states`` states and return a fresh generation."""
        if n_states > _STATE_LIMIT:
            raise ValueError(f"map too large for one search: {n_states} states")
        if n_states > self.capacity:
            self._allocate(n_states)
        self.generation += 1
        if self.generation == _GENERATION_LIMIT:
            self.stamp.fill(0)
            self.generation = 1
        return self.generation


_default = SearchWorkspace()


def default_workspace() -> SearchWorkspace:
    """The process-wide workspace used when a caller passes none."""
    return _default
