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


# --- --clearance: where P reaches 0 ----------------------------------------------------------

from vikpath.core.errors import InputError  # noqa: E402
from vikpath.costs.costmaps import geometric_prob_map, proximity_target, ring_weights_reaching  # noqa: E402
from vikpath.model.inference import resampled_prob_map  # noqa: E402


def a_map() -> np.ndarray:
    occupancy = np.zeros((96, 120), dtype=np.uint8)
    occupancy[40:50, 20:90] = 1
    occupancy[5:9, 100:104] = 1
    return occupancy


def test_the_geometric_p_and_r_reach_zero_at_the_clearance():
    occupancy = a_map()
    geometric = vikpath.Planner(occupancy, prob_map="geometric", clearance=12.0)
    np.testing.assert_array_equal(geometric.prob_map, geometric_prob_map(occupancy, radius=12.0))
    target = vikpath.Planner(occupancy, prob_map="target", clearance=12.0)
    np.testing.assert_array_equal(target.prob_map, proximity_target(occupancy, ring_weights=ring_weights_reaching(12.0)))
    assert target.settings["clearance"] == 12.0
    assert ring_weights_reaching(5.0) == (0.8, 0.6, 0.4, 0.2)


def test_the_learned_p_at_scale_one_is_the_direct_one():
    occupancy = a_map()
    np.testing.assert_array_equal(resampled_prob_map(load_model(None), occupancy, 1.0),
                                  predict_prob_maps(load_model(None), occupancy))


@pytest.mark.parametrize("clearance", [3.0, 10.0, 15.0])
def test_the_learned_p_reaches_zero_at_the_clearance(clearance):
    occupancy = a_map()
    prob = vikpath.Planner(occupancy, clearance=clearance).prob_map
    reach = round(OPEN_SPACE_REACH * clearance / 5)
    far = maximum_filter(occupancy, size=2 * reach + 1, mode="constant") == 0
    assert far.any() and (prob[far] == 0).all()
    assert (prob[occupancy == 1] > 0.5).mean() > 0.9
    near = maximum_filter(occupancy, size=2 * max(1, reach - 2) + 1, mode="constant") == 1
    assert (prob[near & (occupancy == 0)] > 0).mean() > 0.5  # it does reach out that far
    assert vikpath.Planner(np.zeros((96, 120), dtype=np.uint8), clearance=clearance).prob_map.max() == 0


def test_a_clearance_does_not_apply_to_a_given_p():
    with pytest.raises(InputError, match="does not apply to a prob_map array"):
        vikpath.Planner(a_map(), prob_map=np.zeros((96, 120)), clearance=10.0)
    with pytest.raises(InputError, match="clearance must be in"):
        vikpath.Planner(a_map(), prob_map="geometric", clearance=0.5)
