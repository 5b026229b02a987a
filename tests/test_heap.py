"""The array binary heap against a plain dict of keys (pop = the smallest)."""

import numpy as np
from hypothesis import given, settings, strategies as st

from vikpath.search.heap import heap_pop, heap_push_or_decrease

N_ITEMS = 40


def _new_heap():
    return np.empty(N_ITEMS, np.int32), np.empty(N_ITEMS), np.full(N_ITEMS, -1, np.int32)


TIE_BREAK = np.arange(N_ITEMS, dtype=np.float64) % 7  # larger comes first on equal keys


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
            size = heap_push_or_decrease(items, keys, position, TIE_BREAK, size, in_heap, item, key)
            reference[item] = key
        elif size:
            popped, size = heap_pop(items, keys, position, TIE_BREAK, size)
            best = min((key, -TIE_BREAK[i]) for i, key in reference.items())
            assert (reference[popped], -TIE_BREAK[popped]) == best
            assert position[popped] == -1
            del reference[popped]
        assert size == len(reference)
        for slot in range(size):  # positions stay in sync with slots
            assert position[items[slot]] == slot
