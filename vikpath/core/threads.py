"""A thread per core, for the numpy model engine's batches and windows, and
BLAS held to one thread while they run."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from contextlib import AbstractContextManager


def usable_cores() -> int:
    """The cores this process may run on (its affinity on Linux)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class CorePool:
    """A pool of :func:`usable_cores` threads named ``name``, made on first
    use and kept for the process; a forked child (vikpath eval's workers),
    which has none of the parent's threads, makes its own. Each user keeps
    its own pool, so that a task of one never waits on a task of the other."""

    def __init__(self, name: str) -> None:
        self._name = name
        self._pool: ThreadPoolExecutor | None = None
        if hasattr(os, "register_at_fork"):  # (not on Windows, which has no fork)
            os.register_at_fork(after_in_child=self._forget)

    def _forget(self) -> None:
        self._pool = None

    def get(self) -> ThreadPoolExecutor:
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=usable_cores(), thread_name_prefix=self._name)
        return self._pool


_controller = None


def blas_held_to_one() -> AbstractContextManager:
    """A context in which numpy's BLAS runs on one thread (our own threads
    share the cores out instead). The libraries are looked up once per
    process: ``threadpoolctl.threadpool_limits`` reads the process's memory
    map at every call (1.7 ms here, most of a small map's update). Imported
    on first use: threadpoolctl's import alone takes ~50 ms. A BLAS library
    loaded after the first call (scipy.linalg's own, say) is not held: the
    code held here uses numpy's. As with ``threadpool_limits``, two threads
    whose holds overlap leave BLAS at one thread when the second ends."""
    global _controller
    if _controller is None:
        from threadpoolctl import ThreadpoolController

        _controller = ThreadpoolController()
    return _controller.limit(limits=1, user_api="blas")
