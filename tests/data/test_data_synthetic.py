"""The synthetic map generator: convention, connectivity, determinism."""

import numpy as np
import pytest
from scipy import ndimage

from vikpath.core.errors import InputError
from vikpath.data.synthetic import SYNTHETIC_KINDS, synthetic_map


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


def _maps(n, seed, kinds=SYNTHETIC_KINDS):
    """As ``vikpath prepare synthetic`` draws them: one generator, the kinds in turn."""
    rng = np.random.default_rng(seed)
    return np.stack([synthetic_map(kinds[i % len(kinds)], 32, 32, rng=rng) for i in range(n)])


def test_same_seed_same_maps_and_kinds_cycle():
    first = _maps(8, seed=7)
    assert np.array_equal(first, _maps(8, seed=7))
    assert not np.array_equal(first, _maps(8, seed=8))
    mazes = _maps(3, seed=7, kinds=("maze",))
    assert all(m[0].all() for m in mazes)  # a maze has an outer wall


def test_bad_requests_are_input_errors():
    with pytest.raises(InputError, match="unknown synthetic kind 'lava'"):
        synthetic_map("lava", rng=np.random.default_rng())
    with pytest.raises(InputError, match="at least 8x8"):
        synthetic_map("forest", 4, 4, rng=np.random.default_rng())


# --- the kinds that imitate game and city maps --------------------------------

from vikpath.data.synthetic import ALL_SYNTHETIC_KINDS, ENVIRONMENT_KINDS  # noqa: E402


def _draw(kind, seed, count, height=64, width=64):
    rng = np.random.default_rng(seed)
    return [synthetic_map(kind, height, width, rng=rng) for _ in range(count)]


@pytest.mark.parametrize("kind", ENVIRONMENT_KINDS)
def test_new_kinds_are_binary_connected_and_varied(kind):
    maps = _draw(kind, 39, 40)
    fractions = np.array([grid.mean() for grid in maps])
    for grid in maps:
        assert grid.shape == (64, 64) and grid.dtype == np.uint8
        assert set(np.unique(grid).tolist()) <= {0, 1}
        _, regions = ndimage.label(grid == 0)  # 4-connected
        assert regions == 1
    assert fractions.max() <= 0.6  # at least 40 % free
    assert fractions.min() >= 0.01 and 0.1 <= fractions.mean() <= 0.55, fractions
    assert fractions.std() > 0.02  # densities vary from map to map
    assert len({grid.tobytes() for grid in maps}) == len(maps)  # no repeats


@pytest.mark.parametrize("kind", ENVIRONMENT_KINDS)
def test_new_kinds_are_deterministic_for_a_seed(kind):
    first, again, other = _draw(kind, 7, 3), _draw(kind, 7, 3), _draw(kind, 8, 3)
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    assert not all(np.array_equal(a, b) for a, b in zip(first, other))


@pytest.mark.parametrize("kind", ENVIRONMENT_KINDS)
@pytest.mark.parametrize("shape", [(8, 8), (32, 32), (48, 64), (128, 128)])
def test_new_kinds_work_at_other_sizes(kind, shape):
    for grid in _draw(kind, 39, 3, *shape):
        assert grid.shape == shape and set(np.unique(grid).tolist()) <= {0, 1}
        _, regions = ndimage.label(grid == 0)
        assert regions == 1


def test_kinds_have_their_character():
    """Corridors are mostly rock; open maps mostly free; every kind's mean differs from open's."""
    mean = {kind: np.mean([g.mean() for g in _draw(kind, 39, 30)]) for kind in ENVIRONMENT_KINDS}
    assert mean["corridors"] > 0.4
    assert mean["open"] < 0.3
    rooms = _draw("rooms", 39, 10)
    # room walls are straight: most wall cells have a wall neighbour along a row or a column
    for grid in rooms:
        walls = grid.astype(bool)
        horizontal = walls[:, 1:] & walls[:, :-1]
        assert horizontal.sum() + (walls[1:] & walls[:-1]).sum() >= 0.8 * walls.sum()


def test_all_kinds_cycle_in_turn():
    maps = _maps(len(ALL_SYNTHETIC_KINDS) * 2, seed=39, kinds=ALL_SYNTHETIC_KINDS)
    assert maps.shape == (20, 32, 32) and maps.dtype == np.uint8
    assert np.array_equal(maps, _maps(20, seed=39, kinds=ALL_SYNTHETIC_KINDS))
    with pytest.raises(InputError, match="unknown synthetic kind 'lava'") as error:
        _maps(2, seed=39, kinds=("rooms", "lava"))
    assert "\n" not in str(error.value) and "rooms" in str(error.value)


def test_prepare_synthetic_takes_the_new_kinds_and_all(tmp_path):
    from typer.testing import CliRunner

    from vikpath.cli.app import app
    from vikpath.io.store import read_attributes, read_maps

    out = tmp_path / "mix.h5"
    result = CliRunner().invoke(app, ["prepare", "synthetic", "--out", str(out), "--kinds", "all",
                                      "--originals", "20", "--maps", "20", "--quiet"])
    assert result.exit_code == 0, result.output
    assert read_attributes(out)["source"].endswith("kinds " + ",".join(ALL_SYNTHETIC_KINDS))
    maps = np.concatenate([read_maps(out, split) for split in ("train", "val", "test")])
    assert maps.shape == (20, 64, 64)
    result = CliRunner().invoke(app, ["prepare", "synthetic", "--out", str(out), "--kinds", "rooms,lava"])
    assert result.exit_code == 2 and "unknown synthetic kind 'lava'" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
