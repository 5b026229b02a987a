"""The learned P is exactly 0 in open space (issue 21): beyond
``OPEN_SPACE_REACH`` cells of every obstacle, and everywhere on a map with
none, with the bundled model, the stacks and the windowed path alike."""

import numpy as np
import pytest
from scipy.ndimage import maximum_filter

import vikpath
from vikpath.model.inference import OPEN_SPACE_REACH, load_model, predict_prob_maps


def beyond_reach(maps: np.ndarray) -> np.ndarray:
    """Cells farther than the reach from every obstacle (Chebyshev), by scipy."""
    size = 2 * OPEN_SPACE_REACH + 1
    window = (size, size) if maps.ndim == 2 else (1, size, size)
    return maximum_filter(maps, size=window, mode="constant", cval=0) == 0


@pytest.mark.parametrize("shape", [(64, 64), (3, 64, 64), (150, 130)])
def test_an_obstacle_free_map_has_p_zero(shape):
    assert predict_prob_maps(load_model(None), np.zeros(shape, dtype=np.uint8)).max() == 0.0


@pytest.mark.parametrize("shape", [(4, 64, 64), (150, 130)])
def test_p_is_zero_beyond_the_reach_and_kept_within(shape):
    rng = np.random.default_rng(39)
    maps = (rng.random(shape) < 0.004).astype(np.uint8)  # sparse: wide open space
    prob = predict_prob_maps(load_model(None), maps)
    far = beyond_reach(maps)
    assert far.any() and (prob[far] == 0).all()
    assert (prob[maps == 1] > 0.5).mean() > 0.9  # the obstacles themselves keep their P


def test_the_planner_sees_the_zeros():
    occupancy = np.zeros((64, 64), dtype=np.uint8)
    occupancy[30:34, 30:34] = 1
    planner = vikpath.Planner(occupancy)
    assert (planner.prob_map[beyond_reach(occupancy)] == 0).all()
    assert vikpath.Planner(np.zeros((64, 64), dtype=np.uint8)).prob_map.max() == 0.0
