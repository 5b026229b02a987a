"""An array-based binary min-heap with decrease-key, for numba kernels.

The heap holds integer *items* (search-state indices) ordered by a primary key
(the A* priority f) and, on ties, by a larger secondary key first (the cost so
far g: among equal f, the deeper state is closer to the goal, which cuts the
number of expansions on open maps a lot).

All state lives in caller-owned arrays so a search can reuse them between
queries without allocating:

- ``items[i]``, ``primary[i]``, ``secondary[i]``: the heap, ``i < size``;
- ``position[item]``: the item's slot in the heap, or -1 when it is not in it.

``position`` is indexed by item and is *not* cleared between queries: the
search validates it with its own generation stamps before calling
:func:`heap_push_or_decrease`.
"""

from numba import njit


@njit(cache=True, inline="always")
def _before(primary, secondary, i, j):
    """True when slot ``i`` must come out of the heap before slot ``j``."""
    if primary[i] != primary[j]:
        return primary[i] < primary[j]
    return secondary[i] > secondary[j]


@njit(cache=True, inline="always")
def _swap(items, primary, secondary, position, i, j):
    items[i], items[j] = items[j], items[i]
    primary[i], primary[j] = primary[j], primary[i]
    secondary[i], secondary[j] = secondary[j], secondary[i]
    position[items[i]] = i
    position[items[j]] = j


@njit(cache=True)
def _sift_up(items, primary, secondary, position, i):
    while i > 0:
        parent = (i - 1) >> 1
        if not _before(primary, secondary, i, parent):
            break
        _swap(items, primary, secondary, position, i, parent)
        i = parent


@njit(cache=True)
def _sift_down(items, primary, secondary, position, size, i):
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        best = left
        right = left + 1
        if right < size and _before(primary, secondary, right, left):
            best = right
        if not _before(primary, secondary, best, i):
            break
        _swap(items, primary, secondary, position, i, best)
        i = best


@njit(cache=True)
def heap_push_or_decrease(items, primary, secondary, position, size, in_heap,
                          item, key, tie_key):
    """Insert ``item`` or lower its key; returns the new heap size.

    ``in_heap`` says whether ``position[item]`` is valid. A decrease-key only
    ever moves an item up, so callers must pass a key no larger than before
    (the A* relaxation guarantees it: f falls when g falls, h is fixed).
    """
    if in_heap:
        i = position[item]
        primary[i] = key
        secondary[i] = tie_key
        _sift_up(items, primary, secondary, position, i)
        return size
    items[size] = item
    primary[size] = key
    secondary[size] = tie_key
    position[item] = size
    _sift_up(items, primary, secondary, position, size)
    return size + 1


@njit(cache=True)
def heap_pop(items, primary, secondary, position, size):
    """Remove the first item; returns ``(item, new_size)``. ``size`` must be > 0."""
    top = items[0]
    position[top] = -1
    size -= 1
    if size > 0:
        items[0] = items[size]
        primary[0] = primary[size]
        secondary[0] = secondary[size]
        position[items[0]] = 0
        _sift_down(items, primary, secondary, position, size, 0)
    return top, size
