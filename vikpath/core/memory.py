"""What a search needs in memory, known before anything is allocated, and
what the machine has.

A search on an H x W map keeps, per *state* (a cell, or with the turning
term a cell and the move that entered it: 4 states a cell 4-connected, 8
8-connected, and one for the start), its cost ``g`` (float64, exact), its
parent as one byte (the move back: search/astar.py) and its place in the
open list (int32): 13 bytes. Per cell it keeps a generation stamp (uint16),
whether the cell is passable (uint8), its entry cost (float64), its P
(float64) and the map itself (uint8): 20 bytes; the metrics add the column
distances (float32). The open list's entries (an int32 state and a float64
key) are counted for a sixteenth of the states: the list holds the
search's frontier, far fewer in every map we measured, and only pages the
search touches take memory. Making P comes before the search and its
temporaries are gone when the search starts: the estimate takes the
larger of the two.

So a 4-connected plan with the turning term needs about 79 bytes a cell
(55 of them the search's states), 8-connected about 134. Measured against
this estimate (``python benchmarks/bench_memory.py``, the whole ``vikpath
plan --cost geometric``, 4-connected, corner to corner on an empty map; see
benchmarks/RESULTS.md, "Memory per state"): within 15 % at 4096 x 4096 and
10000 x 10000.
"""

from __future__ import annotations

import os
import re
import time

from .errors import InputError

#: g (float64), parent (one byte: a move), open-list position (int32): search/workspace.py.
STATE_BYTES = 8 + 1 + 4
#: Open-list entries (int32 state + float64 key) for a sixteenth of the states.
OPEN_LIST_BYTES = 12 / 16
#: stamp (uint16), passable (uint8), entry cost (float64), P (float64), the map (uint8).
CELL_BYTES = 2 + 1 + 8 + 8 + 1
#: The metrics' column distances (float32: search/grid.py, column_dtype).
METRICS_CELL_BYTES = 4
#: What making P takes beside P itself, per cell, before the search: the
#: obstacle distance and one float64 temporary for the geometric P and
#: R(I); the model's input, output and a window's activations for the
#: learned P (numpy engine).
SOURCE_CELL_BYTES = {"geometric": 16, "target": 16, "model": 24, "prob_map": 0}
#: What a live planner (``Planner(live=True)``) keeps of a learned P beside
#: P itself, per cell (model/prob_maps.py, LearnedField): every window's
#: scores (64 x 64 float32 windows overlapping by 8 cells: 5.2 bytes), the
#: blended scores and P (float32), the map and the open-space mask (a byte
#: each); on a partly observed map also the mask, the observed map and
#: R(I)'s two bounds (float64) in place of the open-space mask.
LIVE_MODEL_CELL_BYTES = 16
LIVE_MASKED_CELL_BYTES = 18
#: A learned P with a clearance is inferred on the map resampled by the
#: clearance over the model's reach (model/inference.py, CoarseLayout): a
#: finer map below a clearance of 5 cells (25 times the cells at 1). Making
#: it takes, per cell of the resampled map (measured: 33 bytes, 40 with a
#: mask; tracemalloc, 250² against 500² and 400², clearances 1 and 2), and a
#: live planner keeps per cell of the map and of the resampled map
#: (model/prob_maps.py, ResampledField; measured 7.6 + 20.2 per resampled
#: cell, 16.5 + 30.2 with a mask):
RESAMPLED_MODEL_CELL_BYTES, RESAMPLED_MODEL_MASKED_CELL_BYTES = 34, 8
LIVE_FINE_CELL_BYTES, LIVE_FINE_MASKED_CELL_BYTES = 8, 10
LIVE_COARSE_CELL_BYTES, LIVE_COARSE_MASKED_CELL_BYTES = 21, 10
#: States are int32 indices (search/workspace.py).
MAX_STATES = 2 ** 31 - 1


def search_states(height: int, width: int, *, connectivity: int, directional: bool) -> int:
    """The states of one search on an ``height`` x ``width`` map (padded by a
    ring of cells): a state a cell, or one per move into it with the turning
    term, and the start's (:func:`vikpath.search.astar.search_states`)."""
    slots = connectivity if directional else 1
    return (height + 2) * (width + 2) * slots + 1


def plan_bytes(height: int, width: int, *, connectivity: int, directional: bool, cost: str = "prob_map",
               with_metrics: bool = True, live: bool = False, masked: bool = False,
               resampled_cells: int | None = None) -> int:
    """The estimated peak bytes of planning on one map (see the module doc):
    what the map keeps, and the larger of the search's states and what
    making P takes (one comes after the other). With ``cost`` "model":
    ``resampled_cells``, the cells of the resampled map a clearance infers
    P on (None: no clearance); ``live``, the learned P's parts kept too
    (``masked``: of a partly observed map)."""
    cells = (height + 2) * (width + 2)
    states = search_states(height, width, connectivity=connectivity, directional=directional)
    kept = cells * (CELL_BYTES + (METRICS_CELL_BYTES if with_metrics else 0))
    source = cells * SOURCE_CELL_BYTES.get(cost, 0)
    if cost == "model" and resampled_cells is not None:
        source = max(source, resampled_cells * (RESAMPLED_MODEL_CELL_BYTES
                                                + (RESAMPLED_MODEL_MASKED_CELL_BYTES if masked else 0)))
    if live and cost == "model":
        if resampled_cells is None:
            kept += cells * (LIVE_MODEL_CELL_BYTES + (LIVE_MASKED_CELL_BYTES if masked else 0))
        else:
            kept += cells * (LIVE_FINE_CELL_BYTES + (LIVE_FINE_MASKED_CELL_BYTES if masked else 0))
            kept += resampled_cells * (LIVE_COARSE_CELL_BYTES + (LIVE_COARSE_MASKED_CELL_BYTES if masked else 0))
    return int(kept + max(states * (STATE_BYTES + OPEN_LIST_BYTES), source))


