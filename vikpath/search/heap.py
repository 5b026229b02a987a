"""The open list of the search kernels: an array-based 4-ary min-heap with
decrease-key, and beside it a stack for states that need no ordering.

4-ary: slot i's children are 4i+1 .. 4i+4, its parent (i-1) // 4. Against a
binary heap, a sift-up (every push and decrease-key) climbs half as many
levels, and a sift-down reads four adjacent keys (32 bytes) a level
over half the levels. The search ran 6-12% faster with it (interleaved A/B
in one process: 0.88-0.93x on 200 64x64 maps, 0.93-0.94x on 30 of 256x256,
0.94x on first calls on fresh maps; same costs, expansions within 0.5%).

The heap holds integer *items* (search-state indices) ordered by a float key
(the A* priority f). Items of equal key come out in no particular order:
where ordering ties matters (P is 0 over open ground, so f ties
everywhere), the stack below takes them. A tie-break by larger g inside the
heap used to cut expansions on open maps by 4-10x; with the stack it barely
changes them (the 64x64 and 256x256 benchmark maps within 3%, the
evaluation's 1,000 queries within 2%; without it the full search on the
three 1024x1024 maps expands fewer, median 2,038 against 58,467), and its
extra comparisons, each reading g of two states, cost 15-17% of the plain
search's time.

All state lives in caller-owned arrays so a search can reuse them between
queries without allocating:

- ``items[i]``, ``keys[i]``: the heap, ``i < size``;
- ``position[item]``: the item's slot in the heap, -2 on the stack (below),
  or -1 when it is in neither.

``position`` is indexed by item and is *not* cleared between queries: the
search validates it with its own generation stamps before calling
:func:`heap_push_or_decrease`.

:func:`open_push` and :func:`open_pop` add the stack. With a consistent
heuristic f never falls along a path, so a newly generated state whose f is
no more than that of the state being expanded (the minimum of the whole open
list) is itself a minimum: it can be expanded next without entering the heap.
Such states go on a stack kept at the far end of ``items`` and ``keys``
(``position`` -2), and are popped before the heap, the last generated first
(on open ground: the deepest, nearest the goal). Moving towards the goal
leaves f unchanged there, so this skips a sift-up and a sift-down for 15-30%
of the expansions. Callers with an inconsistent heuristic (weighted A*) pass
``stack_key = -inf``, which turns the stack off.
"""

import numpy as np
from numba import njit

from .indexing import unsigned

# Sifting moves a "hole" instead of swapping: entries on the way shift by one
# slot and the moving entry is written once, at its final slot.
#
# The push and the pop are inline="always" (numba inlines them into each
# search at IR level), the start is a plain function that LLVM inlines: see
# the note above vikpath.search.astar._search_kernel for what each costs.

#: Children per heap slot, a power of two (the parent is found by a shift).
ARITY_BITS = 2
ARITY = 1 << ARITY_BITS


@njit(cache=True, inline="always")
def _sift_up(items, keys, position, i, item, key):
    while i > 0:
        parent = (i - 1) >> ARITY_BITS
        if key >= keys[unsigned(parent)]:
            break
        items[unsigned(i)] = items[unsigned(parent)]
        keys[unsigned(i)] = keys[unsigned(parent)]
        position[unsigned(items[unsigned(i)])] = i
        i = parent
    items[unsigned(i)] = item
    keys[unsigned(i)] = key
    position[unsigned(item)] = i


@njit(cache=True, inline="always")
def _sift_down(items, keys, position, size, i, item, key):
    while True:
        first = ARITY * i + 1
        if first >= size:
            break
        # the smallest child (the first on a tie)
        child = first
        best = keys[unsigned(first)]
        for c in range(first + 1, min(first + ARITY, size)):
            k = keys[unsigned(c)]
            if k < best:
                best = k
                child = c
        if best >= key:
            break
        items[unsigned(i)] = items[unsigned(child)]
        keys[unsigned(i)] = best
        position[unsigned(items[unsigned(i)])] = i
        i = child
    items[unsigned(i)] = item
    keys[unsigned(i)] = key
    position[unsigned(item)] = i


@njit(cache=True, inline="always")
def heap_push_or_decrease(items, keys, position, size, in_heap, item, key):
    """Insert ``item`` or lower its key; returns the new heap size.

    ``in_heap`` says whether ``position[item]`` is valid. A decrease-key only
    ever moves an item up, so callers must pass a key no larger than before
    (the A* relaxation guarantees it: f falls when g falls, h is fixed).
    """
    if in_heap:
        _sift_up(items, keys, position, position[unsigned(item)], item, key)
        return size
    _sift_up(items, keys, position, size, item, key)
    return size + 1


@njit(cache=True, inline="always")
def heap_pop(items, keys, position, size):
    """Remove the first item; returns ``(item, new_size)``. ``size`` must be > 0."""
    top = items[0]
    position[unsigned(top)] = -1
    size -= 1
    if size > 0:
        _sift_down(items, keys, position, size, 0, items[unsigned(size)], keys[unsigned(size)])
    return top, size


# The first push of a search. Through heap_push_or_decrease or open_push it
# would pass a literal 0 as the size, and a size or depth that starts as a
# literal constant and changes in the search loop makes numba compile the heap
# functions it is passed to twice: once for Literal[int] while the loop's types
# are still being inferred, once for int64. Hence np.int64 below.

@njit(cache=True)
def heap_start(items, keys, position, item, key):
    """A heap holding ``item`` alone; returns its size, 1."""
    items[0] = item
    keys[0] = key
    position[unsigned(item)] = 0
    return np.int64(1)


@njit(cache=True)
def open_start(items, keys, position, item, key):
    """An open list holding ``item`` alone, in the heap; returns ``(size, depth)``."""
    return heap_start(items, keys, position, item, key), np.int64(0)


@njit(cache=True, inline="always")
def open_push(items, keys, position, size, depth, item, key, stack_key):
    """Add ``item`` with ``key`` to the open list, or lower its key there;
    returns ``(size, depth)``. It goes on the stack when it is in neither
    part yet and ``key <= stack_key`` (the key of the state being expanded,
    or -inf for no stack). On the stack already, it stays where it is: its
    key no longer matters."""
    where = position[unsigned(item)]
    if where == -2:
        return size, depth
    if where == -1 and key <= stack_key:
        slot = items.shape[0] - 1 - depth
        items[unsigned(slot)] = item
        keys[unsigned(slot)] = key
        position[unsigned(item)] = -2
        return size, depth + 1
    return heap_push_or_decrease(items, keys, position, size, where >= 0, item, key), depth


@njit(cache=True, inline="always")
def open_pop(items, keys, position, size, depth):
    """Remove the next item, from the stack if it holds any, else from the
    heap; returns ``(item, key, size, depth)``. The open list must not be empty."""
    if depth > 0:
        slot = items.shape[0] - depth
        item = items[unsigned(slot)]
        position[unsigned(item)] = -1
        return item, keys[unsigned(slot)], size, depth - 1
    key = keys[unsigned(0)]
    item, size = heap_pop(items, keys, position, size)
    return item, key, size, depth
