"""Files named on the command line, read by vikpath/io/maps.py and the P rule
of vikpath/io/store.py (issue 29, items 8 and 10): a folder is a folder, an
.npz's array is named FILE.npz:NAME, and a P from --cost FILE.npy meets the
rule of a P in a P store."""

import h5py
import numpy as np
import pytest
from support import OCCUPANCY, assert_bad_input, run

from vikpath.io.store import PROB_FORMAT


@pytest.mark.parametrize("name", ["maps.png", "room.yaml", "maps.npy"])
def test_a_folder_given_as_a_map_is_a_folder(tmp_path, name):
    folder = tmp_path / name
    folder.mkdir()
    result = run(folder, "--start", "0,0", "--goal", "7,0")
    assert_bad_input(result, f"vikpath: error: {folder} is a folder, not a file")
    assert "no such file" not in result.stderr


def test_visible_names_an_array_of_an_npz(tmp_path):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    masks = tmp_path / "masks.npz"
    np.savez(masks, a=np.ones(OCCUPANCY.shape, np.uint8), b=np.zeros(OCCUPANCY.shape, np.uint8))
    plain = run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0", "--visible", masks)
    assert_bad_input(plain, f"{masks} holds 2 arrays (a, b); pick one with {masks}:NAME")
    named = run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0", "--visible", f"{masks}:a")
    assert named.exit_code == 0, named.output
    absent = run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0", "--visible", f"{masks}:c")
    assert_bad_input(absent, f"{masks} has no array 'c' (it holds a, b)")


def test_a_map_names_an_array_of_an_npz(tmp_path):
    maps = tmp_path / "maps.npz"
    np.savez(maps, walled=OCCUPANCY, open=np.zeros_like(OCCUPANCY))
    walled = run(f"{maps}:walled", "--start", "0,0", "--goal", "7,0")
    opened = run(f"{maps}:open", "--start", "0,0", "--goal", "7,0")
    assert walled.exit_code == opened.exit_code == 0
    assert '"length": 7.0' in opened.stdout and '"length": 7.0' not in walled.stdout


@pytest.mark.parametrize("dtype", [np.int64, np.uint8, bool])
def test_cost_npy_of_ints_or_bools_is_refused_as_a_store_p_is(tmp_path, dtype):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    field = np.zeros(OCCUPANCY.shape, dtype=dtype)
    np.save(tmp_path / "P.npy", field)
    npy = run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0", "--cost", tmp_path / "P.npy")
    assert_bad_input(npy, f"--cost {tmp_path / 'P.npy'} holds {np.dtype(dtype)}; "
                          "expected P fields of floats in [0, 1]")
    with h5py.File(tmp_path / "P.h5", "w") as handle:
        handle.attrs["format"] = PROB_FORMAT
        handle.create_group("test").create_dataset("P", data=field[None])
    store = run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0", "--cost", tmp_path / "P.h5")
    assert_bad_input(store, f"test/P holds shape (1, 6, 8) of {np.dtype(dtype)}; expected (N, H, W) P fields "
                            "of floats in [0, 1]")


def test_cost_npy_values_follow_the_store_rule(tmp_path):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    np.save(tmp_path / "P.npy", np.full(OCCUPANCY.shape, 1.5))
    result = run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0", "--cost", tmp_path / "P.npy")
    assert_bad_input(result, f"--cost {tmp_path / 'P.npy'} holds values outside [0, 1] (range [1.5, 1.5])")
