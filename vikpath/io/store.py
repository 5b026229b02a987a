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
import re
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..core.errors import InputError, one_line
from ..core.numbers import is_integer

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


#: A temporary file's name: ``.<target name>.vikpath-<pid>-<random>.tmp``
#: beside the target, so that a run can tell its own from one a killed run left.
_TEMP_PATTERN = re.compile(r"\.(?P<name>.+)\.vikpath-(?P<pid>[0-9]+)-[a-z0-9_]+\.tmp")


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # someone else's process, or we cannot tell: leave its file alone
    return True


def remove_stale_temps(target: str | os.PathLike) -> list[Path]:
    """Delete the temporary files that runs killed while writing ``target``
    left beside it (their process is gone); the paths removed."""
    target = Path(target)
    removed = []
    try:
        candidates = list(target.parent.glob(f".{glob_escape(target.name)}.vikpath-*.tmp"))
    except OSError:
        return removed
    for candidate in candidates:
        match = _TEMP_PATTERN.fullmatch(candidate.name)
        if match and match["name"] == target.name and not _process_alive(int(match["pid"])):
            try:
                candidate.unlink()
                removed.append(candidate)
            except OSError:
                pass
    return removed


def glob_escape(name: str) -> str:
    """``name`` with glob's special characters taken literally."""
    return re.sub(r"([*?\[])", r"[\1]", name)


def _write_error(target: Path, error: OSError) -> InputError:
    """An error writing ``target`` (or its temporary file), naming ``target``."""
    if isinstance(error, FileExistsError) or (target.parent.exists() and not target.parent.is_dir()):
        return InputError(f"cannot write {target}: {target.parent} is not a folder")
    reason = error.strerror or one_line(error)
    return InputError(f"cannot write {target}: {reason}")


def _check_replaceable(target: Path) -> None:
    """An output may replace a regular file, not a folder, a device or a pipe
    (as root, renaming onto /dev/full would replace the device itself)."""
    if target.is_dir():
        raise InputError(f"cannot write {target}: it is a folder")
    if target.exists() and not target.is_file():
        raise InputError(f"cannot write {target}: it exists and is not a regular file")


def _temp_beside(target: Path) -> str:
    """A new empty temporary file beside ``target`` (its folder made), named
    as :data:`_TEMP_PATTERN` says; an error names ``target``."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.vikpath-{os.getpid()}-", suffix=".tmp",
                                   dir=target.parent)
        os.close(fd)
    except OSError as error:
        raise _write_error(target, error) from None
    return tmp


def check_writable(target: str | os.PathLike) -> None:
    """Refuse at once an output that could not be written at the end of a
    long run: its folder is not writable, or it is a folder or a device."""
    target = Path(target)
    _check_replaceable(target)
    os.unlink(_temp_beside(target))


@contextmanager
def atomic_path(target: str | os.PathLike):
    """Yield a temporary path beside ``target``; rename it onto ``target`` on
    success, delete it on failure. Temporary files that killed runs left for
    the same target are removed first; an error writing either file is an
    :class:`InputError` naming ``target``."""
    target = Path(target)
    _check_replaceable(target)
    remove_stale_temps(target)
    tmp = _temp_beside(target)
    try:
        yield Path(tmp)
        # mkstemp makes the file private (0600); give it the usual permissions
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except OSError as error:
        Path(tmp).unlink(missing_ok=True)
        if error.filename in (None, tmp, str(target)) or str(error.filename) == str(target):
            raise _write_error(target, error) from None
        raise
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


# --- reading ------------------------------------------------------------------------------
#
# Every read goes through open_store and StoreReader: a damaged file (a store
# left by a killed run, a truncated copy, a flipped bit), a file of another
# kind, or a dataset of the wrong kind, shape, dtype or values is an
# InputError naming the file and the dataset, never an h5py, numpy or Python
# error from deep inside.

#: What each dataset must be: its number of dimensions, the dtype kinds it
#: may have (b bool, i int, u unsigned, f float), and words for messages.
DATASET_RULES = {
    "maps": (3, "biu", "(N, H, W) maps of 0/1"),
    "P": (3, "f", "(N, H, W) P fields of floats in [0, 1]"),
    "tasks": (2, "iu", f"(K, 5) integer tasks ({', '.join(TASK_COLUMNS)})"),
}


def _reason(error: BaseException) -> str:
    """A library error's message, on one line (h5py's can span several)."""
    text = one_line(error)
    return text or type(error).__name__


@contextmanager
def _guarded(path, what: str):
    """Turn what h5py (and numpy under it) raises while reading ``what`` of
    ``path`` into an :class:`InputError` naming both."""
    try:
        yield
    except InputError:
        raise
    except (OSError, KeyError, RuntimeError, ValueError, TypeError, IndexError, AttributeError) as error:
        raise InputError(f"{path}: cannot read {what}: {_reason(error)} (a damaged or foreign file?)") from None


def _text_attribute(value):
    """An attribute as Python: strings decoded (bytes that are not UTF-8 kept
    readable as escapes), numpy scalars as Python numbers."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "backslashreplace")
    if isinstance(value, np.generic):
        return value.item()
    return value


