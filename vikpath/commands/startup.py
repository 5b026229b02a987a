"""Start-up of a one-shot command (``vikpath plan``, ``probmap``, ``eval``): numba's BLAS probe,
and a word on stderr while a first run compiles (:func:`announce_first_compile`).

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
import os
import sys


class _NoScipyLinalg(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "scipy.linalg" or name.startswith("scipy.linalg."):
            raise ImportError("skipped while numba probes for BLAS (vikpath.commands.startup)")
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


# -- the first run's compilation ---------------------------------------------------

def _cache_missing(dispatcher) -> bool:
    """Whether numba has no cache index for ``dispatcher`` yet (it will
    compile it on its first call). A stale index (its source edited since)
    still counts as present: numba then recompiles silently, which only a
    developer meets."""
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    index = getattr(cache_file, "_index_path", None)
    return index is None or not os.path.exists(index)


def announce_first_compile(*, planner: bool = True, model: bool = False) -> None:
    """One line on stderr, before the wait, when this machine has not yet
    compiled the kernels a command needs (the planner's, the numpy engine's
    for a model); nothing once they are cached. The times are those measured
    on a fresh install on two cores (benchmarks/RESULTS.md, "Cold start")."""
    parts, seconds = [], 0
    if planner:
        from ..search.astar import search_query
        from ..search.query import plan_query

        if _cache_missing(search_query) or _cache_missing(plan_query):
            parts.append("the planner")
            seconds += 10
    if model:
        from ..model.numpy_layers import conv3x3

        if _cache_missing(conv3x3):
            parts.append("the model")
            seconds += 5
    if parts:
        print(f"vikpath: first run: compiling {' and '.join(parts)} for this machine (about {seconds} s, "
              "once; later runs start in about a second)", file=sys.stderr, flush=True)


#: A map above this many cells gets a word before its learned P is computed.
LARGE_PROB_MAP_CELLS = 1 << 22
#: The numpy engine's rough speed on a large map, window by window, on two
#: cores (benchmarks/RESULTS.md, "Torch-free inference": 1.68 M cells in 2.0 s).
PROB_MAP_SECONDS_PER_CELL = 1.2e-6


def announce_large_prob_map(height: int, width: int, *, alternative: str = "") -> None:
    """One stderr line before the learned P of a large map, which takes a
    while (minutes above ~100 M cells) with no other sign of life;
    ``alternative`` ends it (what the user could do instead)."""
    cells = height * width
    if cells >= LARGE_PROB_MAP_CELLS:
        seconds = cells * PROB_MAP_SECONDS_PER_CELL
        print(f"vikpath: computing the learned P of a {width}x{height} map window by window "
              f"(roughly {seconds:.0f} s on two cores{alternative})", file=sys.stderr, flush=True)
