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
synthetic   generated (forest, …, rooms, caves) 1,000      none
==========  ==================================  =========  ======================

The paper does not say which 1,000 of the 8,000 MP PNGs make up MP: we take
100 train and 12–13 val and test maps of each of the 8 types (800/100/100),
the lowest ids of each split folder. Rotation and mirroring give only 8
distinct copies, so BF and TMP reach 64 and 16 copies per original with
translations too (see :mod:`vikpath.data.augment`).

Sources that come with tasks (TransPath, MovingAI ``.scen``) keep them when
the maps are not augmented; augmented copies get freshly drawn tasks.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.errors import InputError
from ..io.store import SPLITS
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
    extras: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)  # name -> split -> per-original rows
    notes: dict = field(default_factory=dict)   # extra attributes to record


def prepare(name: str, source: Path | None, out: Path, options: PrepareOptions, *,
            command: str = "", progress: bool = True) -> dict:
    """Build data set ``name`` from ``source`` into the map store ``out``;
    returns a summary (maps and tasks per split)."""
    from ..core.version import __version__
    from ..io.store import write_map_store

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
            for extra, by_split in originals.extras.items():
                splits[split][extra] = np.repeat(by_split[split], len(chosen), axis=0)
            summary[split] = {"maps": int(len(maps)), "tasks": int(len(tasks))}
        if options.tasks_per_map > 0 and summary and not any(info["tasks"] for info in summary.values()):
            raise InputError(f"no start-goal task could be drawn on any map (--min-distance "
                             f"{options.min_distance}, --min-fraction {options.min_fraction:g}; maps with no "
                             "free cells, or too small?); --tasks-per-map 0 writes maps without tasks")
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


#: The largest map side and task count per map ``prepare`` makes: beyond
#: them a store is not something anyone trains or evaluates on.
MAX_SIZE = 4096
MAX_TASKS_PER_MAP = 10_000


def _check_options(options: PrepareOptions) -> None:
    for label, value in (("--maps", options.maps), ("--originals", options.originals),
                         ("--size", options.size)):
        if value is not None and value < 1:
            raise InputError(f"{label} must be >= 1, got {value}")
    if options.size is not None and options.size > MAX_SIZE:
        raise InputError(f"--size must be at most {MAX_SIZE}, got {options.size}")
    if options.size is not None and options.maps is not None:
        from ..core.memory import available_bytes, format_size

        need, available = options.maps * options.size ** 2 * 3, available_bytes()
        if available is not None and need > available:
            raise InputError(f"--maps {options.maps} of {options.size}x{options.size} need about "
                             f"{format_size(need)}; {format_size(available)} is available")
    if not 0 <= options.tasks_per_map <= MAX_TASKS_PER_MAP:
        raise InputError(f"--tasks-per-map must be in 0..{MAX_TASKS_PER_MAP}, got {options.tasks_per_map}")
    if options.translation_step < 1:
        raise InputError(f"--translation-step must be >= 1, got {options.translation_step}")
    if options.min_distance < 0:
        raise InputError(f"--min-distance must be >= 0, got {options.min_distance}")
    for label, value in (("--min-fraction", options.min_fraction), ("--min-connected", options.min_connected)):
        if not 0 <= value <= 1:
            raise InputError(f"{label} must be in [0, 1], got {value}")
    if not 0 <= options.seed < 2 ** 63:
        raise InputError(f"--seed must be an integer >= 0, got {options.seed}")
    if options.split_fractions is not None:
        fractions = options.split_fractions
        if len(fractions) != 3 or min(fractions) < 0 or not np.isclose(sum(fractions), 1.0):
            raise InputError(f"split fractions must be three numbers >= 0 adding up to 1, got {fractions}")
    if not 0 <= options.min_obstacles <= options.max_obstacles <= 1:
        raise InputError(f"obstacle fraction bounds must satisfy 0 <= min <= max <= 1, "
                         f"got {options.min_obstacles}, {options.max_obstacles}")


