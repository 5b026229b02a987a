"""The array binary heap against Python's heapq-free reference: a sorted list."""

import numpy as np
from hypothesis import given, settings, strategies as st

from vikpath.search.heap import heap_pop, heap_push_or_decrease

N_ITEMS = 40


def _new_heap():
    return (np.empty(N_ITEMS, np.int32), np.empty(N_ITEMS), np.empty(N_ITEMS),
            np.full(N_ITEMS, -1, np.int32))


operations = st.lists(
    st.tuples(st.sampled_from(["push", "pop"]), st.integers(0, N_ITEMS - 1),
              st.integers(0, 20), st.integers(0, 3)),
    max_size=120)


@settings(max_examples=200, deadline=None)
@given(operations)
def test_heap_pops_in_key_order_with_decrease_key(ops):
    items, primary, secondary, position = _new_heap()
    size = 0
    reference = {}  # item -> (key, tie)
    for op, item, key, tie in ops:
        if op == "push":
            in_heap = item in reference
            if in_heap and (key, -tie) > (reference[item][0], -reference[item][1]):
                continue  # decrease-key only ever lowers a key
            size = heap_push_or_decrease(items, primary, secondary, position, size, in_heap,
                                         item, float(key), float(tie))
            reference[item] = (key, tie)
        elif size:
            popped, size = heap_pop(items, primary, secondary, position, size)
            best = min(reference.values(), key=lambda kt: (kt[0], -kt[1]))
            assert reference[popped] == best
            assert position[popped] == -1
            del reference[popped]
        assert size == len(reference)
        for slot in range(size):  # positions stay in sync with slots
            assert position[items[slot]] == slot
