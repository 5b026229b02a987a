"""Rich progress bars on standard error for the steps of a data build
(shown only when standard error is a terminal).

>>> with build_progress(enabled=False) as progress:
...     advance = progress.step("counting", total=3)
...     for _ in range(3):
...         advance(1)
"""

from __future__ import annotations

from contextlib import contextmanager


class _Steps:
    def __init__(self, bars):
        self._bars = bars

    def step(self, description: str, total: int):
        """Start a bar; returns ``advance(n)``."""
        if self._bars is None:
            return lambda n=1: None
        task = self._bars.add_task(description, total=total)
        return lambda n=1: self._bars.advance(task, n)


@contextmanager
def build_progress(enabled: bool = True):
    """Yield an object whose ``step(description, total)`` starts a bar."""
    from rich.console import Console

    console = Console(stderr=True)
    if not enabled or not console.is_terminal:  # no bar frames in logs and pipes
        yield _Steps(None)
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    bars = Progress(TextColumn("{task.description:<28}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), console=console)
    with bars:
        try:
            yield _Steps(bars)
        except BaseException:
            bars.live.transient = True  # on an error, clear the bars: its one line is what counts
            raise
