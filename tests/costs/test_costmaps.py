"""Dilation, distance transform, proximity target and geometric P against scipy."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from reference import euclidean_distance
from scipy import ndimage

from vikpath.costs.costmaps import dilate, geometric_prob_map, obstacle_distance, proximity_target

grids = st.tuples(st.integers(1, 24), st.integers(1, 24)).flatmap(
    lambda shape: arrays(np.uint8, shape, elements=st.integers(0, 1)))


def _structure(connectivity):
    return ndimage.generate_binary_structure(2, 1 if connectivity == 4 else 2)


@settings(max_examples=150, deadline=None)
@given(grids, st.integers(0, 6), st.sampled_from([4, 8]))
def test_dilation_equals_scipy_iterated_binary_dilation(occupancy, iterations, connectivity):
    expected = (occupancy.astype(bool) if iterations == 0 else
                ndimage.binary_dilation(occupancy, _structure(connectivity), iterations=iterations))
    np.testing.assert_array_equal(dilate(occupancy, iterations, connectivity=connectivity), expected)


@settings(max_examples=150, deadline=None)
@given(grids)
def test_distance_transform_equals_scipy(occupancy):
    distance = obstacle_distance(occupancy)
    if occupancy.any():
        np.testing.assert_allclose(distance, euclidean_distance(occupancy), rtol=0, atol=1e-12)
    else:
        assert np.isinf(distance).all()


@settings(max_examples=100, deadline=None)
@given(grids, st.sampled_from([4, 8]))
def test_proximity_target_is_the_weighted_sum_of_dilation_rings(occupancy, connectivity):
    weights = (0.9, 0.5, 0.3)
    # eq. expansion_ring and pseudo_label, spelled out with scipy dilations.
    layers = [occupancy.astype(bool)]
    for _ in weights:
        layers.append(ndimage.binary_dilation(layers[-1], _structure(connectivity)))
    expected = layers[0].astype(float)
    for rho, inner, outer in zip(weights, layers[:-1], layers[1:]):
        expected += rho * (outer & ~inner)
    target = proximity_target(occupancy, ring_weights=weights, connectivity=connectivity)
    assert target.dtype == np.float32 and target.shape == occupancy.shape
    np.testing.assert_allclose(target, expected, atol=1e-7)


def test_geometric_prob_map_hand_checked():
    occupancy = np.zeros((1, 8), dtype=np.uint8)
    occupancy[0, 0] = 1
    np.testing.assert_allclose(geometric_prob_map(occupancy, radius=4.0)[0],
                               [1.0, 0.75, 0.5, 0.25, 0, 0, 0, 0])
    assert (geometric_prob_map(np.zeros((3, 3), np.uint8)) == 0).all()


@pytest.mark.parametrize("call", [
    lambda: dilate(np.zeros((2, 2)), -1),
    lambda: dilate(np.zeros((2, 2)), 1, connectivity=6),
    lambda: proximity_target(np.zeros((2, 2)), ring_weights=(0.2, 0.5)),
    lambda: proximity_target(np.zeros((2, 2)), ring_weights=(1.5,)),
    lambda: obstacle_distance(np.zeros(4)),
    lambda: obstacle_distance(np.zeros((0, 3))),
    lambda: obstacle_distance(np.full((2, 2), 255)),  # an image, not 0/1: refused as by the planner
    lambda: dilate(np.array([[0, 2], [0, 0]])),
    lambda: geometric_prob_map(np.zeros((2, 2)), radius=0),
])
def test_bad_arguments_raise_value_error(call):
    with pytest.raises(ValueError):
        call()


@pytest.mark.parametrize("border", ["free", "obstacle"])
def test_cost_stack_equals_the_one_map_functions(border):
    """The compiled stack form (plan_many's threads use it) gives, value for
    value, geometric_prob_map and proximity_target map by map; a map that is
    not 0/1 gets zeros; maps of any numeric dtype."""
    from vikpath.costs.costmaps import cost_stack, geometric_prob_map, obstacle_distance, proximity_target

    rng = np.random.default_rng(61)
    maps = (rng.random((12, 17, 23)) < rng.uniform(0, 0.5, (12, 1, 1))).astype(np.uint8)
    maps[3] = 0  # no obstacle at all
    maps[5] = 1  # all obstacle
    bad = maps.astype(np.float64)
    bad[7, 2, 2] = 0.5
    for stack in (maps, maps.astype(np.int64), bad):
        geometric = cost_stack(stack, "geometric", border=border)
        target = cost_stack(stack, "target", border=border)
        assert geometric.dtype == target.dtype == np.float64
        for i, occupancy in enumerate(maps):
            if stack is bad and i == 7:
                assert not geometric[i].any() and not target[i].any()
                continue
            distance = obstacle_distance(occupancy, border=border)
            np.testing.assert_array_equal(geometric[i], geometric_prob_map(occupancy, distance=distance))
            np.testing.assert_array_equal(target[i], proximity_target(occupancy, border=border).astype(np.float64))