def copies_per_original(options: PrepareOptions, n_originals: int, default_copies: int, *,
                        originals_option: bool = False) -> int:
    """How many augmented copies each original needs for ``--maps`` (the
    builder's ``default_copies`` when ``--maps`` is not given);
    ``originals_option``: ``--originals`` sets ``n_originals`` for this
    data set, and a refusal says so."""
    if options.maps is None:
        return default_copies
    total = options.maps
    if total % n_originals:
        if not originals_option:
            raise InputError(f"--maps {total} is not a multiple of the {n_originals} originals; "
                             "every original gets the same number of copies")
        fits = math.gcd(total, n_originals)  # a count of originals --maps is a multiple of
        given = (f"--originals {n_originals}" if options.originals is not None
                 else f"the {n_originals} originals (the default of --originals)")
        advice = "e.g." if options.originals is not None else "give --originals too, e.g."
        raise InputError(f"--maps {total} is not a multiple of {given}; every original gets the same number "
                         f"of copies: {advice} --originals {fits}")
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
    from .locate import locate_source

    return locate_source(name, source, what)


# --- MP family ----------------------------------------------------------------------------

def _mp_originals(source: Path, types: tuple[str, ...], per_split: dict[str, int],
                  size: int, bars) -> tuple[dict, dict, str]:
    """The first maps of each type and split, ``per_split[split]`` in all,
    spread evenly over ``types``: from the PNG originals at any size, or
    from Neural A*'s npz files at their 32×32 (the same maps). Returns the
    maps, their origin ids and how the ids are made."""
    from .mp_original import MP_TYPES, is_mp_originals, mp_png_paths, read_mp_originals
    from .neural_astar import is_neural_astar_folder, neural_astar_path, read_neural_astar

    from_pngs = is_mp_originals(source)
    if not from_pngs and not is_neural_astar_folder(source):
        raise InputError(f"{source} is not the MP originals folder (<type>/train/<id>.png, 201x201) "
                         "nor Neural A*'s MP npz files; e.g. ../shared/data/mpd_original")
    if not from_pngs and size != 32:
        raise InputError(f"{source} holds Neural A*'s 32x32 maps; use --size 32, or the 201x201 "
                         f"originals (mpd_original) for {size}x{size}")
    maps, origin = {}, {}
    offset = 0  # the next split's extra maps go to the types after this split's
    for split in SPLITS:
        counts = dict(zip(types, spread(per_split[split], len(types), offset=offset)))
        offset += per_split[split] % len(types)
        if from_pngs:
            picked, ids = [], []
            for kind, count in counts.items():
                paths = mp_png_paths(source, kind, split)
                if len(paths) < count:
                    raise InputError(f"{source}/{kind}: needs {count} {split} PNGs, found {len(paths)}")
                picked += paths[:count]
                ids += [MP_TYPES.index(kind) * 100000 + _png_id(path) for path in paths[:count]]
            maps[split] = read_mp_originals(picked, size, bars.step(f"reading {split} PNGs", len(picked)))
        else:
            advance = bars.step(f"reading {split} npz", total=len(types))
            parts, ids = [], []
            for kind, count in counts.items():
                path = neural_astar_path(source, kind)
                found = read_neural_astar(path, split).maps
                if len(found) < count or found.shape[1:] != (32, 32):
                    raise InputError(f"{path}: needs {count} {split} maps of 32x32, "
                                     f"found {len(found)} of {found.shape[1:]}")
                parts.append(found[:count])
                ids += [MP_TYPES.index(kind) * 100000 + position for position in range(count)]
                advance(1)
            maps[split] = np.concatenate(parts)
        origin[split] = np.asarray(ids, dtype=np.int64)
    encoding = "PNG id" if from_pngs else "position in the npz split (= rank of the PNG id)"
    return maps, origin, f"type_index * 100000 + {encoding}; type order {','.join(MP_TYPES)}"


def _png_id(path: Path) -> int:
    try:
        return int(path.stem)
    except ValueError:
        raise InputError(f"{path}: MP PNG names are numbers, like 17.png") from None


