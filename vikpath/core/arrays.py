"""The occupancy convention, and its one check.

Everywhere in vikpath an occupancy map is a 2-D array with 1 = obstacle and
0 = free (booleans are accepted: True = obstacle). Public functions that take
a map (the planner, the cost maps, the readers) pass it through
:func:`validate_occupancy` first, so a map with other values (say 0/255 from
an image) is refused with the same message everywhere instead of being read
one way here and another way there.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError

#: The dtypes the compiled passes take as they are (numba has no float16 or
#: long double); any other goes through :func:`validate_occupancy`, which
#: refuses it or makes it uint8.
KERNEL_DTYPES = frozenset(np.dtype(name) for name in (
    "bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64", "float32", "float64"))


def validate_occupancy(occupancy) -> np.ndarray:
    """``occupancy`` as a C-contiguous uint8 array of 0/1, or :class:`InputError`
    naming the first bad value."""
    array = np.asarray(occupancy)
    if array.ndim != 2:
        raise InputError(f"occupancy must be a 2-D array, got shape {array.shape}")
    if array.size == 0:
        raise InputError(f"occupancy is empty (shape {array.shape})")
    if array.dtype == bool:
        return np.ascontiguousarray(array).view(np.uint8)
    if not np.issubdtype(array.dtype, np.number):
        raise InputError(f"occupancy must be numeric 0/1, got dtype {array.dtype}")
    # integers: one pass for the range (a 20000x20000 map: 0.1 s, not 1 s of temporaries)
    if array.dtype.kind not in "iu" or (array.dtype.kind == "i" and array.min() < 0) or array.max() > 1:
        bad = (array != 0) & (array != 1)
        if bad.any():
            y, x = np.argwhere(bad)[0]
            raise InputError(f"occupancy must hold only 0 (free) and 1 (obstacle); "
                             f"found {array[y, x].item()!r} at x={x}, y={y}")
    return np.ascontiguousarray(array, dtype=np.uint8)


def prob_array(prob_map) -> np.ndarray:
    """``prob_map`` as a float64 array, refusing what is not real numbers (a
    complex P would lose its imaginary part, strings and objects fail later)."""
    array = np.asarray(prob_map)
    if array.dtype.kind not in "fiub":
        raise InputError(f"prob_map must hold real numbers in [0, 1], got dtype {array.dtype}")
    return array.astype(np.float64, copy=False)


def validate_prob_map(prob_map, shape: tuple[int, int]) -> np.ndarray:
    """``prob_map`` as float64 in [0, 1] of the map's shape, or :class:`InputError`."""
    array = prob_array(prob_map)
    if array.shape != tuple(shape):
        raise InputError(f"prob_map has shape {array.shape}, the map has shape {tuple(shape)}")
    non_finite = np.count_nonzero(~np.isfinite(array))
    if non_finite:
        raise InputError(f"prob_map must hold values in [0, 1]; found {non_finite} NaN or infinite")
    if array.min() < 0.0 or array.max() > 1.0:
        raise InputError("prob_map must hold values in [0, 1]; "
                         f"found range [{array.min():g}, {array.max():g}]")
    return np.ascontiguousarray(array)


def check_visible(visible, shape: tuple, *, name: str = "visible") -> np.ndarray:
    """``visible`` as a uint8 0/1 array of ``shape``, or :class:`InputError`
    naming what is wrong (``name``: how the message calls it)."""
    array = np.asarray(visible)
    if array.shape != tuple(shape):
        raise InputError(f"{name} has shape {array.shape}, the map {tuple(shape)}")
    if array.dtype != np.bool_ and not np.issubdtype(array.dtype, np.integer):
        raise InputError(f"{name} must hold 0 (unknown) and 1 (observed) as integers, got dtype {array.dtype}")
    if array.dtype != np.bool_ and array.size and (array.min() < 0 or array.max() > 1):
        raise InputError(f"{name} must hold only 0 (unknown) and 1 (observed), "
                         f"found values in [{array.min()}, {array.max()}]")
    return array.astype(np.uint8, copy=False)
