"""Per-state arrays that searches reuse between queries.

A query touches only the states it reaches. Instead of clearing arrays of
size (number of states) before every query, each query gets a new
*generation* number, and a state's entries count only where
``stamp[state] == generation``; anything else reads as "not seen yet".
"""

from __future__ import annotations

import threading

import numpy as np
from numba import njit

from .grid import column_dtype

#: Generations count up to this, then the stamps are cleared and they start
#: again. A stamp is two bytes a cell: clearing them once in 65,535 queries
#: costs less than two more bytes a cell of every map would.
GENERATION_LIMIT = np.iinfo(np.uint16).max
_STATE_LIMIT = np.iinfo(np.int32).max  # states are int32 indices


class SearchWorkspace:
    """Scratch arrays for up to ``capacity`` states; grows on demand.

    Not thread-safe: give each thread its own workspace (the default one,
    :func:`default_workspace`, is one per thread).

    It also keeps, for :func:`vikpath.plan`, the padded grid arrays and the
    column distances of the last map shape it was given
    (:meth:`map_buffers`), so that a query on a new map of the same shape
    allocates nothing.
    """

    def __init__(self, capacity: int = 0) -> None:
        self.capacity = 0
        self.generation = 0
        self._buffers_shape = None
        self._buffers = None
        self._allocate(capacity)

    def map_buffers(self, height: int, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(passable, enter_cost, column_distance)`` scratch for one (H, W) map:
        flat padded uint8 and float64 arrays whose padding ring is zero and
        stays so (callers write the map's own cells only, as
        :func:`vikpath.search.grid.prepare_into` does), and an (H, W) float64
        array. The same arrays come back while the shape stays the same:
        nothing returned may outlive the query it serves."""
        if self._buffers_shape != (height, width):
            size = (height + 2) * (width + 2)
            self._buffers = (np.zeros(size, dtype=np.uint8), np.zeros(size, dtype=np.float64),
                             np.empty((height, width), dtype=column_dtype(height, width)))
            self._buffers_shape = (height, width)
        return self._buffers

    def _allocate(self, capacity: int) -> None:
        self.capacity = capacity
        self.g = np.empty(capacity, dtype=np.float64)
        # VikPath's search keeps a state's parent as one byte (a move or a
        # heading: search.astar._search_kernel); the baselines' searches a
        # cell index. Pages of either that a search never writes take no memory.
        self.parent_move = np.empty(capacity, dtype=np.uint8)
        self.parent = np.empty(capacity, dtype=np.int32)
        self.stamp = np.zeros(capacity, dtype=np.uint16)
        self.heap_position = np.empty(capacity, dtype=np.int32)
        self.heap_items = np.empty(capacity, dtype=np.int32)
        self.heap_keys = np.empty(capacity, dtype=np.float64)
        self.generation = 0

    def begin(self, n_states: int) -> int:
        """Make room for ``n_states`` states and return a fresh generation.
        Growing is refused (:class:`~vikpath.core.errors.InputError`) when the
        states could not be indexed or would not fit in the memory available."""
        if n_states > self.capacity:
            _check_room(n_states)
            self._allocate(n_states)
        self.generation += 1
        if self.generation >= GENERATION_LIMIT:
            clear_stamps(self.stamp)
            self.generation = 1
        return self.generation


def _check_room(n_states: int) -> None:
    from ..core.errors import InputError
    from ..core.memory import OPEN_LIST_BYTES, STATE_BYTES, available_bytes, format_size

    if n_states > _STATE_LIMIT:
        raise InputError(f"map too large for one search: {n_states:,} states (at most {_STATE_LIMIT:,})")
    need = n_states * (STATE_BYTES + OPEN_LIST_BYTES)
    available = available_bytes() if need > 1 << 28 else None  # small searches: no system call
    if available is not None and need > available:
        raise InputError(f"map too large for the memory available: its search needs about "
                         f"{format_size(need)}, {format_size(available)} available")


@njit(cache=True, nogil=True)
def next_generation(generation, stamp):
    """The next generation after ``generation``, from compiled code (as
    :meth:`SearchWorkspace.begin` does it in Python): the stamps are cleared
    when the counter would overflow."""
    generation += 1
    if generation >= GENERATION_LIMIT:
        clear_stamps(stamp)
        generation = 1
    return generation


@njit(cache=True, nogil=True)
def clear_stamps(stamp):
    """Every stamp back to 0 ("not seen"), writing only those that are not:
    the stamps past a search's cells were never written, and a page that is
    only read takes no memory."""
    for i in range(stamp.shape[0]):
        if stamp[i] != 0:
            stamp[i] = 0


_local = threading.local()


def default_workspace() -> SearchWorkspace:
    """The workspace used when a caller passes none: one per thread, so that
    threads calling :func:`vikpath.plan` at once (the kernels release the
    GIL) do not share scratch arrays."""
    try:
        return _local.workspace
    except AttributeError:
        _local.workspace = SearchWorkspace()
        return _local.workspace
