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
                   margin: int | None = None, batch_size: int = 64, visible: np.ndarray | None = None) -> np.ndarray:
    """Score map A (H, W) of one map from windows; ``score_windows(stack,
    visible_stack)`` maps a float32 stack (B, h, w) and its visibility mask
    (the windows of ``visible``, or None) to its A (B, h, w). ``overlap``
    and ``margin`` in cells, None for the defaults."""
    overlap = default_overlap(window) if overlap is None else overlap
    margin = default_margin(overlap) if margin is None else margin
    if not 0 <= 2 * margin < overlap < window:
        raise InputError(f"windows need 0 <= 2 * margin < overlap < window, got margin {margin}, "
                         f"overlap {overlap}, window {window}")
    height, width = occupancy.shape
    row_starts, col_starts = window_starts(height, window, overlap), window_starts(width, window, overlap)
    row_weights = axis_weights(height, window, overlap, margin)
    col_weights = axis_weights(width, window, overlap, margin)
    win_h, win_w = min(window, height), min(window, width)
    places = [(r, c) for r in range(len(row_starts)) for c in range(len(col_starts))]
    total = np.zeros((height, width), dtype=np.float32)
    for begin in range(0, len(places), batch_size):
        chunk = places[begin:begin + batch_size]
        def cut(planes):  # used at once, on this iteration's chunk
            return np.stack([planes[row_starts[r]:row_starts[r] + win_h, col_starts[c]:col_starts[c] + win_w]
                             for r, c in chunk]).astype(np.float32)  # noqa: B023

        scores = score_windows(cut(occupancy), None if visible is None else cut(visible))
        for (r, c), score in zip(chunk, scores):
            weighted = score * row_weights[r][:, None].astype(np.float32) * col_weights[c][None, :].astype(np.float32)
            total[row_starts[r]:row_starts[r] + win_h, col_starts[c]:col_starts[c] + win_w] += weighted
    # A window's weight is the product of its axes' weights, so their sum
    # over the windows is the product of the axes' sums: no second map.
    total /= np.outer(_axis_total(height, row_starts, row_weights), _axis_total(width, col_starts, col_weights))
    return total


def _axis_total(length: int, starts: list[int], weights: list[np.ndarray]) -> np.ndarray:
    """The sum of the windows' weights along one axis, cell by cell."""
    total = np.zeros(length, dtype=np.float64)
    for start, w in zip(starts, weights):
        total[start:start + len(w)] += w
    return total.astype(np.float32)
