"""The open list of the search kernels: an array-based binary min-heap with
decrease-key, and beside it a stack for states that need no ordering.

The heap holds integer *items* (search-state indices) ordered by a float key
(the A* priority f); among equal keys the item with the larger
``tie_break[item]`` comes first (the search passes g: of two states with the
same f, the deeper one is nearer the goal). Ties are common wherever P is 0,
and breaking them this way cuts the expansions on open 256x256 and 1024x1024
maps by 4-10x. ``tie_break`` is read only on equal keys, so the heap moves
just an item and its key.

All state lives in caller-owned arrays so a search can reuse them between
queries without allocating:

- ``items[i]``, ``keys[i]``: the heap, ``i < size``;
- ``position[item]``: the item's slot in the heap, -2 on the stack (below),
  or -1 when it is in neither;
- ``tie_break[item]``: must not change while the item is in the heap, except
  through :func:`heap_push_or_decrease`.

``position`` is indexed by item and is *not* cleared between queries: the
search validates it with its own generation stamps before calling
:func:`heap_push_or_decrease`.

:func:`open_push` and :func:`open_pop` add the stack. With a consistent
heuristic f never falls along a path, so a newly generated state whose f is
no more than that of the state being expanded (the minimum of the whole open
list) is itself a minimum: it can be expanded next without entering the heap.
Such states go on a stack kept at the far end of ``items`` and ``keys``
(``position`` -2), and are popped before the heap. On open ground, where
moving towards the goal leaves f unchanged, this skips a sift-up and a
sift-down for 15-30% of the expansions. Callers with an inconsistent
heuristic (weighted A*) pass ``stack_key = -inf``, which turns the stack off.
"""

from numba import njit


@njit(cache=True, inline="always")
def _before(key, item, other_key, other_item, tie_break):
    """True when (key, item) must come out of the heap before (other_key, other_item)."""
    if key != other_key:
        return key < other_key
    return tie_break[item] > tie_break[other_item]


# Sifting moves a "hole" instead of swapping: entries on the way shift by one
# slot and the moving entry is written once, at its final slot.

@njit(cache=True, inline="always")
def _sift_up(items, keys, position, tie_break, i, item, key):
    while i > 0:
        parent = (i - 1) >> 1
        if not _before(key, item, keys[parent], items[parent], tie_break):
            break
        items[i] = items[parent]
        keys[i] = keys[parent]
        position[items[i]] = i
        i = parent
    items[i] = item
    keys[i] = key
    position[item] = i


@njit(cache=True, inline="always")
def _sift_down(items, keys, position, tie_break, size, i, item, key):
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        right = child + 1
        if right < size and _before(keys[right], items[right], keys[child], items[child], tie_break):
            child = right
        if not _before(keys[child], items[child], key, item, tie_break):
            break
        items[i] = items[child]
        keys[i] = keys[child]
        position[items[i]] = i
        i = child
    items[i] = item
    keys[i] = key
    position[item] = i


@njit(cache=True, inline="always")
def heap_push_or_decrease(items, keys, position, tie_break, size, in_heap, item, key):
    """Insert ``item`` or lower its key; returns the new heap size.

    ``in_heap`` says whether ``position[item]`` is valid. A decrease-key only
    ever moves an item up, so callers must pass a key no larger than before
    (the A* relaxation guarantees it: f falls when g falls, h is fixed).
    """
    if in_heap:
        _sift_up(items, keys, position, tie_break, position[item], item, key)
        return size
    _sift_up(items, keys, position, tie_break, size, item, key)
    return size + 1


@njit(cache=True, inline="always")
def heap_pop(items, keys, position, tie_break, size):
    """Remove the first item; returns ``(item, new_size)``. ``size`` must be > 0."""
    top = items[0]
    position[top] = -1
    size -= 1
    if size > 0:
        _sift_down(items, keys, position, tie_break, size, 0, items[size], keys[size])
    return top, size


@njit(cache=True, inline="always")
def open_push(items, keys, position, tie_break, size, depth, item, key, stack_key):
    """Add ``item`` with ``key`` to the open list, or lower its key there;
    returns ``(size, depth)``. It goes on the stack when it is in neither
    part yet and ``key <= stack_key`` (the key of the state being expanded,
    or -inf for no stack). On the stack already, it stays where it is: its
    key no longer matters."""
    where = position[item]
    if where == -2:
        return size, depth
    if where == -1 and key <= stack_key:
        slot = items.shape[0] - 1 - depth
        items[slot] = item
        keys[slot] = key
        position[item] = -2
        return size, depth + 1
    return heap_push_or_decrease(items, keys, position, tie_break, size, where >= 0, item, key), depth


@njit(cache=True, inline="always")
def open_pop(items, keys, position, tie_break, size, depth):
    """Remove the next item, from the stack if it holds any, else from the
    heap; returns ``(item, key, size, depth)``. The open list must not be empty."""
    if depth > 0:
        slot = items.shape[0] - depth
        item = items[slot]
        position[item] = -1
        return item, keys[slot], size, depth - 1
    key = keys[0]
    item, size = heap_pop(items, keys, position, tie_break, size)
    return item, key, size, depth
