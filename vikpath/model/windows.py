"""P of maps larger than the model's training size, window by window.

Attention over a whole large map costs the square of its area, and shows
the model a map far larger than any it was trained on. Instead a map larger
than the window (the model's training size, 64x64 for the bundled model)
is cut into windows of that size, stepping ``window - overlap`` cells, the
last window on each axis flush with the map's far edge. Each window's score
map A comes from one forward pass, and the windows are blended:

- along each axis, a window's weight is 0 for the ``margin`` cells next to
  an edge it shares with a neighbour (there the model sees the window's
  edge as if it were the map's, with free space beyond: the outermost ring
  is where its error is largest), then rises linearly to 1 across the rest
  of the overlap; at the map's own edges the weight is 1 right to the edge.
  With the regular step the two ramps of neighbouring windows sum to 1, so
  every cell's A is a convex combination of windows in which it lies at
  least ``margin`` cells from an inner edge, and mostly of the window in
  which it lies deepest;
- a window's weight is the product of its two axes' weights; the blended
  A is the weighted mean of the windows' A;
- P is then the min-max normalisation of the blended A over the whole map,
  as for a map that fits one window.

Blending A rather than each window's normalised P keeps one scale for the
map: a window of open ground alone would be stretched to [0, 1] by its own
normalisation. ``docs/model.md`` has the fidelity measurements behind the
defaults. A map no larger than the window on an axis is one window on that
axis (padded by the network to the patch grid, as before).
"""

from __future__ import annotations

import numpy as np

from ..core.errors import InputError
from ..core.threads import CorePool, blas_held_to_one, usable_cores

#: The defaults as fractions: cells shared by neighbouring windows, per cell
#: of window, and cells next to an inner edge that never count, per cell of
#: overlap: 8 and 1 cells for the bundled 64x64 model, the best of 20
#: settings measured against R(I) on real street and game maps
#: (benchmarks/bench_windows.py; docs/model.md has the table).
OVERLAP_FRACTION = 0.125
MARGIN_FRACTION = 0.125


def default_overlap(window: int) -> int:
    return max(int(window * OVERLAP_FRACTION), 3)


def default_margin(overlap: int) -> int:
    return max(int(overlap * MARGIN_FRACTION), 1 if overlap >= 3 else 0)


def window_starts(length: int, window: int, overlap: int) -> list[int]:
    """Where the windows along an axis of ``length`` cells begin."""
    if length <= window:
        return [0]
    step = window - overlap
    starts = list(range(0, length - window, step))
    return starts + [length - window]


def axis_weights(length: int, window: int, overlap: int, margin: int) -> list[np.ndarray]:
    """Each window's weights along one axis (one array of ``min(window,
    length)`` values per start of :func:`window_starts`)."""
    starts = window_starts(length, window, overlap)
    size = min(window, length)
    distance = np.arange(size, dtype=np.float64)
    ramp = np.clip((distance - margin + 0.5) / max(overlap - 2 * margin, 1), 0.0, 1.0)
    weights = []
    for start in starts:
        w = np.ones(size)
        if start > 0:
            w = np.minimum(w, ramp)
        if start + size < length:
            w = np.minimum(w, ramp[::-1])
        weights.append(w)
    return weights


def blended_scores(score_windows, occupancy: np.ndarray, window: int, *, overlap: int | None = None,
                   margin: int | None = None, batch_size: int = 64, visible: np.ndarray | None = None,
                   group: int | None = None, parallel: bool = True, independent: bool = False) -> np.ndarray:
    """Score map A (H, W) of one map from windows; ``score_windows(stack,
    visible_stack)`` maps a float32 stack (B, h, w) and its visibility mask
    (the windows of ``visible``, or None) to its A (B, h, w). ``overlap``
    and ``margin`` in cells, None for the defaults; ``group``, ``parallel``
    and ``independent`` as for :class:`BlendedScores` (``batch_size`` is
    kept for callers that pass it)."""
    return BlendedScores(score_windows, occupancy, window, overlap=overlap, margin=margin, visible=visible,
                         group=group, parallel=parallel, independent=independent).total


#: Windows scored together, always the same ones (see :class:`BlendedScores`).
SCORE_GROUP = 8


