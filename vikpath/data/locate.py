"""Where a builder looks for its source when ``--from`` is not given.

In order: the folder ``--download`` fills (``datasets/sources/NAME``), then
the public data beside the checkout — ``$VIKPATH_SHARED_DATA`` or
``../shared/data`` from the current folder — in the sub-folder that data
set is built from. Nothing found: one line saying to pass ``--from`` (or to
use ``--download``, or the synthetic maps).
"""

from __future__ import annotations

import os
from pathlib import Path

from ..core.errors import InputError

# data set -> sub-folders of the shared public data it can be built from, best first
SHARED_SUBFOLDERS = {
    "mp": ("mpd_original",),
    "bf": ("mpd_original",),
    "tmp": ("mpd", "mpd_original"),
    "transpath": ("transpath_examples",),
    "city": ("street",),
    "game": ("game",),
}


def shared_data_folder() -> Path:
    return Path(os.environ.get("VIKPATH_SHARED_DATA", Path("..") / "shared" / "data"))


def locate_source(name: str, source: Path | None, what: str) -> Path:
    """``source`` if given (it must exist), else the first known place that exists."""
    if source is not None:
        if not Path(source).exists():
            raise InputError(f"no such file or folder: {source}")
        return Path(source)
    candidates = [Path("datasets") / "sources" / name]
    candidates += [shared_data_folder() / sub for sub in SHARED_SUBFOLDERS.get(name, ())]
    for candidate in candidates:
        if candidate.exists() and any(candidate.iterdir()):
            return candidate
    raise InputError(f"prepare {name} needs --from DIR ({what}); none found at "
                     f"{', '.join(map(str, candidates))}; or use --download where there is internet, "
                     "or 'vikpath prepare synthetic' for generated maps")