#: A reading of the available memory is reused for this long (seconds):
#: a call that plans one small map must not read /proc and the cgroup
#: files each time (~60 µs, as long as a 64x64 search).
AVAILABLE_TTL = 1.0
#: Below this estimate a plan is not held against the available memory at
#: all: no machine that runs Python and numba lacks it, and the check
#: itself would cost more than the plan.
UNCHECKED_BYTES = 64 << 20

_last_reading: tuple[float, int | None] | None = None  # (monotonic time, bytes)


def available_bytes(*, fresh: bool = False) -> int | None:
    """Memory this process may still use: the smaller of what the kernel
    reports available (``MemAvailable``) and what is left under a cgroup
    (container) limit; ``None`` where neither can be read. A reading is
    reused for :data:`AVAILABLE_TTL` seconds unless ``fresh``."""
    global _last_reading
    now = time.monotonic()
    if not fresh and _last_reading is not None and now - _last_reading[0] < AVAILABLE_TTL:
        return _last_reading[1]
    reading = _read_available()
    _last_reading = (now, reading)
    return reading


def _read_available() -> int | None:
    """:func:`available_bytes`, read now from the kernel's files."""
    found = []
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    try:
        with open("/sys/fs/cgroup/memory.max", encoding="ascii") as handle:
            limit = handle.read().strip()
        if limit != "max":
            with open("/sys/fs/cgroup/memory.current", encoding="ascii") as handle:
                found.append(int(limit) - int(handle.read().strip()))
    except (OSError, ValueError):
        pass
    if not found:
        try:
            found.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (AttributeError, OSError, ValueError):
            return None
    return max(0, min(found))


_SIZE = re.compile(r"([0-9]+(?:\.[0-9]*)?|\.[0-9]+)\s*([kmgt]?)(i?b?)", re.IGNORECASE)
_UNITS = {"": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


def parse_size(text: str, what: str = "--max-memory") -> int:
    """``"8G"``, ``"512MB"``, ``"1.5GiB"``, ``"4000000000"`` -> bytes (K, M, G, T are powers of 1024).

    >>> parse_size("8G"), parse_size("512mb"), parse_size("1000")
    (8589934592, 536870912, 1000)
    """
    match = _SIZE.fullmatch(text.strip())
    if match is None or len(text) > 32:
        raise InputError(f"bad {what} {text!r}: expected a size such as 8G, 512M or 4000000000 (bytes)")
    size = float(match[1]) * _UNITS[match[2].lower()]
    if size < 1:
        raise InputError(f"bad {what} {text!r}: expected a size of at least one byte")
    if size >= 2 ** 63:
        raise InputError(f"bad {what} {text!r}: expected a size below 8 EiB (2^63 bytes)")
    return int(size)


def format_size(size: float) -> str:
    """Bytes for a message, in the units :func:`parse_size` reads: ``'13.1 GiB'``."""
    for unit, scale in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if size >= scale:
            return f"{size / scale:.1f} {unit}"
    return f"{size:.0f} bytes"


#: Making the learned P of a map, per cell: the map (uint8), its float32
#: copy, the blended window scores (float64) with their weights and P (float32).
PROB_MAP_CELL_BYTES = 1 + 4 + 16 + 4


def _refuse_above(need: int, max_memory: int | None, message: str) -> int:
    """``need``, or an :class:`InputError` when it is more than ``max_memory``
    (default: what is available, :func:`available_bytes`, not read for an
    estimate under :data:`UNCHECKED_BYTES`): ``message`` with ``{need}``
    filled in, then the limit."""
    if max_memory is None and need < UNCHECKED_BYTES:
        return need
    limit = max_memory if max_memory is not None else available_bytes()
    if limit is not None and need > limit:
        budget = (f"the limit is {format_size(limit)} (--max-memory)" if max_memory is not None
                  else f"{format_size(limit)} is available")
        raise InputError(f"{message.format(need=format_size(need))}; {budget}")
    return need


def check_prob_map_memory(n_cells: int) -> int:
    """Refuse, with the estimate, learned P for ``n_cells`` cells (all maps of
    a ``vikpath probmap`` run, held until the store is written) that cannot fit."""
    return _refuse_above(n_cells * PROB_MAP_CELL_BYTES, None, f"P for {n_cells:,} cells needs about {{need}}")


def check_plan_memory(height: int, width: int, *, connectivity: int, directional: bool, cost: str = "prob_map",
                      with_metrics: bool = True, max_memory: int | None = None, copies: int = 1,
                      live: bool = False, masked: bool = False, resampled_cells: int | None = None) -> int:
    """Refuse, with the estimate, a plan that cannot fit: more states than a
    search can index, or more bytes than ``max_memory`` (default: what is
    available now). ``copies``: searches at once (one per thread). Returns
    the estimate."""
    states = search_states(height, width, connectivity=connectivity, directional=directional)
    layout = f"{connectivity}-connected{', with turning states' if directional else ''}"
    if states > MAX_STATES:
        raise InputError(f"a {width}x{height} map is too large for one search ({layout}: {states:,} states, "
                         f"at most {MAX_STATES:,})")
    need = plan_bytes(height, width, connectivity=connectivity, directional=directional, cost=cost,
                      with_metrics=with_metrics, live=live, masked=masked, resampled_cells=resampled_cells)
    need += (copies - 1) * int(states * (STATE_BYTES + OPEN_LIST_BYTES))
    return _refuse_above(need, max_memory, f"a {width}x{height} map needs about {{need}} to plan ({layout})")
