"""Read ``torch.save`` files without torch, for torch-free CPU inference.

Importing torch costs about 2 s and 650 MB; a planner that only needs a
model's weights (or SAIL's small MLP) should not pay that. This module reads
the zip serialization format that ``torch.save`` has written since torch 1.6,
with nothing but :mod:`zipfile`, :mod:`pickle` and numpy, and gives back the
saved object with a numpy array wherever ``torch.load`` would give a tensor.

The format. A zip archive (entries stored, not compressed) whose entries all
sit under one top-level folder, the *archive name* (torch takes it from the
file name it writes to, so for files written through a temporary file it is
the temporary name, e.g. ``.model.pt.x4gkoh6e/``):

- ``<archive>/data.pkl``: the saved object, pickled (protocol 2). Tensors are
  pickled as a call ``torch._utils._rebuild_tensor_v2(storage, offset, size,
  stride, requires_grad, backward_hooks[, metadata])`` and each ``storage`` as
  a *persistent id* ``('storage', torch.FloatStorage, key, location, numel)``
  that the pickle leaves for the loader to resolve;
- ``<archive>/data/<key>``: that storage's raw bytes, ``numel`` elements;
- ``<archive>/byteorder``: ``little`` or ``big`` (the saving machine's; absent
  in files from before torch 1.10, which are little-endian);
- ``<archive>/version``, ``.format_version``, ``.storage_alignment``,
  ``.data/serialization_id``: bookkeeping this reader does not need.

Trust model: the same as ``torch.load(weights_only=True)``. The unpickler
admits only plain tensors (of the dtypes numpy has), numbers, strings, bytes,
lists, tuples, sets, dicts and ``OrderedDict``; any other pickled class or
function is refused before it is looked up, so reading a file never runs code
from it. Files this reader cannot handle (the pre-1.6 format, bfloat16
tensors, tensor subclasses, ...) raise :class:`~vikpath.core.errors.InputError`
saying that loading them needs torch.
"""

from __future__ import annotations

import _compat_pickle  # noqa: PLC2701 (pickle's own table of Python 2 names, what torch files may use)
import collections
import io
import os
import pickle
import zipfile
from _codecs import encode as _codecs_encode  # noqa: PLC2701 (the function a pickle names for bytes)
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import InputError, one_line

__all__ = ["read_torch_file"]

NEEDS_TORCH = "loading it needs torch (pip install 'vikpath[train]')"

#: torch's legacy typed-storage classes (how ``torch.save`` names a storage's
#: dtype in the pickle) -> the numpy dtype of one element, byte order unset.
STORAGE_DTYPES = {
    "FloatStorage": np.dtype(np.float32),
    "DoubleStorage": np.dtype(np.float64),
    "HalfStorage": np.dtype(np.float16),
    "LongStorage": np.dtype(np.int64),
    "IntStorage": np.dtype(np.int32),
    "ShortStorage": np.dtype(np.int16),
    "CharStorage": np.dtype(np.int8),
    "ByteStorage": np.dtype(np.uint8),
    "BoolStorage": np.dtype(np.bool_),
}

#: Storage classes torch's weights-only loader admits but numpy cannot hold.
UNSUPPORTED_STORAGES = {
    "BFloat16Storage": "bfloat16 tensors (numpy has no bfloat16)",
    "ComplexFloatStorage": "complex tensors",
    "ComplexDoubleStorage": "complex tensors",
    "QInt8Storage": "quantized tensors",
    "QInt32Storage": "quantized tensors",
    "QUInt8Storage": "quantized tensors",
    "QUInt4x2Storage": "quantized tensors",
    "QUInt2x4Storage": "quantized tensors",
    "UntypedStorage": "tensors of newer dtypes (uint16, float8, ...)",
}


class _ReadError(Exception):
    """A reason this file cannot be read; turned into one InputError line."""

    def __init__(self, reason: str, needs_torch: bool = False) -> None:
        super().__init__(reason + (f"; {NEEDS_TORCH}" if needs_torch else ""))