def _mp_family(name: str, source, options: PrepareOptions, bars, *, types: tuple[str, ...],
               copies: int, mirrors: bool) -> Originals:
    """MP and BF: originals from MP's own split folders, all rotated (and for
    BF mirrored), translated to reach the paper's counts."""
    from .mp_original import MP_TYPES

    source = _need_folder(source, name, "the MP originals, <type>/{train,validation,test}/<id>.png")
    types = options.kinds or types
    unknown = [kind for kind in types if kind not in MP_TYPES]
    if unknown:
        raise InputError(f"unknown MP type {unknown[0]!r}; use some of {', '.join(MP_TYPES)}")
    n_originals = options.originals or 1000
    copies = copies_per_original(options, n_originals, copies, originals_option=True)
    per_split = split_counts(n_originals, options.split_fractions or (0.8, 0.1, 0.1))
    maps, origin, encoding = _mp_originals(source, types, per_split, options.size or 64, bars)
    return Originals(maps, origin, source=f"MP maps (mohakbhardwaj/motion_planning_datasets) "
                     f"from {source}, types {','.join(types)}",
                     copies=copies,
                     rotations=True if options.rotations is None else options.rotations,
                     mirrors=mirrors if options.mirrors is None else options.mirrors,
                     notes={"origin_id": encoding})


def build_mp(source, options: PrepareOptions, bars) -> Originals:
    from .mp_original import MP_TYPES

    return _mp_family("mp", source, options, bars, types=MP_TYPES, copies=36, mirrors=False)


def build_bf(source, options: PrepareOptions, bars) -> Originals:
    return _mp_family("bf", source, options, bars, types=("bugtrap_forest",), copies=64, mirrors=True)


def _mp_tile_pool(source: Path, split: str, bars) -> tuple[np.ndarray, np.ndarray]:
    """All 32×32 MP maps of one split, all 8 types, from Neural A*'s npz files
    or from the originals (resized the same way: identical maps); ids are
    type_index * 100000 + position in the split."""
    from .mp_original import MP_TYPES, is_mp_originals, mp_png_paths, read_mp_originals
    from .neural_astar import is_neural_astar_folder, neural_astar_path, read_neural_astar

    pools, ids = [], []
    if is_neural_astar_folder(source):
        advance = bars.step(f"reading {split} npz", total=len(MP_TYPES))
        for number, kind in enumerate(MP_TYPES):
            maps = read_neural_astar(neural_astar_path(source, kind), split).maps
            if maps.shape[1:] != (32, 32):
                raise InputError(f"{neural_astar_path(source, kind)}: maps are {maps.shape[1:]}, "
                                 "tiles must be 32x32")
            pools.append(maps)
            ids.append(number * 100000 + np.arange(len(maps)))
            advance(1)
    elif is_mp_originals(source):
        paths = {kind: mp_png_paths(source, kind, split) for kind in MP_TYPES}
        advance = bars.step(f"reading {split} PNGs", total=sum(map(len, paths.values())))
        for number, kind in enumerate(MP_TYPES):
            pools.append(read_mp_originals(paths[kind], 32, advance))
            ids.append(number * 100000 + np.arange(len(paths[kind])))
    else:
        raise InputError(f"{source}: neither Neural A*'s MP npz files (*_032_moore_c8.npz) nor "
                         "the MP originals (<type>/train/<id>.png); prepare tmp needs one of them")
    return np.concatenate(pools), np.concatenate(ids)


def build_tmp(source, options: PrepareOptions, bars) -> Originals:
    from .transpath import tile_2x2

    source = _need_folder(source, "tmp", "Neural A*'s MP npz files or the MP originals")
    if options.size not in (None, 64):
        raise InputError(f"TMP maps are 2x2 tiles of 32x32 maps, so 64x64; got --size {options.size}")
    n_originals = options.originals or 4000
    copies = copies_per_original(options, n_originals, 16, originals_option=True)
    per_split = split_counts(n_originals, options.split_fractions or (0.8, 0.1, 0.1))
    rng = np.random.default_rng([options.seed, 2])
    maps, origin, tiles = {}, {}, {}
    first_id = 0
    for split in SPLITS:
        if per_split[split] == 0:
            continue
        pool, pool_ids = _mp_tile_pool(source, split, bars)
        if len(pool) < 4:
            raise InputError(f"{source}: only {len(pool)} {split} maps; a tile needs 4")
        picks = np.stack([rng.choice(len(pool), 4, replace=False) for _ in range(per_split[split])])
        maps[split] = np.stack([tile_2x2(pool[pick]) for pick in picks])
        tiles[split] = pool_ids[picks]
        origin[split] = first_id + np.arange(per_split[split])
        first_id += per_split[split]
    return Originals(maps, origin, source=f"TransPath-style Tiled MP: 2x2 tiles of 32x32 MP maps "
                     f"of the same split, from {source}",
                     copies=copies,
                     rotations=True if options.rotations is None else options.rotations,
                     mirrors=True if options.mirrors is None else options.mirrors,
                     extras={"tiles": tiles},
                     notes={"origin_id": "index of the tiled original (all splits counted in order)",
                            "tiles": "per map: ids of its top-left, top-right, bottom-left, "
                                     "bottom-right tiles, type_index * 100000 + position in the "
                                     "split; each tile flipped upside down as in TransPath"})


