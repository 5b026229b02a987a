"""The ``vikpath`` command line (:mod:`.app`): parse, call :mod:`vikpath.commands`, format."""

from .app import app, main

__all__ = ["app", "main"]