class _Storage:
    """Stands for one typed-storage class in the pickle: carries its dtype."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.dtype = STORAGE_DTYPES[name]

    def __setstate__(self, state) -> None:  # see _Guarded
        raise _ReadError("its data.pkl is malformed (it modifies a storage class)")


class _Guarded:
    """An admitted function, as the unpickler sees it.

    The pickle BUILD opcode sets attributes on whatever object is on the
    stack, and a crafted file could aim it at a global it was handed (say a
    function's ``__defaults__``). Handing out wrappers whose ``__setstate__``
    refuses keeps this module's own functions out of the file's reach.
    """

    __slots__ = ("function",)

    def __init__(self, function) -> None:
        self.function = function

    def __call__(self, *args):
        return self.function(*args)

    def __setstate__(self, state) -> None:
        raise _ReadError(f"its data.pkl is malformed (it modifies {self.function.__name__})")


def _rebuild_tensor_v2(storage, storage_offset, size, stride, requires_grad, backward_hooks,
                       metadata=None) -> np.ndarray:
    """A tensor as an owned, C-contiguous numpy array.

    ``storage`` is the whole 1-d storage (several tensors may view one: a
    slice of a saved tensor keeps the full storage and an offset).
    ``storage_offset``, ``size`` and ``stride`` count *elements*, as torch
    does; numpy strides count bytes, hence the ``* itemsize`` below.
    ``requires_grad`` and ``backward_hooks`` (an empty OrderedDict) do not
    apply to arrays; ``metadata`` is only present for conjugate/negative
    views, which plain real tensors never are.
    """
    if metadata:
        raise _ReadError(f"it holds a tensor with view metadata {metadata!r}", needs_torch=True)
    if not (isinstance(storage, np.ndarray) and storage.ndim == 1 and storage.flags.c_contiguous):
        raise _ReadError("a tensor's storage record is malformed")
    try:
        size, stride, offset = tuple(int(s) for s in size), tuple(int(s) for s in stride), int(storage_offset)
    except (TypeError, ValueError):
        raise _ReadError("a tensor's size, stride or offset is malformed") from None
    if len(size) != len(stride) or offset < 0 or min(size + stride, default=0) < 0:
        raise _ReadError(f"a tensor's layout is malformed (size {size}, stride {stride}, offset {offset})")
    dtype = storage.dtype.newbyteorder("=")  # the array is native-endian whatever the file's order
    if 0 in size:
        return np.empty(size, dtype=dtype)
    # The last element the view reaches must lie inside the storage: as_strided
    # does no bounds checking, so a corrupt file must not make it read past it.
    last = offset + sum((n - 1) * s for n, s in zip(size, stride))
    if last >= storage.shape[0]:
        raise _ReadError(f"a tensor (size {size}, stride {stride}, offset {offset}) reaches past "
                         f"the end of its storage of {storage.shape[0]} elements")
    view = np.lib.stride_tricks.as_strided(storage[offset:], shape=size,
                                           strides=tuple(s * storage.itemsize for s in stride),
                                           writeable=False)
    return np.array(view, dtype=dtype, order="C")  # a copy: owned, contiguous, writeable


def _rebuild_parameter(data, requires_grad, backward_hooks) -> np.ndarray:
    """An ``nn.Parameter`` is its data here."""
    return data


def _size(dims=()) -> tuple:
    """``torch.Size`` is a tuple subclass; a plain tuple here."""
    return tuple(dims)


def _encode(text, encoding="latin1"):
    """``bytes`` under pickle protocol 2 are ``_codecs.encode(str, 'latin1')``."""
    if not isinstance(text, str) or encoding != "latin1":
        raise _ReadError("it holds a malformed bytes value")
    return _codecs_encode(text, encoding)


#: Everything the pickle may name, by (module, name): a subset of what
#: ``torch.load(weights_only=True)`` allows.
#: ``ALLOWED`` values are callables, or the names of storage classes (a fresh
#: ``_Storage`` per read, so nothing a file does to one outlives the read).
#: The built-in types are immutable, so they are handed out as they are.
ALLOWED: dict[tuple[str, str], Any] = {
    ("collections", "OrderedDict"): collections.OrderedDict,
    ("torch._utils", "_rebuild_tensor_v2"): _Guarded(_rebuild_tensor_v2),
    ("torch._utils", "_rebuild_parameter"): _Guarded(_rebuild_parameter),
    ("torch", "Size"): _Guarded(_size),
    ("_codecs", "encode"): _Guarded(_encode),  # bytes values
    ("builtins", "set"): set,
    ("builtins", "complex"): complex,
    ("builtins", "bytearray"): bytearray,
    **{("torch", name): name for name in STORAGE_DTYPES},
}


class _Unpickler(pickle.Unpickler):
    """Resolves only :data:`ALLOWED` names, and storages from the archive."""

    def __init__(self, data: bytes, archive: zipfile.ZipFile, prefix: str, byteorder: str) -> None:
        super().__init__(io.BytesIO(data))
        self.archive, self.prefix, self.byteorder = archive, prefix, byteorder
        self.storages: dict[str, np.ndarray] = {}

    def find_class(self, module: str, name: str) -> Any:
        # Protocol 2 pickles name globals as Python 2 did (``__builtin__.set``);
        # the stock find_class maps them back, and so must this one.
        if (module, name) in _compat_pickle.NAME_MAPPING:
            module, name = _compat_pickle.NAME_MAPPING[module, name]
        elif module in _compat_pickle.IMPORT_MAPPING:
            module = _compat_pickle.IMPORT_MAPPING[module]
        if (module, name) in ALLOWED:
            found = ALLOWED[module, name]
            return _Storage(found) if isinstance(found, str) else found
        if module == "torch" and name in UNSUPPORTED_STORAGES:
            raise _ReadError(f"it holds {UNSUPPORTED_STORAGES[name]}", needs_torch=True)
        if module.split(".")[0] == "torch":
            raise _ReadError(f"it holds {module}.{name}, which this reader does not admit", needs_torch=True)
        raise _ReadError(f"it holds a pickled Python object ({module}.{name}), "
                         "not plain tensors and settings")

    def persistent_load(self, saved_id) -> np.ndarray:
        """``('storage', storage_class, key, location, numel)`` -> the storage's
        elements as a read-only 1-d array over the record's bytes (``location``,
        the saving device, does not matter: everything loads to the CPU)."""
        if not (isinstance(saved_id, tuple) and len(saved_id) == 5 and saved_id[0] == "storage"):
            raise _ReadError(f"unknown persistent record {saved_id!r:.60}")
        _, kind, key, _location, numel = saved_id
        if not isinstance(kind, _Storage) or not isinstance(key, str) or not isinstance(numel, int):
            raise _ReadError(f"malformed storage record {saved_id!r:.80}")
        if key not in self.storages:  # tensors that view one storage share it
            name = f"{self.prefix}data/{key}"
            try:
                raw = self.archive.read(name)
            except KeyError:
                raise _ReadError(f"the storage record {name!r} is missing") from None
            dtype = kind.dtype.newbyteorder("<" if self.byteorder == "little" else ">")
            if len(raw) < numel * dtype.itemsize:
                raise _ReadError(f"the storage record {name!r} holds {len(raw)} bytes, "
                                 f"fewer than {numel} {kind.name} elements")
            self.storages[key] = np.frombuffer(raw, dtype=dtype, count=numel)
        return self.storages[key]


def _archive_prefix(archive: zipfile.ZipFile) -> str:
    """The ``<archive>/`` folder that holds ``data.pkl``: torch names it after
    the file it wrote, so it cannot be guessed from the file's name."""
    names = archive.namelist()
    if names and names[0].count("/") == 1 and names[0].endswith("/data.pkl"):
        return names[0][: -len("data.pkl")]  # torch writes data.pkl first
    candidates = [name for name in names if name.count("/") == 1 and name.endswith("/data.pkl")]
    if len(candidates) != 1:
        raise _ReadError("it is a zip archive but not a torch file (no <archive>/data.pkl record)")
    return candidates[0][: -len("data.pkl")]