def _crops(name: str, label: str, source, options: PrepareOptions, bars) -> Originals:
    """City / Game: 64×64 crops of MovingAI maps; whole source maps go to one
    split (crops of one map overlap), by default all to test."""
    from ..io.maps import read_movingai_map
    from .movingai import map_files, random_crops

    source = _need_folder(source, name, f"a folder of MovingAI {label} .map files")
    files = map_files(source)
    advance = bars.step("reading .map files", total=len(files))
    grids = []
    for path in files:
        grids.append(read_movingai_map(str(path)))
        advance(1)
    size = options.size or 64
    fractions = options.split_fractions or (0.0, 0.0, 1.0)
    n_crops = options.originals or 1000
    copies = copies_per_original(options, n_crops, 1, originals_option=True)
    rng = np.random.default_rng([options.seed, 3])
    crop_counts = split_counts(n_crops, fractions)
    used = [split for split in SPLITS if crop_counts[split]]
    if len(used) > 1 and len(files) < len(used):
        raise InputError(f"{source}: {len(files)} .map file(s) cannot fill {len(used)} splits without "
                         "leakage; use --splits 0,0,1 or add maps")
    file_split = _assign(len(files), fractions, rng, at_least_one=used)
    maps, origin = {}, {}
    for split in used:
        members = np.flatnonzero(file_split == SPLITS.index(split))
        crops, which = random_crops([grids[i] for i in members], crop_counts[split], size, rng,
                                    min_obstacles=options.min_obstacles,
                                    max_obstacles=options.max_obstacles,
                                    min_connected=options.min_connected,
                                    progress=bars.step(f"cropping {split}", total=crop_counts[split]))
        maps[split], origin[split] = crops, members[which]
    return Originals(maps, origin, source=f"{size}x{size} crops of MovingAI {label} maps from {source}",
                     copies=copies,
                     rotations=bool(options.rotations), mirrors=bool(options.mirrors),
                     notes={"origin_id": "index of the source .map file in source_files",
                            "source_files": [str(path.relative_to(source)) if path != source else path.name
                                             for path in files]})


def _assign(count: int, fractions, rng: np.random.Generator, at_least_one=()) -> np.ndarray:
    """Split number (0 train, 1 val, 2 test) of each of ``count`` items, by a
    seeded shuffle; every split in ``at_least_one`` gets an item if it can."""
    counts = split_counts(count, fractions)
    for split in at_least_one:
        if counts[split] == 0:
            donor = max(counts, key=counts.get)
            if counts[donor] > 1:
                counts[donor] -= 1
                counts[split] = 1
    order = rng.permutation(count)
    assignment = np.empty(count, dtype=np.int64)
    start = 0
    for number, split in enumerate(SPLITS):
        assignment[order[start:start + counts[split]]] = number
        start += counts[split]
    return assignment


def build_city(source, options: PrepareOptions, bars) -> Originals:
    return _crops("city", "street (city)", source, options, bars)


def build_game(source, options: PrepareOptions, bars) -> Originals:
    return _crops("game", "game", source, options, bars)


def _by_split(maps: np.ndarray, options: PrepareOptions, rng, tasks: np.ndarray | None = None):
    """Split whole originals by ``--splits`` (default 0.8, 0.1, 0.1); tasks
    (column 0 = map index) follow their maps and are renumbered."""
    assignment = _assign(len(maps), options.split_fractions or (0.8, 0.1, 0.1), rng)
    by_map, by_origin, by_task = {}, {}, {}
    for number, split in enumerate(SPLITS):
        members = np.flatnonzero(assignment == number)
        if len(members) == 0:
            continue
        by_map[split], by_origin[split] = maps[members], members
        if tasks is not None:
            renumber = np.full(len(maps), -1)
            renumber[members] = np.arange(len(members))
            kept = tasks[renumber[tasks[:, 0]] >= 0].copy()
            kept[:, 0] = renumber[kept[:, 0]]
            by_task[split] = kept
    return by_map, by_origin, (by_task if tasks is not None else None)


