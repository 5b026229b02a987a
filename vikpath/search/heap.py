"""An array-based binary min-heap with decrease-key, for numba kernels.

The heap holds integer *items* (search-state indices) ordered by a float key
(the A* priority f); equal keys come out in an order set by the sequence of
operations, so runs are deterministic. (Breaking
ties towards the larger g was measured: 10% fewer expansions on 64x64 maps
with P, but slower overall, as every comparison and move then touches a
second key.)

All state lives in caller-owned arrays so a search can reuse them between
queries without allocating:

- ``items[i]``, ``keys[i]``: the heap, ``i < size``;
- ``position[item]``: the item's slot in the heap, or -1 when it is not in it.

``position`` is indexed by item and is *not* cleared between queries: the
search validates it with its own generation stamps before calling
:func:`heap_push_or_decrease`.
"""

from numba import njit


# Sifting moves a "hole" instead of swapping: entries on the way shift by one
# slot and the moving entry is written once, at its final slot.

@njit(cache=True, inline="always")
def _sift_up(items, keys, position, i, item, key):
    while i > 0:
        parent = (i - 1) >> 1
        if not key < keys[parent]:
            break
        items[i] = items[parent]
        keys[i] = keys[parent]
        position[items[i]] = i
        i = parent
    items[i] = item
    keys[i] = key
    position[item] = i


@njit(cache=True, inline="always")
def _sift_down(items, keys, position, size, i, item, key):
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        right = child + 1
        if right < size and keys[right] < keys[child]:
            child = right
        if not keys[child] < key:
            break
        items[i] = items[child]
        keys[i] = keys[child]
        position[items[i]] = i
        i = child
    items[i] = item
    keys[i] = key
    position[item] = i


@njit(cache=True, inline="always")
def heap_push_or_decrease(items, keys, position, size, in_heap, item, key):
    """Insert ``item`` or lower its key; returns the new heap size.

    ``in_heap`` says whether ``position[item]`` is valid. A decrease-key only
    ever moves an item up, so callers must pass a key no larger than before
    (the A* relaxation guarantees it: f falls when g falls, h is fixed).
    """
    if in_heap:
        _sift_up(items, keys, position, position[item], item, key)
        return size
    _sift_up(items, keys, position, size, item, key)
    return size + 1


@njit(cache=True, inline="always")
def heap_pop(items, keys, position, size):
    """Remove the first item; returns ``(item, new_size)``. ``size`` must be > 0."""
    top = items[0]
    position[top] = -1
    size -= 1
    if size > 0:
        _sift_down(items, keys, position, size, 0, items[size], keys[size])
    return top, size
