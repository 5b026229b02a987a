"""``python -m vikpath``: the ``vikpath`` command."""

from .cli.app import main

main()
