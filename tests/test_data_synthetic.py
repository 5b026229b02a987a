"""The synthetic map generator: convention, connectivity, determinism."""

import numpy as np
import pytest
from scipy import ndimage

from vikpath.data.synthetic import SYNTHETIC_KINDS, synthetic_map, synthetic_maps
from vikpath.errors import InputError


@pytest.mark.parametrize("kind", SYNTHETIC_KINDS)
def test_each_kind_is_binary_with_one_connected_free_region(kind):
    rng = np.random.default_rng(39)
    for _ in range(5):
        grid = synthetic_map(kind, 64, 48, rng=rng)
        assert grid.shape == (64, 48) and grid.dtype == np.uint8
        assert set(np.unique(grid).tolist()) <= {0, 1}
        assert (grid == 0).mean() >= 0.4  # 0 = free, and most of the map is free
        _, regions = ndimage.label(grid == 0)  # 4-connected
        assert regions == 1


def test_same_seed_same_maps_and_kinds_cycle():
    first = synthetic_maps(8, 32, 32, seed=7)
    assert np.array_equal(first, synthetic_maps(8, 32, 32, seed=7))
    assert not np.array_equal(first, synthetic_maps(8, 32, 32, seed=8))
    assert synthetic_maps(0).shape == (0, 64, 64)
    mazes = synthetic_maps(3, 32, 32, kinds=("maze",))
    assert all(m[0].all() for m in mazes)  # a maze has an outer wall


def test_bad_requests_are_input_errors():
    with pytest.raises(InputError, match="unknown synthetic kind 'lava'"):
        synthetic_map("lava", rng=np.random.default_rng())
    with pytest.raises(InputError, match="at least 8x8"):
        synthetic_map("forest", 4, 4, rng=np.random.default_rng())
    with pytest.raises(InputError, match="-1"):
        synthetic_maps(-1)