def build_synthetic(source, options: PrepareOptions, bars) -> Originals:
    from .synthetic import ALL_SYNTHETIC_KINDS, SYNTHETIC_KINDS, synthetic_map

    kinds = options.kinds or SYNTHETIC_KINDS
    if "all" in kinds:  # --kinds all: every kind, old and new
        kinds = tuple(dict.fromkeys(ALL_SYNTHETIC_KINDS + tuple(k for k in kinds if k != "all")))
    unknown = [kind for kind in kinds if kind not in ALL_SYNTHETIC_KINDS]
    if unknown:
        raise InputError(f"unknown synthetic kind {unknown[0]!r}; use some of {', '.join(ALL_SYNTHETIC_KINDS)} or all")
    size = options.size or 64
    n_originals = options.originals or 1000
    copies = copies_per_original(options, n_originals, 1, originals_option=True)
    rng = np.random.default_rng([options.seed, 4])
    advance = bars.step("generating maps", total=n_originals)
    maps = np.empty((n_originals, size, size), dtype=np.uint8)
    for index in range(n_originals):
        maps[index] = synthetic_map(kinds[index % len(kinds)], size, size, rng=rng)
        advance(1)
    by_map, by_origin, _ = _by_split(maps, options, rng)
    return Originals(by_map, by_origin, source=f"synthetic: vikpath generator, kinds {','.join(kinds)}",
                     synthetic=True, copies=copies,
                     rotations=copies > 1 if options.rotations is None else options.rotations,
                     mirrors=copies > 1 if options.mirrors is None else options.mirrors,
                     notes={"origin_id": "index of the generated original"})


def build_transpath(source, options: PrepareOptions, bars) -> Originals:
    """TransPath's own data: its split folders (maps, starts, goals .npy) as
    they are, or a folder of its XML examples (maps de-duplicated, all to test)."""
    from .transpath import SPLIT_FOLDERS, is_transpath_layout, read_transpath_split, read_transpath_xml

    source = _need_folder(source, "transpath", "TransPath_data/ with train/val/test/maps.npy, "
                                               "or a folder of its XML files")
    if is_transpath_layout(source):
        maps, origin, tasks = {}, {}, {}
        first = 0
        for split in SPLIT_FOLDERS:
            if not (source / split).is_dir():
                continue
            advance = bars.step(f"reading {split}", total=1)
            maps[split], tasks[split] = read_transpath_split(source / split)
            origin[split] = first + np.arange(len(maps[split]))
            first += len(maps[split])
            advance(1)
        description = f"TransPath data set layout (maps/starts/goals.npy) from {source}"
    else:
        files = sorted(source.glob("*.xml")) if source.is_dir() else [source]
        if not files:
            raise InputError(f"{source}: neither TransPath's data layout (train/maps.npy) nor XML files")
        advance = bars.step("reading XML", total=len(files))
        grids, rows = [], []
        for path in files:
            sample = read_transpath_xml(path)
            for index, grid in enumerate(grids):  # noqa: B007 (index is the match after the break)
                if np.array_equal(grid, sample.occupancy):
                    break
            else:
                index = len(grids)
                grids.append(sample.occupancy)
            if grids[index].shape != grids[0].shape:
                raise InputError(f"{path}: map is {sample.occupancy.shape}, {files[0]} is {grids[0].shape}")
            task = (index, *sample.start, *sample.goal)
            if task not in rows:
                rows.append(task)
            advance(1)
        maps, origin = {"test": np.stack(grids)}, {"test": np.arange(len(grids))}
        tasks = {"test": np.asarray(rows, dtype=np.int32)}
        description = f"TransPath XML examples from {source}"
    return Originals(maps, origin, source=description, tasks=tasks,
                     copies=copies_per_original(options, sum(len(m) for m in maps.values()), 1),
                     rotations=bool(options.rotations), mirrors=bool(options.mirrors),
                     notes={"origin_id": "index of the source sample (all splits counted in order)"})


