"""Array indices for the kernels' inner loops: :data:`unsigned`.

numba tests every *signed* array index for Python's negative-index
wraparound (``a[-1]`` is the last element): a shift, a mask and an add on
each access. The kernels' indices are never negative, and indexing with an
unsigned integer drops the test: ~30% of the search kernel's time, and in
the per-map passes it let the compiler vectorise the loops.

``unsigned(index)`` is numpy's ``uint64`` conversion itself, not a function
that wraps it: numba types the cast in place at each call, with nothing to
compile or inline (as a compiled function it was one more call for LLVM to
inline at every index of every kernel, and the one-call plan ran 5-8%
slower that way).
"""

import numpy as np

#: ``unsigned(index)``: ``index``, which must not be negative, as an unsigned array index.
unsigned = np.uint64
