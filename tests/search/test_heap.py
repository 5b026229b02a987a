"""The open list (4-ary heap plus stack) against a plain dict of keys (pop = the smallest)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vikpath.search.heap import heap_pop, heap_push_or_decrease, open_pop, open_push

N_ITEMS = 40


def _new_heap():
    return np.empty(N_ITEMS, np.int32), np.empty(N_ITEMS), np.full(N_ITEMS, -1, np.int32)


operations = st.lists(
    st.tuples(st.sampled_from(["push", "pop"]), st.integers(0, N_ITEMS - 1),
              st.integers(0, 20).map(float)),
    max_size=120)


@settings(max_examples=200, deadline=None)
@given(operations)
def test_heap_pops_in_key_order_with_decrease_key(ops):
    items, keys, position = _new_heap()
    size = 0
    reference = {}  # item -> key
    for op, item, key in ops:
        if op == "push":
            in_heap = item in reference
            if in_heap and key > reference[item]:
                continue  # decrease-key only ever lowers a key
            size = heap_push_or_decrease(items, keys, position, size, in_heap, item, key)
            reference[item] = key
        elif size:
            popped, size = heap_pop(items, keys, position, size)
            assert reference[popped] == min(reference.values())
            assert position[popped] == -1
            del reference[popped]
        assert size == len(reference)
        for slot in range(size):  # positions stay in sync with slots
            assert position[items[slot]] == slot


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(0, N_ITEMS - 1), st.integers(0, 3).map(float)), max_size=30),
       st.booleans())
def test_open_list_pops_a_minimum_when_keys_never_fall(increments, stack_on):
    """A search with a consistent heuristic: each expanded item generates
    items whose keys are at least its own. Whether it sits on the stack or in
    the heap, every popped item must be a minimum of what is open, and the
    stack must take exactly the items that tie with the expanded key."""
    items, keys, position = _new_heap()
    size, depth = open_push(items, keys, position, 0, 0, 0, 0.0, -np.inf)
    reference = {0: 0.0}
    closed = set()
    steps = iter(increments)
    while size + depth:
        popped, key, size, depth = open_pop(items, keys, position, size, depth)
        assert key == reference[popped] == min(reference.values())
        assert position[popped] == -1
        del reference[popped]
        closed.add(popped)
        for item, increment in [next(steps, (None, 0.0)), next(steps, (None, 0.0))]:
            if item is None or item in closed or (item in reference and reference[item] <= key + increment):
                continue
            new_key = key + increment
            was_open = item in reference
            size, depth = open_push(items, keys, position, size, depth, item, new_key,
                                    key if stack_on else -np.inf)
            reference[item] = new_key
            if stack_on and not was_open and increment == 0.0:
                assert position[item] == -2
        assert size + depth == len(reference)
        assert all(position[items[slot]] == slot for slot in range(size))
