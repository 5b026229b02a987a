"""Start-up cost of a one-shot command (``vikpath plan``, ``probmap``, ``eval``): numba's BLAS probe.

The first time a process calls any numba function, even one loaded from the
cache, numba loads its typing registries; one of them
(``numba.np.arraymath``) checks for BLAS by importing ``scipy.linalg``, which
alone takes 0.1-0.2 s here. vikpath's kernels use no BLAS. Importing that
registry while ``scipy.linalg`` cannot be imported makes the check answer
"no BLAS" at once. The only effect is that numba's ``np.inner``-style
products compiled later in the same process use a plain loop; ``np.dot`` and
``np.linalg`` still find BLAS when they are compiled. Only the command line
does this (``plan``, ``probmap``, ``eval``): importing vikpath as a library
leaves numba alone.
"""

from __future__ import annotations

import importlib.abc
import sys


class _NoScipyLinalg(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "scipy.linalg" or name.startswith("scipy.linalg."):
            raise ImportError("skipped while numba probes for BLAS (vikpath.startup)")
        return None


def skip_numba_blas_probe() -> None:
    """Import numba's array registry now, without its BLAS probe (see the
    module doc). Does nothing when that registry is already imported."""
    if "numba.np.arraymath" in sys.modules:
        return
    blocker = _NoScipyLinalg()
    sys.meta_path.insert(0, blocker)
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        sys.meta_path.remove(blocker)
