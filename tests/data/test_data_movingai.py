"""MovingAI .map and .scen files, crops for City / Game, and the 'files'
builder, on files written here (no MovingAI data ships with the repo)."""

import numpy as np
import pytest
from data_reference import assert_tasks_valid
from scipy import ndimage

from vikpath.core.errors import InputError
from vikpath.data.builders import PrepareOptions, prepare
from vikpath.data.movingai import good_crop, random_crops, read_movingai_scen
from vikpath.io.maps import read_movingai_map
from vikpath.io.store import read_attributes, read_maps, read_tasks


def write_map(path, grid, *, header=True, newline="\n"):
    rows = ["".join("@" if cell else "." for cell in row) for row in grid]
    lines = (["type octile", f"height {len(rows)}", f"width {len(rows[0])}", "map"] if header else []) + rows
    path.write_bytes((newline.join(lines) + newline).encode())
    return path


def city_like(height, width, seed):
    """Blocks of buildings on a street grid."""
    rng = np.random.default_rng(seed)
    grid = np.zeros((height, width), dtype=np.uint8)
    for top in range(2, height - 8, 10):
        for left in range(2, width - 8, 10):
            h, w = rng.integers(3, 8, size=2)
            grid[top:top + h, left:left + w] = 1
    return grid


def test_map_reading_conventions(tmp_path):
    path = tmp_path / "a.map"
    path.write_bytes(b"type octile\r\nheight 2\r\nwidth 4\r\nmap\r\n.GTW\r\n@O.S\r\n")
    assert read_movingai_map(str(path)).tolist() == [[0, 0, 1, 1], [1, 1, 0, 0]]
    bare = write_map(tmp_path / "bare.map", np.eye(3, dtype=np.uint8), header=False)
    assert read_movingai_map(str(bare)).tolist() == np.eye(3).tolist()
    bad = tmp_path / "bad.map"
    bad.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n.x.\n")
    with pytest.raises(InputError, match=r"bad.map:6: unknown map character 'x'"):
        read_movingai_map(str(bad))
    ragged = tmp_path / "ragged.map"
    ragged.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n..\n")
    with pytest.raises(InputError, match=r"ragged.map:6: row has 2 cells, expected 3"):
        read_movingai_map(str(ragged))
    wrong = tmp_path / "wrong.map"
    wrong.write_text("type octile\nheight 5\nwidth 3\nmap\n...\n")
    with pytest.raises(InputError, match="header says height 5, the grid has 1"):
        read_movingai_map(str(wrong))


SCEN = "version 1\n0\tm.map\t6\t4\t0\t0\t5\t3\t7.24264\n1\tm.map\t6\t4\t5\t0\t0\t3\t6.0\n"


def test_scen_reading(tmp_path):
    path = tmp_path / "m.map.scen"
    path.write_text(SCEN)
    first, second = read_movingai_scen(path)
    assert first.map_name == "m.map" and (first.width, first.height) == (6, 4)
    assert first.start == (0, 0) and first.goal == (5, 3) and first.optimal_length == pytest.approx(7.24264)
    assert second.start == (5, 0)
    for text, message in (("version 1\n0\tm.map\t6\t4\t0\t0\t5\n", r":2: expected 9 fields"),
                          ("version 1\n0\tm.map\t6\t4\t0\t0\tx\t3\t1\n", r":2: .* must be integers"),
                          ("version 1\n0\tm.map\t6\t4\t0\t0\t9\t3\t1\n", r":2: goal 9,3 is outside")):
        path.write_text(text)
        with pytest.raises(InputError, match=message):
            read_movingai_scen(path)


def test_crops_keep_obstacle_fraction_and_connection():
    open_grid = np.zeros((10, 10), dtype=np.uint8)
    assert not good_crop(open_grid, 0.05, 0.6, 0.95)  # too few obstacles
    split = open_grid.copy()
    split[:, 4] = 1  # a wall cutting the free space in two halves
    assert not good_crop(split, 0.05, 0.6, 0.95) and good_crop(split, 0.05, 0.6, 0.4)
    grids = [city_like(100, 90, seed) for seed in range(3)]
    crops, origin = random_crops(grids, 30, 32, np.random.default_rng(1), min_obstacles=0.05,
                                 max_obstacles=0.6, min_connected=0.95)
    assert crops.shape == (30, 32, 32) and set(origin.tolist()) <= {0, 1, 2}
    assert len({c.tobytes() for c in crops}) == 30
    for crop in crops:
        labels, count = ndimage.label(crop == 0)
        assert 0.05 <= crop.mean() <= 0.6
        assert np.bincount(labels.ravel())[1:].max() >= 0.95 * (crop == 0).sum()
    with pytest.raises(InputError, match="only 0 of 3 crops"):
        random_crops([np.zeros((40, 40), np.uint8)], 3, 32, np.random.default_rng(0), min_obstacles=0.1,
                     max_obstacles=0.5, min_connected=0.9, max_tries_per_crop=5)


def test_city_builder_splits_by_source_map(tmp_path):
    import h5py

    folder = tmp_path / "street"
    folder.mkdir()
    for seed in range(4):
        write_map(folder / f"city{seed}.map", city_like(120, 110, seed), newline="\r\n")
    out = tmp_path / "city.h5"
    summary = prepare("city", folder, out, PrepareOptions(originals=40), progress=False)
    assert summary == {"test": {"maps": 40, "tasks": 40}}
    maps = read_maps(out, "test")
    assert maps.shape == (40, 64, 64)
    assert_tasks_valid(maps, read_tasks(out, "test")[::4])
    assert "crops of MovingAI" in read_attributes(out)["source"]
    spread = tmp_path / "spread.h5"
    prepare("game", folder, spread, PrepareOptions(originals=30, split_fractions=(0.5, 0.25, 0.25)),
            progress=False)
    with h5py.File(spread) as handle:
        used = [set(handle[s]["origin"][...].tolist()) for s in ("train", "val", "test")]
    assert not (used[0] & used[1] or used[0] & used[2] or used[1] & used[2])  # no leakage


def test_files_builder_with_scen_tasks(tmp_path):
    folder = tmp_path / "maps"
    folder.mkdir()
    grid = np.zeros((4, 6), dtype=np.uint8)
    grid[1, 1:5] = 1
    write_map(folder / "m.map", grid)
    (folder / "m.map.scen").write_text(SCEN)
    out = tmp_path / "files.h5"
    prepare("files", folder, out, PrepareOptions(split_fractions=(0, 0, 1)), progress=False)
    assert read_tasks(out, "test").tolist() == [[0, 0, 0, 5, 3], [0, 5, 0, 0, 3]]
    (folder / "m.map.scen").write_text("version 1\n0\tm.map\t6\t4\t1\t1\t5\t3\t1\n")
    with pytest.raises(InputError, match="start 1,1 of a m.map task is on an obstacle"):
        prepare("files", folder, out, PrepareOptions(), progress=False)
    write_map(folder / "n.map", np.zeros((5, 5), dtype=np.uint8))
    with pytest.raises(InputError, match="maps of different sizes"):
        prepare("files", folder, out, PrepareOptions(), progress=False)
