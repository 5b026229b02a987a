"""What ``vikpath train-baseline sail|bbastar DATA.h5 --out FILE.pt`` does:
read the training split, subsample tasks (seeded), train, save with settings."""

from __future__ import annotations

import numpy as np

from ..core.errors import InputError
from ..core.version import __version__

KINDS = ("sail", "bbastar")


def train_baseline_command(kind: str, data, out, *, split: str = "train", n_tasks: int = 1000,
                           seed: int = 39, epochs: int | None = None, log=print) -> dict:
    from ..evaluate.runner import load_split_tasks
    from ..io.store import check_writable, file_sha256

    if kind not in KINDS:
        raise InputError(f"unknown baseline {kind!r} to train (known: {', '.join(KINDS)})")
    if n_tasks < 1:
        raise InputError(f"--tasks must be >= 1, got {n_tasks}")
    check_writable(out)
    if epochs is not None and epochs < 1:
        raise InputError(f"--epochs must be >= 1, got {epochs}")
    maps, tasks = load_split_tasks(data, split)
    rng = np.random.default_rng(seed)
    chosen = np.sort(rng.choice(len(tasks), min(n_tasks, len(tasks)), replace=False))
    log(f"training {kind} on {len(chosen)} of {len(tasks)} {split} tasks of {data}")
    options = {} if epochs is None else {"epochs": epochs}
    if kind == "sail":
        from ..baselines.sail_training import save_weights, train_sail

        state, settings = train_sail(maps, tasks[chosen], seed=seed, log=log, **options)
    else:
        from ..baselines.bbastar_training import save_weights, train_bbastar

        state, settings = train_bbastar(maps, tasks[chosen], seed=seed, log=log, **options)
    settings.update(data=str(data), data_sha256=file_sha256(data), split=split,
                    vikpath_version=__version__)
    save_weights(out, state, settings)
    log(f"wrote {out}")
    return settings