def _read(path: Path) -> Any:
    with open(path, "rb") as file:
        head = file.read(4)
        if head[:1] == b"\x80":  # a pickle stream (protocol 2+): torch's format before 1.6
            raise _ReadError("it is in torch's legacy (pre-1.6) format", needs_torch=True)
        if head != b"PK\x03\x04":
            raise _ReadError("it is not a zip archive")
        file.seek(0)
        with zipfile.ZipFile(file) as archive:
            prefix = _archive_prefix(archive)
            try:
                byteorder = archive.read(prefix + "byteorder").decode("ascii").strip()
            except KeyError:
                byteorder = "little"  # files from before torch 1.10 have no record; torch assumes little
            if byteorder not in ("little", "big"):
                raise _ReadError(f"unknown byte order {byteorder!r:.20}")
            unpickler = _Unpickler(archive.read(prefix + "data.pkl"), archive, prefix, byteorder)
            return unpickler.load()


def read_torch_file(path: str | os.PathLike, *, what: str = "a torch file") -> Any:
    """The object ``torch.save`` wrote to ``path``, with numpy arrays for tensors.

    Tensors become owned, C-contiguous, writeable numpy arrays of the same
    dtype and shape (0-d tensors 0-d arrays, ``torch.Size`` a tuple); dicts,
    lists, tuples, numbers and strings come back as they were saved. Every
    failure is an :class:`~vikpath.core.errors.InputError` of one line naming the
    file and the reason: "PATH cannot be read as WHAT: REASON".
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such file: {path}")
    try:
        return _read(path)
    except _ReadError as error:
        reason = str(error)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError) as error:
        reason = f"it is a damaged or unsupported zip archive ({error})"
    except (pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError,
            IndexError, KeyError, MemoryError) as error:
        reason = f"its data.pkl is damaged ({type(error).__name__}: {error})"
    except OSError as error:
        reason = f"it cannot be read ({error.strerror or error})"
    reason = one_line(reason)  # whatever the underlying message
    raise InputError(f"{path} cannot be read as {what}: {reason}")
