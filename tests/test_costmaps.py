"""Dilation, distance transform, proximity target and geometric P against scipy."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from reference import euclidean_distance
from vikpath.costmaps import (dilate, geometric_prob_map, obstacle_distance,
                              proximity_target)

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