def build_files(source, options: PrepareOptions, bars) -> Originals:
    """Plain files: a folder of images, an .npy stack, same-sized MovingAI
    .map files (tasks from their .scen files when there are any), or
    same-sized ROS maps (.yaml + image, unknown cells as obstacles)."""
    from ..io.maps import ROS_SUFFIXES, read_movingai_map
    from ..io.rosmap import read_ros_map
    from .images import image_files, read_image_folder, read_npy_stack, ros_map_files
    from .movingai import map_files, read_movingai_scen, scenario_tasks

    source = _need_folder(source, "files", "a folder of images, .map or ROS .yaml files, or an .npy stack")
    rng = np.random.default_rng([options.seed, 5])
    tasks = None
    if source.is_file() and source.suffix.lower() == ".npy":
        maps, description = read_npy_stack(source), f"map stack {source}"
    elif source.suffix.lower() == ".map" or (source.is_dir() and any(source.rglob("*.map"))):
        files = map_files(source)
        maps = _same_size(files, lambda path: read_movingai_map(str(path)),
                          bars.step("reading .map files", total=len(files)),
                          "need 'prepare city' or 'prepare game' (crops)")
        scen_files = sorted(Path(source).rglob("*.scen")) if source.is_dir() else []
        if scen_files:
            index_of = {path.name: number for number, path in enumerate(files)}
            found = []
            for scen in scen_files:
                for name, group in _group_by_map(read_movingai_scen(scen)).items():
                    if Path(name).name not in index_of:
                        raise InputError(f"{scen}: its tasks are for {name}, which is not among the .map files")
                    number = index_of[Path(name).name]
                    found.append(scenario_tasks(group, maps[number], number, scen))
            if not found:
                raise InputError(f"{source}: its .scen files hold no tasks")
            tasks = np.concatenate(found)
        description = f"MovingAI maps from {source}" + (" with .scen tasks" if scen_files else "")
    elif source.suffix.lower() in ROS_SUFFIXES or (source.is_dir() and ros_map_files(source, required=False)):
        # before the image folder: a ROS map's PGM must be read through its YAML
        # (negate, thresholds, unknown), not as a plain picture
        files = ros_map_files(source)
        maps = _same_size(files, lambda path: read_ros_map(path).occupancy("obstacle"),
                          bars.step("reading ROS maps", total=len(files)),
                          "cannot share one store; prepare one at a time (--from MAP.yaml)")
        description = f"ROS maps from {source} (unknown cells as obstacles)"
    elif source.is_dir():
        _, maps = read_image_folder(source, bars.step("reading images", total=len(image_files(source))))
        description = f"images from {source}"
    else:
        raise InputError(f"{source}: not a folder or an .npy file")
    by_map, by_origin, by_task = _by_split(maps, options, rng, tasks)
    return Originals(by_map, by_origin, source=description, tasks=by_task,
                     copies=copies_per_original(options, len(maps), 1),
                     rotations=bool(options.rotations), mirrors=bool(options.mirrors),
                     notes={"origin_id": "index of the source map (sorted file order)"})


def _same_size(files: list[Path], read, advance, hint: str) -> np.ndarray:
    """``read(path)`` for every file, stacked; maps of different sizes are an
    :class:`InputError` ending with ``hint``."""
    grids = []
    for path in files:
        grid = read(path)
        if grids and grid.shape != grids[0].shape:
            raise InputError(f"{path}: {grid.shape[1]}x{grid.shape[0]}, but {files[0]} is "
                             f"{grids[0].shape[1]}x{grids[0].shape[0]}; maps of different sizes {hint}")
        grids.append(grid)
        advance(1)
    return np.stack(grids)


def _group_by_map(scenarios) -> dict:
    groups: dict = {}
    for scenario in scenarios:
        groups.setdefault(scenario.map_name, []).append(scenario)
    return groups


BUILDERS = {"mp": build_mp, "bf": build_bf, "tmp": build_tmp, "city": build_city,
            "game": build_game, "transpath": build_transpath, "files": build_files,
            "synthetic": build_synthetic}