class StoreReader:
    """An open map or P store whose reads are checked (see :data:`DATASET_RULES`)."""

    def __init__(self, handle, path) -> None:
        self.handle = handle
        self.path = path

    def splits(self) -> list[str]:
        """The splits the file holds, in train, val, test order."""
        import h5py

        with _guarded(self.path, "its splits"):
            found = [split for split in SPLITS if split in self.handle]
            for split in found:
                if not isinstance(self.handle.get(split), h5py.Group):
                    raise InputError(f"{self.path}: {split!r} is not a group of datasets")
            return found

    def _group(self, split: str):
        """The h5py group of ``split`` (call inside :func:`_guarded`)."""
        import h5py

        group = self.handle.get(split)
        if group is None:
            raise InputError(f"{self.path} has no split {split!r} (it has: {', '.join(self.splits()) or 'none'})")
        if not isinstance(group, h5py.Group):
            raise InputError(f"{self.path}: {split!r} is not a group of datasets")
        return group

    def names(self, split: str) -> dict[str, tuple]:
        """The datasets of ``split`` and their shapes."""
        import h5py

        with _guarded(self.path, f"split {split!r}"):
            return {name: item.shape for name, item in self._group(split).items() if isinstance(item, h5py.Dataset)}

    def dataset(self, split: str, name: str):
        """The h5py dataset ``split/name``, checked for kind, shape and dtype."""
        import h5py

        with _guarded(self.path, f"{split}/{name}"):
            data = self._group(split).get(name)
            if data is None:
                raise InputError(f"{self.path}: split {split!r} has no {name!r} dataset")
            if not isinstance(data, h5py.Dataset):
                raise InputError(f"{self.path}: {split}/{name} is not a dataset")
            ndim, kinds, words = DATASET_RULES[name]
            if data.ndim != ndim or data.dtype.kind not in kinds:
                raise InputError(f"{self.path}: {split}/{name} holds shape {data.shape} of {data.dtype}; "
                                 f"expected {words}")
            if name == "tasks" and data.shape[1] != len(TASK_COLUMNS):
                raise InputError(f"{self.path}: {split}/tasks has {data.shape[1]} columns; expected "
                                 f"{len(TASK_COLUMNS)} ({', '.join(TASK_COLUMNS)})")
            if name != "tasks" and 0 in data.shape[1:]:
                raise InputError(f"{self.path}: {split}/{name} holds empty maps (shape {data.shape})")
            return data

    def read(self, split: str, name: str, index: int | None = None) -> np.ndarray:
        """``split/name`` whole, or its item ``index``, with its values checked."""
        data = self.dataset(split, name)
        with _guarded(self.path, f"{split}/{name}"):
            if index is None:
                values = data[...]
            else:
                if not 0 <= index < data.shape[0]:
                    raise InputError(f"{self.path}: index {index} out of range for split {split!r} "
                                     f"(it holds {data.shape[0]} {name})")
                values = data[index]
        _check_values(values, f"{self.path}: {split}/{name}" + ("" if index is None else f"[{index}]"), name)
        if name == "tasks":
            self._check_tasks(values, split)
        return values

    def _check_tasks(self, tasks: np.ndarray, split: str) -> None:
        """Tasks name maps and cells that exist (when the split has maps)."""
        with _guarded(self.path, f"{split}/maps"):
            if not len(tasks) or "maps" not in self.handle[split]:
                return
        n_maps, height, width = self.dataset(split, "maps").shape
        limits = np.array([n_maps, width, height, width, height])
        bad = (tasks < 0) | (tasks >= limits)
        if bad.any():
            row, column = np.argwhere(bad)[0]
            raise InputError(f"{self.path}: {split}/tasks row {row}: {TASK_COLUMNS[column]} "
                             f"{tasks[row, column]} is outside 0..{limits[column] - 1}")


def _check_values(values: np.ndarray, where: str, name: str) -> None:
    if name == "maps" and values.dtype.kind != "b" and values.size:
        if values.min() < 0 or values.max() > 1:
            raise InputError(f"{where} holds values other than 0 (free) and 1 (obstacle), "
                             f"e.g. {values.max() if values.max() > 1 else values.min()}")
    if name == "P":
        check_prob_field(values, where)


