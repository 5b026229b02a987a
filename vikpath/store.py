"""The HDF5 layout shared by every command (documented in docs/formats.md).

A *map store* has root groups ``train``, ``val``, ``test`` (any subset), each
with ``maps`` (N, H, W) uint8, 1 = obstacle, and ``tasks`` (K, 5) int32 with
columns map_index, start_x, start_y, goal_x, goal_y. A *P store* (from
``vikpath probmap``) mirrors the groups with ``P`` (N, H, W) float32 in [0, 1].
Root attributes: ``format`` and ``format_version``, and whatever settings the
writer records (source, seed, command, vikpath version).

Files are written to a temporary name beside the target and renamed into
place, so an interrupted run never leaves a half-written file.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .errors import InputError

MAP_FORMAT = "vikpath-maps"
PROB_FORMAT = "vikpath-probmaps"
FORMAT_VERSION = 1
SPLITS = ("train", "val", "test")
TASK_COLUMNS = ("map_index", "start_x", "start_y", "goal_x", "goal_y")


def file_sha256(path: str | os.PathLike) -> str:
    """The SHA-256 of a file's bytes, as hex (outputs record their inputs by it)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while block := handle.read(1 << 20):
            digest.update(block)
    return digest.hexdigest()


@contextmanager
def atomic_path(target: str | os.PathLike):
    """Yield a temporary path beside ``target``; rename it onto ``target`` on
    success, delete it on failure."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp makes the file private (0600); give it the usual permissions
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _open(path: str | os.PathLike, expected_format: str):
    import h5py

    try:
        handle = h5py.File(path, "r")
    except FileNotFoundError:
        raise InputError(f"no such file: {path}") from None
    except OSError as error:
        raise InputError(f"cannot read {path} as HDF5: {error}") from None
    found = handle.attrs.get("format")
    if isinstance(found, bytes):
        found = found.decode()
    if found != expected_format:
        handle.close()
        raise InputError(f"{path} is not a {expected_format} file (format attribute: {found!r})")
    return handle


def _dataset(handle, path, split: str, name: str):
    if split not in handle:
        have = [s for s in SPLITS if s in handle]
        raise InputError(f"{path} has no split {split!r} (it has: {', '.join(have) or 'none'})")
    group = handle[split]
    if name not in group:
        raise InputError(f"{path}: split {split!r} has no {name!r} dataset")
    return group[name]


def _read_one(path, expected_format: str, split: str, index: int, name: str) -> np.ndarray:
    with _open(path, expected_format) as handle:
        data = _dataset(handle, path, split, name)
        if not 0 <= index < data.shape[0]:
            raise InputError(f"{path}: index {index} out of range for split {split!r} "
                             f"(it holds {data.shape[0]} {name})")
        return data[index]


def read_map(path, split: str, index: int) -> np.ndarray:
    """One occupancy map (H, W) uint8 from a map store."""
    return _read_one(path, MAP_FORMAT, split, index, "maps")


def read_prob_map(path, split: str, index: int) -> np.ndarray:
    """One P field (H, W) float from a P store."""
    return _read_one(path, PROB_FORMAT, split, index, "P")


def read_maps(path, split: str) -> np.ndarray:
    """All maps of a split, (N, H, W) uint8."""
    with _open(path, MAP_FORMAT) as handle:
        return _dataset(handle, path, split, "maps")[...]


def read_prob_maps(path, split: str) -> np.ndarray:
    """All P fields of a split, (N, H, W) float32, from a P store."""
    with _open(path, PROB_FORMAT) as handle:
        return _dataset(handle, path, split, "P")[...]


def read_tasks(path, split: str) -> np.ndarray:
    """All tasks of a split, (K, 5) int32 (see :data:`TASK_COLUMNS`)."""
    with _open(path, MAP_FORMAT) as handle:
        return _dataset(handle, path, split, "tasks")[...]


MAPS_PER_CHUNK_BYTES = 1 << 20  # about 1 MiB of maps per chunk: whole-split reads stay fast


def _chunks(array: np.ndarray) -> tuple[int, ...] | None:
    """Chunk shape: whole maps, as many as fit in about 1 MiB (reading 36,000
    64×64 maps then touches ~150 chunks instead of 36,000)."""
    if array.size == 0:
        return None
    row_bytes = max(1, array[0].nbytes)
    rows = int(min(len(array), max(1, MAPS_PER_CHUNK_BYTES // row_bytes)))
    return (rows,) + array.shape[1:]


def _attribute(value):
    """HDF5 attributes take strings and numbers; anything else is stored as JSON."""
    import json

    if isinstance(value, (str, bool, int, float, np.integer, np.floating)):
        return value
    return json.dumps(value, sort_keys=True, default=str)


def _write(path, file_format: str, splits: dict, attrs: dict, *, compress: bool = True) -> None:
    import h5py

    with atomic_path(path) as tmp:
        # track_times=False: no timestamps, so the same input gives the same bytes
        with h5py.File(tmp, "w", track_order=True) as handle:
            handle.attrs["format"] = file_format
            handle.attrs["format_version"] = FORMAT_VERSION
            for key, value in attrs.items():
                handle.attrs[key] = _attribute(value)
            for split, datasets in splits.items():
                if split not in SPLITS:
                    raise ValueError(f"unknown split {split!r}; use one of {SPLITS}")
                group = handle.create_group(split)
                for name, array in datasets.items():
                    array = np.asarray(array)
                    chunks = _chunks(array)
                    compressed = compress and bool(chunks)
                    group.create_dataset(name, data=array, chunks=chunks, track_times=False,
                                         compression="gzip" if compressed else None,
                                         compression_opts=4 if compressed else None,
                                         shuffle=compressed and array.dtype.itemsize > 1)


def read_attributes(path) -> dict:
    """The root attributes of a map or P store (strings decoded)."""
    import h5py

    try:
        with h5py.File(path, "r") as handle:
            return {key: (value.decode() if isinstance(value, bytes) else value)
                    for key, value in handle.attrs.items()}
    except FileNotFoundError:
        raise InputError(f"no such file: {path}") from None
    except OSError as error:
        raise InputError(f"cannot read {path} as HDF5: {error}") from None


def write_map_store(path, splits: dict[str, dict[str, np.ndarray]], *, attrs: dict | None = None) -> None:
    """Write ``{split: {"maps": (N, H, W), "tasks": (K, 5)}}`` atomically.

    A split may also hold per-map integer arrays with one row per map, such
    as ``origin`` (N,): which original each map is an augmented copy of (see
    docs/formats.md).
    """
    prepared = {}
    for split, content in splits.items():
        maps = np.asarray(content["maps"])
        if maps.ndim != 3:
            raise ValueError(f"maps of split {split!r} must be (N, H, W), got {maps.shape}")
        tasks = np.asarray(content.get("tasks", np.zeros((0, 5))), dtype=np.int32).reshape(-1, 5)
        prepared[split] = {"maps": (maps != 0).astype(np.uint8), "tasks": tasks}
        for name, extra in content.items():
            if name in ("maps", "tasks"):
                continue
            extra = np.asarray(extra, dtype=np.int64)
            if extra.shape[:1] != (len(maps),):
                raise ValueError(f"{name} of split {split!r} must have one row per map "
                                 f"({len(maps)}), got shape {extra.shape}")
            prepared[split][name] = extra
    _write(path, MAP_FORMAT, prepared, attrs or {})


def write_prob_store(path, splits: dict[str, np.ndarray], *, attrs: dict | None = None,
                     compress: bool = False) -> None:
    """Write ``{split: P (N, H, W)}`` atomically, as float32.

    Uncompressed unless ``compress``: P's float32 noise shrinks by only
    about a third under gzip (2,048 64x64 maps: 33 MB raw, 22 MB gzip),
    and gzip took 0.7-1.1 s of a 2,048-map ``vikpath probmap`` against
    0.04 s raw. Readers do not care either way (HDF5 records the filter)."""
    prepared = {split: {"P": np.asarray(field, dtype=np.float32)} for split, field in splits.items()}
    _write(path, PROB_FORMAT, prepared, attrs or {}, compress=compress)
