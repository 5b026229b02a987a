"""The named data sets of ``vikpath prepare NAME``: where the original maps
come from, how many, which split each goes to, and how they are augmented.

Every builder returns the *originals* of each split; :func:`prepare` then
makes the augmented copies (copies of one original stay in its split, so
nothing leaks between train, val and test), draws start–goal tasks and
writes the map store atomically. The paper's values (Section 4.1.2) are the
defaults:

==========  ==================================  =========  ======================
name        originals                           maps       augmentation
==========  ==================================  =========  ======================
mp          1,000 MP PNGs, 64×64 (all 8 types)  36,000     4 rotations × 9 shifts
bf          1,000 bugtrap_forest PNGs, 64×64    64,000     8 rotations/mirrors × 8 shifts
tmp         4,000 2×2 tiles of 32×32 MP maps    64,000     8 rotations/mirrors × 2 shifts
city, game  1,000 64×64 crops of MovingAI maps  1,000      none (all in test)
synthetic   generated (forest, bugtraps, …)     1,000      none
==========  ==================================  =========  ======================

The paper does not say which 1,000 of the 8,000 MP PNGs make up MP: we take
100 train and 12–13 val and test maps of each of the 8 types (800/100/100),
the lowest ids of each split folder. Rotation and mirroring give only 8
distinct copies, so BF and TMP reach 64 and 16 copies per original with
translations too (see :mod:`vikpath.data.augment`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..store import SPLITS
from .augment import augment_all, augmentations
from .progress import build_progress
from .tasks import NEURAL_ASTAR_MIN_FRACTION, sample_tasks


@dataclass
class PrepareOptions:
    """Everything that decides the content of a prepared file (recorded in it)."""

    seed: int = 39
    size: int | None = None          # map side; builder default (64)
    maps: int | None = None          # total maps after augmentation; builder default
    originals: int | None = None     # originals before augmentation; builder default
    split_fractions: tuple[float, float, float] | None = None  # train, val, test
    rotations: bool | None = None    # builder default
    mirrors: bool | None = None      # builder default
    translation_step: int = 4
    tasks_per_map: int = 1
    connectivity: int = 8
    min_distance: int = 1
    min_fraction: float = NEURAL_ASTAR_MIN_FRACTION
    min_obstacles: float = 0.05      # crops (city, game): obstacle fraction bounds
    max_obstacles: float = 0.6
    min_connected: float = 0.95      # crops: share of free cells in the largest region
    kinds: tuple[str, ...] | None = None  # synthetic kinds / MP types; builder default


@dataclass
class Originals:
    """The maps of one data set before augmentation, split by split."""

    maps: dict[str, np.ndarray]          # split -> (N, H, W) uint8, 1 = obstacle
    origin: dict[str, np.ndarray]        # split -> (N,) int64 id of each original
    source: str                          # a line saying where the maps came from
    synthetic: bool = False
    copies: int = 1                      # augmented copies per original
    rotations: bool = False
    mirrors: bool = False
    tasks: dict[str, np.ndarray] | None = None  # tasks that come with the source
    notes: dict = field(default_factory=dict)   # extra attributes to record


def prepare(name: str, source: Path | None, out: Path, options: PrepareOptions, *,
            command: str = "", progress: bool = True) -> dict:
    """Build data set ``name`` from ``source`` into the map store ``out``;
    returns a summary (maps and tasks per split)."""
    from .. import __version__
    from ..store import write_map_store

    if name not in BUILDERS:
        raise InputError(f"unknown data set {name!r}; use one of {', '.join(BUILDERS)}")
    _check_options(options)
    with build_progress(progress) as bars:
        originals = BUILDERS[name](source, options, bars)
        chosen = augmentations(originals.copies, rotations=originals.rotations,
                               mirrors=originals.mirrors, translation_step=options.translation_step)
        splits, summary = {}, {}
        for number, split in enumerate(SPLITS):
            if split not in originals.maps or len(originals.maps[split]) == 0:
                continue
            maps = originals.maps[split]
            if len(chosen) > 1:
                advance = bars.step(f"augmenting {split}", total=1)
                maps = augment_all(maps, chosen)
                advance(1)
            origin = np.repeat(originals.origin[split], len(chosen))
            if originals.tasks is not None and split in originals.tasks and len(chosen) == 1:
                tasks = originals.tasks[split]
            else:
                tasks = sample_tasks(maps, options.tasks_per_map, seed=[options.seed, number, 1],
                                     connectivity=options.connectivity,
                                     min_distance=options.min_distance,
                                     min_fraction=options.min_fraction,
                                     progress=bars.step(f"tasks {split}", total=len(maps)))
            splits[split] = {"maps": maps, "tasks": tasks, "origin": origin}
            summary[split] = {"maps": int(len(maps)), "tasks": int(len(tasks))}
        attrs = {
            "dataset": name,
            "source": originals.source,
            "synthetic": originals.synthetic,
            "seed": options.seed,
            "command": command,
            "vikpath_version": __version__,
            "settings": dataclasses.asdict(options),
            "augmentations": [list(a) for a in chosen],
            "augmentation_order": "mirror left-right, rotate quarter_turns x 90 deg "
                                  "counter-clockwise, shift (dy, dx) repeating edge cells",
            "task_columns": "map_index,start_x,start_y,goal_x,goal_y",
            "obstacle_value": 1,
            **originals.notes,
        }
        advance = bars.step("writing", total=1)
        write_map_store(out, splits, attrs=attrs)
        advance(1)
    return summary


def _check_options(options: PrepareOptions) -> None:
    for label, value in (("--maps", options.maps), ("--originals", options.originals),
                         ("--size", options.size)):
        if value is not None and value < 1:
            raise InputError(f"{label} must be >= 1, got {value}")
    if options.split_fractions is not None:
        fractions = options.split_fractions
        if len(fractions) != 3 or min(fractions) < 0 or not np.isclose(sum(fractions), 1.0):
            raise InputError(f"split fractions must be three numbers >= 0 adding up to 1, got {fractions}")
    if not 0 <= options.min_obstacles <= options.max_obstacles <= 1:
        raise InputError(f"obstacle fraction bounds must satisfy 0 <= min <= max <= 1, "
                         f"got {options.min_obstacles}, {options.max_obstacles}")


def copies_per_original(options: PrepareOptions, n_originals: int, default_copies: int) -> int:
    """How many augmented copies each original needs for ``--maps`` (the
    builder's ``default_copies`` when ``--maps`` is not given)."""
    if options.maps is None:
        return default_copies
    total = options.maps
    if total % n_originals:
        raise InputError(f"--maps {total} is not a multiple of the {n_originals} originals; "
                         "every original gets the same number of copies")
    return total // n_originals


def split_counts(total: int, fractions: tuple[float, float, float]) -> dict[str, int]:
    """``total`` items split by ``fractions`` (largest remainders get the rest)."""
    raw = np.asarray(fractions, dtype=float) * total
    counts = np.floor(raw).astype(int)
    for index in np.argsort(-(raw - counts), kind="stable")[: total - counts.sum()]:
        counts[index] += 1
    return dict(zip(SPLITS, counts.tolist()))


def spread(total: int, groups: int, offset: int = 0) -> list[int]:
    """``total`` split over ``groups`` as evenly as can be; the extra ones go
    to the groups from ``offset`` on (so splits can favour different types)."""
    counts = [total // groups] * groups
    for index in range(total % groups):
        counts[(offset + index) % groups] += 1
    return counts


def _need_folder(source: Path | None, name: str, what: str) -> Path:
    if source is None:
        raise InputError(f"prepare {name} needs --from DIR ({what}); or --download where "
                         "there is internet")
    if not Path(source).exists():
        raise InputError(f"no such file or folder: {source}")
    return Path(source)


# --- MP family ----------------------------------------------------------------------------

def _mp_originals(source: Path, types: tuple[str, ...], per_split: dict[str, int],
                  size: int, bars) -> tuple[dict, dict]:
    """The first PNGs of each type and split folder, ``per_split[split]`` in
    all, spread evenly over ``types``; origin id = type_index * 100000 + png id."""
    from .mp_original import MP_TYPES, mp_png_paths, read_mp_originals

    maps, origin = {}, {}
    offset = 0  # the next split's extra maps go to the types after this split's
    for split in SPLITS:
        picked, ids = [], []
        counts = spread(per_split[split], len(types), offset=offset)
        offset += per_split[split] % len(types)
        for kind, count in zip(types, counts):
            paths = mp_png_paths(source, kind, split)
            if len(paths) < count:
                raise InputError(f"{source}/{kind}: needs {count} {split} PNGs, found {len(paths)}")
            picked += paths[:count]
            ids += [MP_TYPES.index(kind) * 100000 + _png_id(path) for path in paths[:count]]
        maps[split] = read_mp_originals(picked, size, bars.step(f"reading {split} PNGs", len(picked)))
        origin[split] = np.asarray(ids, dtype=np.int64)
    return maps, origin


def _png_id(path: Path) -> int:
    try:
        return int(path.stem)
    except ValueError:
        raise InputError(f"{path}: MP PNG names are numbers, like 17.png") from None


def _mp_types(options: PrepareOptions, default: tuple[str, ...]) -> tuple[str, ...]:
    from .mp_original import MP_TYPES

    types = options.kinds or default
    unknown = [kind for kind in types if kind not in MP_TYPES]
    if unknown:
        raise InputError(f"unknown MP type {unknown[0]!r}; use some of {', '.join(MP_TYPES)}")
    return types


def _check_mp_source(source: Path, name: str) -> None:
    from .mp_original import is_mp_originals

    if not is_mp_originals(source):
        raise InputError(f"{source} is not the MP originals folder (<type>/train/<id>.png, "
                         f"201x201); prepare {name} needs them, e.g. ../shared/data/mpd_original")


def build_mp(source, options: PrepareOptions, bars) -> Originals:
    from .mp_original import MP_TYPES

    source = _need_folder(source, "mp", "the MP originals, <type>/{train,validation,test}/<id>.png")
    _check_mp_source(source, "mp")
    types = _mp_types(options, MP_TYPES)
    n_originals = options.originals or 1000
    per_split = split_counts(n_originals, options.split_fractions or (0.8, 0.1, 0.1))
    maps, origin = _mp_originals(source, types, per_split, options.size or 64, bars)
    return Originals(maps, origin, source=f"MP originals (mohakbhardwaj/motion_planning_datasets) "
                     f"from {source}, types {','.join(types)}",
                     copies=copies_per_original(options, n_originals, 36),
                     rotations=True if options.rotations is None else options.rotations,
                     mirrors=False if options.mirrors is None else options.mirrors,
                     notes={"origin_id": "type_index * 100000 + PNG id; type order "
                                         + ",".join(MP_TYPES)})


def build_bf(source, options: PrepareOptions, bars) -> Originals:
    from .mp_original import MP_TYPES

    source = _need_folder(source, "bf", "the MP originals, <type>/{train,validation,test}/<id>.png")
    _check_mp_source(source, "bf")
    types = _mp_types(options, ("bugtrap_forest",))
    n_originals = options.originals or 1000
    per_split = split_counts(n_originals, options.split_fractions or (0.8, 0.1, 0.1))
    maps, origin = _mp_originals(source, types, per_split, options.size or 64, bars)
    return Originals(maps, origin, source=f"MP originals (mohakbhardwaj/motion_planning_datasets) "
                     f"from {source}, types {','.join(types)}",
                     copies=copies_per_original(options, n_originals, 64),
                     rotations=True if options.rotations is None else options.rotations,
                     mirrors=True if options.mirrors is None else options.mirrors,
                     notes={"origin_id": "type_index * 100000 + PNG id; type order "
                                         + ",".join(MP_TYPES)})


BUILDERS = {"mp": build_mp, "bf": build_bf}
