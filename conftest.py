"""pytest's collection: the scripts under tests/fixtures are not tests, and
without torch the doctests of the modules that import it are left out (their
tests skip, naming torch)."""

import importlib.util
from pathlib import Path

collect_ignore = ["tests/fixtures"]

if importlib.util.find_spec("torch") is None:
    collect_ignore += [str(path.relative_to(Path(__file__).parent))
                       for path in sorted(Path(__file__).parent.joinpath("vikpath").rglob("*.py"))
                       if any(line.startswith(("import torch", "from torch"))
                              for line in path.read_text(encoding="utf-8").splitlines())]