def check_prob_field(values: np.ndarray, where: str) -> np.ndarray:
    """``values``, P read from a file (a P store's, or ``--cost P.npy``),
    or an :class:`InputError` starting with ``where``: floats (not the ints
    or bools of a map given by mistake), finite, in [0, 1]."""
    kinds, words = DATASET_RULES["P"][1], "P fields of floats in [0, 1]"
    if values.dtype.kind not in kinds:
        raise InputError(f"{where} holds {values.dtype}; expected {words}")
    if values.size:
        finite = np.isfinite(values)
        if not finite.all():
            raise InputError(f"{where} holds {values.size - np.count_nonzero(finite)} NaN or infinite values")
        if values.min() < 0 or values.max() > 1:
            raise InputError(f"{where} holds values outside [0, 1] (range [{values.min():g}, {values.max():g}])")
    return values


@contextmanager
def open_store(path, formats: tuple[str, ...] = (MAP_FORMAT,)):
    """A :class:`StoreReader` for the store at ``path``, which must be of one
    of ``formats`` (its ``format`` attribute)."""
    import h5py

    if not Path(path).is_file():
        raise InputError(f"no such file: {path}")
    try:
        handle = h5py.File(path, "r")
    except Exception as error:  # noqa: BLE001 - h5py raises OSError, and others on damaged files
        raise InputError(f"cannot read {path} as HDF5: {_reason(error)}") from None
    with handle:
        with _guarded(path, "its format attribute"):
            found = _text_attribute(handle.attrs.get("format"))
            version = _text_attribute(handle.attrs.get("format_version", FORMAT_VERSION))
        if not isinstance(found, str) or found not in formats:
            wanted = " or ".join(formats)
            shown = found if isinstance(found, str) or found is None else type(found).__name__
            raise InputError(f"{path} is not a {wanted} file (format attribute: {shown!r})")
        if not is_integer(version) or not 1 <= version <= FORMAT_VERSION:
            raise InputError(f"{path}: format_version {version!r} is not one this vikpath reads "
                             f"(1..{FORMAT_VERSION}; a newer vikpath wrote it?)")
        yield StoreReader(handle, path)


def read_map(path, split: str, index: int) -> np.ndarray:
    """One occupancy map (H, W) from a map store."""
    with open_store(path) as store:
        return store.read(split, "maps", index)


def store_map_count(path, split: str) -> int:
    """How many maps split ``split`` of a map store holds (0 when it has none)."""
    with open_store(path) as store:
        if split not in store.splits() or "maps" not in store.names(split):
            return 0
        return int(store.dataset(split, "maps").shape[0])


def read_prob_map(path, split: str, index: int) -> np.ndarray:
    """One P field (H, W) float from a P store."""
    with open_store(path, (PROB_FORMAT,)) as store:
        return store.read(split, "P", index)


def read_maps(path, split: str) -> np.ndarray:
    """All maps of a split, (N, H, W)."""
    with open_store(path) as store:
        return store.read(split, "maps")


def read_prob_maps(path, split: str) -> np.ndarray:
    """All P fields of a split, (N, H, W) float32, from a P store."""
    with open_store(path, (PROB_FORMAT,)) as store:
        return store.read(split, "P")


def read_tasks(path, split: str) -> np.ndarray:
    """All tasks of a split, (K, 5) (see :data:`TASK_COLUMNS`), each naming
    a map of the split and cells inside it."""
    with open_store(path) as store:
        return store.read(split, "tasks")


def store_splits(path, formats: tuple[str, ...] = (MAP_FORMAT,)) -> list[str]:
    """The splits a store holds."""
    with open_store(path, formats) as store:
        return store.splits()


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


def _check_disk_space(path, splits: dict, compress: bool) -> None:
    """Refuse a store the disk cannot hold, before writing it: HDF5 does not
    recover from a full disk (h5py's cleanup fails over and over, and the
    process may crash). gzip is counted at a tenth of the raw size, below
    what it reaches on maps (a P field shrinks by a third only, and is
    written raw by default)."""
    raw = sum(np.asarray(array).nbytes for datasets in splits.values() for array in datasets.values())
    need = (raw // 10 if compress else raw) + (1 << 20)
    folder = Path(path).parent
    try:
        free = shutil.disk_usage(folder if folder.exists() else Path.cwd()).free
    except OSError:
        return
    if need > free:
        from ..core.memory import format_size

        raise InputError(f"cannot write {path}: it needs about {format_size(need)} and the disk has "
                         f"{format_size(free)} free")


def _write(path, file_format: str, splits: dict, attrs: dict, *, compress: bool = True) -> None:
    import h5py

    _check_disk_space(path, splits, compress)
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
    with open_store(path, (MAP_FORMAT, PROB_FORMAT)) as store:
        with _guarded(path, "its attributes"):
            return {key: _text_attribute(value) for key, value in store.handle.attrs.items()}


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