class BlendedScores:
    """The blended score map A of one map (``total``) and the scores of each
    of its windows, kept so that a change of some cells re-scores only the
    windows it touches (:meth:`update`) and re-blends only the cells they
    cover, to the same bits as blending the whole map again.

    The windows are scored in batches of ``group`` (:data:`SCORE_GROUP` by
    default: windows 0-7, 8-15, ... in row-major order), a batch per core at
    a time with the linear algebra's threads held to one when ``parallel``.
    With ``independent`` (the numpy engine: a window's scores are the same
    bits alone as in any batch, :class:`~vikpath.model.numpy_layers.KANWeights`)
    an update re-scores just the windows a change touches; otherwise (a
    torch engine, whose kernels may block a batch by its size) it re-scores
    the whole fixed batches that hold them, each as the whole map's pass
    scored it. The windows are summed into A in one order (row of windows
    by row, then column), cell by cell the same in a part as in the whole."""

    def __init__(self, score_windows, occupancy: np.ndarray, window: int, *, overlap: int | None = None,
                 margin: int | None = None, visible: np.ndarray | None = None, group: int | None = None,
                 parallel: bool = True, independent: bool = False) -> None:
        self._group = SCORE_GROUP if group is None else group
        self._parallel = parallel
        self._independent = independent
        overlap = default_overlap(window) if overlap is None else overlap
        margin = default_margin(overlap) if margin is None else margin
        if not 0 <= 2 * margin < overlap < window:
            raise InputError(f"windows need 0 <= 2 * margin < overlap < window, got margin {margin}, "
                             f"overlap {overlap}, window {window}")
        height, width = occupancy.shape
        self._score_windows = score_windows
        self.row_starts, self.col_starts = window_starts(height, window, overlap), window_starts(width, window, overlap)
        self._row_weights = [w.astype(np.float32) for w in axis_weights(height, window, overlap, margin)]
        self._col_weights = [w.astype(np.float32) for w in axis_weights(width, window, overlap, margin)]
        self.win_h, self.win_w = min(window, height), min(window, width)
        self.places = [(r, c) for r in range(len(self.row_starts)) for c in range(len(self.col_starts))]
        self._weight_total = np.outer(_axis_total(height, self.row_starts, axis_weights(height, window, overlap, margin)),
                                      _axis_total(width, self.col_starts, axis_weights(width, window, overlap, margin)))
        self.scores = np.empty((len(self.places), self.win_h, self.win_w), dtype=np.float32)
        self._score(range(len(self.places)), occupancy, visible, whole=True)
        self.total = np.zeros((height, width), dtype=np.float32)
        self._blend((0, height, 0, width))

    def _extent(self, index: int) -> tuple[int, int, int, int]:
        r, c = self.places[index]
        y0, x0 = self.row_starts[r], self.col_starts[c]
        return y0, y0 + self.win_h, x0, x0 + self.win_w

    def _score(self, indices, occupancy: np.ndarray, visible: np.ndarray | None, *, whole: bool = False) -> None:
        """Score the windows ``indices`` on the map as it is now: in the
        fixed batches that hold them, or, for an update of independent
        windows, just them, shared out among the cores."""
        def batch(members) -> None:
            extents = [self._extent(index) for index in members]
            cut = np.stack([occupancy[y0:y1, x0:x1] for y0, y1, x0, x1 in extents]).astype(np.float32)
            mask = None if visible is None else np.stack(
                [visible[y0:y1, x0:x1] for y0, y1, x0, x1 in extents]).astype(np.float32)
            self.scores[list(members)] = self._score_windows(cut, mask)

        size = self._group
        if self._independent and not whole:  # at most a group a batch, shared out among the cores
            indices = sorted(indices)
            share = min(size, -(-len(indices) // (usable_cores() if self._parallel else 1)))
            batches = [indices[first:first + share] for first in range(0, len(indices), share)]
        else:
            batches = [range(first, min(first + size, len(self.places)))
                       for first in sorted({index - index % size for index in indices})]
        with blas_held_to_one():
            if self._parallel and len(batches) > 1 and usable_cores() > 1:
                list(_GROUP_POOL.get().map(batch, batches))
            else:
                for members in batches:
                    batch(members)

    def _blend(self, region: tuple[int, int, int, int]) -> None:
        """A on ``region`` ``(y0, y1, x0, x1)`` from the windows' scores."""
        ry0, ry1, rx0, rx1 = region
        part = np.zeros((ry1 - ry0, rx1 - rx0), dtype=np.float32)
        for index, (r, c) in enumerate(self.places):
            y0, y1, x0, x1 = self._extent(index)
            top, bottom, left, right = max(y0, ry0), min(y1, ry1), max(x0, rx0), min(x1, rx1)
            if top >= bottom or left >= right:
                continue
            weighted = self.scores[index] * self._row_weights[r][:, None] * self._col_weights[c][None, :]
            part[top - ry0:bottom - ry0, left - rx0:right - rx0] += weighted[top - y0:bottom - y0, left - x0:right - x0]
        # A window's weight is the product of its axes' weights, so their sum
        # over the windows is the product of the axes' sums: no second map.
        part /= self._weight_total[ry0:ry1, rx0:rx1]
        self.total[ry0:ry1, rx0:rx1] = part

    def update(self, occupancy: np.ndarray, visible: np.ndarray | None, changed: tuple[int, int, int, int]):
        """Re-score the windows that hold a cell of ``changed`` (the map and
        mask as they are now) and re-blend the cells they cover: the
        rectangle of A that may have changed, ``(y0, y1, x0, x1)``."""
        cy0, cy1, cx0, cx1 = changed
        touched = [index for index in range(len(self.places))
                   if (lambda e: e[0] < cy1 and cy0 < e[1] and e[2] < cx1 and cx0 < e[3])(self._extent(index))]
        self._score(touched, occupancy, visible)
        extents = [self._extent(index) for index in touched]
        region = (min(e[0] for e in extents), max(e[1] for e in extents),
                  min(e[2] for e in extents), max(e[3] for e in extents))
        self._blend(region)
        return region


#: The threads that score groups of windows, one per core (not the engine's
#: own pool: a group's batch may use that one).
_GROUP_POOL = CorePool("vikpath-windows")


def _axis_total(length: int, starts: list[int], weights: list[np.ndarray]) -> np.ndarray:
    """The sum of the windows' weights along one axis, cell by cell."""
    total = np.zeros(length, dtype=np.float64)
    for start, w in zip(starts, weights):
        total[start:start + len(w)] += w
    return total.astype(np.float32)
