"""Windowed P for maps larger than the model's training size: placement,
weights, exactness for local score functions, and no seams with the real model."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from vikpath.core.errors import InputError
from vikpath.model import inference
from vikpath.model.windows import (
    axis_weights,
    blended_scores,
    default_margin,
    default_overlap,
    window_starts,
)


@settings(max_examples=200, deadline=None)
@given(window=st.integers(8, 64), data=st.data())
def test_windows_cover_every_cell_with_positive_weight_and_skip_inner_margins(window, data):
    overlap = data.draw(st.integers(3, window - 1))
    margin = data.draw(st.integers(0, (overlap - 1) // 2))
    length = data.draw(st.integers(1, 5 * window))
    starts = window_starts(length, window, overlap)
    weights = axis_weights(length, window, overlap, margin)
    size = min(window, length)
    assert starts[0] == 0 and starts[-1] + size == length and starts == sorted(set(starts))
    total = np.zeros(length)
    for start, w in zip(starts, weights):
        assert w.min() >= 0 and w.max() <= 1
        if start > 0:
            assert np.all(w[:margin] == 0)                  # the cells next to an inner edge never count
        if start + size < length:
            assert np.all(w[size - margin:] == 0)
        total[start:start + size] += w
    assert total.min() > 0
    # with the regular step, neighbouring ramps sum to exactly 1 where only
    # two windows meet (the last window, flush with the far edge, may
    # overlap its neighbour more)
    for start in starts[1:-1]:
        if 2 * overlap <= window and start + overlap <= starts[-1]:
            np.testing.assert_allclose(total[start:start + overlap], 1.0)


def test_identity_scores_come_back_exactly():
    """Bookkeeping: with A = the map itself, the blend is the map."""
    occupancy = (np.random.default_rng(0).random((150, 203)) < 0.3).astype(np.uint8)
    blended = blended_scores(lambda stack, visible: stack, occupancy, 64, overlap=16, margin=4)
    np.testing.assert_allclose(blended, occupancy, atol=1e-6)


@pytest.mark.parametrize("margin, exact", [(2, True), (0, False)])
def test_a_local_score_is_exact_when_the_margin_covers_its_reach(margin, exact):
    """A 5x5 box sum with zero padding is wrong within 2 cells of any window
    edge; a margin of 2 keeps those cells out of the blend, so the windowed
    result equals the whole-map one, and without the margin it does not
    (which shows the test can find a seam)."""
    def box(stack, visible=None):
        return np.stack([ndimage.uniform_filter(m.astype(np.float64), 5, mode="constant") for m in stack])

    occupancy = (np.random.default_rng(1).random((170, 140)) < 0.3).astype(np.uint8)
    blended = blended_scores(box, occupancy, 48, overlap=12, margin=margin)
    whole = box(occupancy[None])[0]
    assert np.allclose(blended, whole, atol=1e-6) == exact


def test_a_map_of_window_size_is_one_direct_pass():
    model = inference.load_model(None)
    occupancy = (np.random.default_rng(2).random((64, 64)) < 0.25).astype(np.uint8)
    direct = inference.normalise(model.scores(occupancy[None].astype(np.float32)), model.config.delta)[0]
    np.testing.assert_array_equal(inference.predict_prob_maps(model, occupancy), direct)
    assert len(window_starts(64, 64, 8)) == 1 and len(window_starts(65, 64, 8)) == 2
    assert len(window_starts(2048, 64, default_overlap(64))) == 37     # overlap 8: windows step 56 cells


def _seam_ratio(prob: np.ndarray, boundaries: list[int], patch: int) -> float:
    """Mean over the given column boundaries of |P[:, c] - P[:, c - 1]|
    (averaged down the column), each over the same mean at the other
    columns of the same phase in the model's patch grid (the network's
    output has a pattern of its own on that grid); 1 = no seam."""
    steps = np.abs(np.diff(prob, axis=1)).mean(axis=0)      # steps[j]: between columns j and j + 1
    at = np.zeros(len(steps), dtype=bool)
    at[[b - 1 for b in boundaries]] = True
    phase = np.arange(len(steps)) % patch
    return float(np.mean([steps[j] / steps[(phase == phase[j]) & ~at].mean() for j in np.flatnonzero(at)]))


def test_no_seams_where_windows_meet_with_the_bundled_model():
    """On a map of uniform random texture, columns (and rows) where a
    window's weight starts or stops ramping change no more than others; 64x64
    tiles computed as separate maps show a seam at every tile edge."""
    model = inference.load_model(None)
    patch = model.config.patch_size
    overlap = default_overlap(64)
    margin = default_margin(overlap)
    for seed in (3, 4):
        occupancy = (np.random.default_rng(seed).random((512, 512)) < 0.2).astype(np.uint8)
        prob = inference.predict_prob_maps(model, occupancy)
        starts = window_starts(512, 64, overlap)
        boundaries = sorted({s + margin for s in starts[1:]} | {s + overlap - margin for s in starts[1:]}
                            | {s + 64 - margin for s in starts[:-1]})
        assert _seam_ratio(prob, boundaries, patch) < 1.15
        assert _seam_ratio(prob.T.copy(), boundaries, patch) < 1.15
    tiles = np.zeros_like(prob)
    for r in range(0, 512, 64):
        for c in range(0, 512, 64):
            tiles[r:r + 64, c:c + 64] = model.scores(occupancy[None, r:r + 64, c:c + 64].astype(np.float32))[0]
    tiles = inference.normalise(tiles, model.config.delta)
    assert _seam_ratio(tiles, list(range(64, 512, 64)), patch) > 1.5


def test_bad_window_settings_are_input_errors():
    with pytest.raises(InputError, match="margin"):
        blended_scores(lambda s, v: s, np.zeros((100, 100), np.uint8), 64, overlap=8, margin=4)
    with pytest.raises(InputError, match="overlap"):
        blended_scores(lambda s, v: s, np.zeros((100, 100), np.uint8), 64, overlap=64, margin=4)


@settings(max_examples=20, deadline=None)
@given(batch=st.integers(2, 12), place=st.data(), masked=st.booleans(), seed=st.integers(0, 2**16))
def test_the_numpy_engine_scores_a_window_alone_to_the_bits_of_any_batch(batch, place, masked, seed):
    """What lets a Planner's update re-score only the windows a change
    touches (BlendedScores(independent=True)): no last-bit drift with a
    window's place in its batch or the batch's size."""
    from vikpath.core.threads import blas_held_to_one

    model = inference.load_model(None)
    rng = np.random.default_rng(seed)
    maps = (rng.random((batch, 64, 64)) < rng.uniform(0.05, 0.4)).astype(np.float32)
    visible = (rng.random((batch, 64, 64)) < 0.8).astype(np.float32) if masked else None
    index = place.draw(st.integers(0, batch - 1))
    with blas_held_to_one():
        together = model.scores(maps, visible)
        alone = model.scores(maps[index:index + 1], None if visible is None else visible[index:index + 1])
    assert np.array_equal(alone[0], together[index])
