"""The HDF5 map store: round trip, layout, atomic writes, bad files."""

import h5py
import numpy as np
import pytest

from vikpath.core.errors import InputError
from vikpath.io.store import (
    FORMAT_VERSION,
    MAP_FORMAT,
    atomic_path,
    read_attributes,
    read_map,
    read_maps,
    read_prob_map,
    read_prob_maps,
    read_tasks,
    write_map_store,
    write_prob_store,
)


def test_round_trip_layout_and_attributes(tmp_path):
    rng = np.random.default_rng(0)
    maps = (rng.random((300, 16, 16)) < 0.2).astype(np.uint8)
    tasks = np.array([[0, 1, 2, 3, 4], [299, 0, 0, 15, 15]])
    path = tmp_path / "store.h5"
    write_map_store(path, {"train": {"maps": maps, "tasks": tasks, "origin": np.arange(300) // 3},
                           "test": {"maps": maps[:2]}},
                    attrs={"seed": 39, "settings": {"a": [1, 2]}})
    assert np.array_equal(read_maps(path, "train"), maps)
    assert np.array_equal(read_map(path, "train", 299), maps[299])
    assert read_tasks(path, "train").dtype == np.int32
    assert np.array_equal(read_tasks(path, "train"), tasks)
    assert read_tasks(path, "test").shape == (0, 5)
    attrs = read_attributes(path)
    assert attrs["format"] == MAP_FORMAT and attrs["format_version"] == FORMAT_VERSION
    assert attrs["seed"] == 39 and attrs["settings"] == '{"a": [1, 2]}'
    with h5py.File(path) as handle:
        dataset = handle["train/maps"]
        assert dataset.dtype == np.uint8 and dataset.compression == "gzip"
        assert dataset.chunks[1:] == (16, 16) and dataset.chunks[0] > 1  # whole maps, many per chunk
        assert np.array_equal(handle["train/origin"][...], np.arange(300) // 3)


def test_nonzero_values_become_obstacles_and_p_store(tmp_path):
    path = tmp_path / "m.h5"
    write_map_store(path, {"val": {"maps": np.array([[[0, 255], [3, 0]]])}})
    assert read_map(path, "val", 0).tolist() == [[0, 1], [1, 0]]
    p_path = tmp_path / "p.h5"
    write_prob_store(p_path, {"test": np.full((2, 2, 2), 0.25)})
    assert read_prob_map(p_path, "test", 1).dtype == np.float32
    with pytest.raises(InputError, match="is not a vikpath-maps file"):
        read_maps(p_path, "test")


@pytest.mark.parametrize("compress", [False, True])
def test_p_stores_are_raw_unless_asked_to_compress(tmp_path, compress):
    field = np.random.default_rng(0).random((40, 32, 32)).astype(np.float32)
    path = tmp_path / "p.h5"
    write_prob_store(path, {"val": field}, compress=compress)
    assert np.array_equal(read_prob_map(path, "val", 7), field[7])
    with h5py.File(path) as handle:
        assert handle["val/P"].compression == ("gzip" if compress else None)


def test_same_content_same_bytes(tmp_path):
    maps = np.zeros((5, 8, 8), dtype=np.uint8)
    for name in ("a.h5", "b.h5"):
        write_map_store(tmp_path / name, {"test": {"maps": maps}}, attrs={"seed": 1})
    assert (tmp_path / "a.h5").read_bytes() == (tmp_path / "b.h5").read_bytes()


def test_failed_write_leaves_nothing(tmp_path):
    target = tmp_path / "out.h5"
    with pytest.raises(ValueError, match="unknown split"):
        write_map_store(target, {"training": {"maps": np.zeros((1, 2, 2))}})
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError
    assert list(tmp_path.iterdir()) == []
    with atomic_path(target) as tmp:
        tmp.write_text("whole")
    assert target.read_text() == "whole" and target.stat().st_mode & 0o044  # not private


def test_bad_files_and_requests(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_maps(tmp_path / "missing.h5", "train")
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    with pytest.raises(InputError, match="junk.h5 as HDF5"):
        read_maps(junk, "train")
    path = tmp_path / "m.h5"
    write_map_store(path, {"test": {"maps": np.zeros((2, 3, 3))}})
    with pytest.raises(InputError, match="no split 'train' \\(it has: test\\)"):
        read_maps(path, "train")
    with pytest.raises(InputError, match="index 2 out of range"):
        read_map(path, "test", 2)
    with pytest.raises(ValueError, match="one row per map"):
        write_map_store(path, {"test": {"maps": np.zeros((2, 3, 3)), "origin": np.zeros(3)}})


def test_read_prob_maps_whole_split(tmp_path):
    rng = np.random.default_rng(1)
    fields = rng.random((7, 5, 6))
    path = tmp_path / "p.h5"
    write_prob_store(path, {"test": fields, "val": fields[:2]})
    prob = read_prob_maps(path, "test")
    assert prob.dtype == np.float32 and prob.shape == (7, 5, 6)
    assert np.array_equal(prob, fields.astype(np.float32))
    assert np.array_equal(read_prob_maps(path, "val"), prob[:2])
    with pytest.raises(InputError, match="no split 'train' \\(it has: val, test\\)"):
        read_prob_maps(path, "train")
    maps = tmp_path / "m.h5"
    write_map_store(maps, {"test": {"maps": np.zeros((1, 2, 2))}})
    with pytest.raises(InputError, match="is not a vikpath-probmaps file"):
        read_prob_maps(maps, "test")
