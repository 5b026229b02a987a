"""Array indices for the kernels' inner loops: :func:`unsigned`.

numba tests every *signed* array index for Python's negative-index
wraparound (``a[-1]`` is the last element): a shift, a mask and an add on
each access. The kernels' indices are never negative, and indexing with an
unsigned integer drops the test: ~30% of the search kernel's time, and in
the per-map passes it let the compiler vectorise the loops.
"""

import numpy as np
from numba import njit


@njit(cache=True)
def unsigned(index):
    """``index``, which must not be negative, as an unsigned array index."""
    return np.uint64(index)
