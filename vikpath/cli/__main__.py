"""``python -m vikpath.cli``: the ``vikpath`` command."""

from .app import main

main()
