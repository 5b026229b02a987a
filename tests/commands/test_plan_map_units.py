"""What `vikpath plan` says of a map's distances and cells in the user's unit
(vikpath/commands/plan.py: PlanMap, load_plan_map, load_prob_map; issue 29,
items 6, 7 and 8): metres when metres were given on a ROS map, cells otherwise,
and the same words for a cell and for metres."""

import h5py
import numpy as np
import pytest
from support import OCCUPANCY, assert_bad_input, run, write_map_yaml

from vikpath.io.store import PROB_FORMAT


def ros_map(folder, side=20):
    """A side x side ROS map, 0.05 m a cell: an obstacle block in the middle and
    unknown cells (grey 128) in the top-left 3x3 corner."""
    pixels = np.full((side, side), 254, dtype=np.uint8)
    middle = side // 2
    pixels[middle - side // 10:middle + side // 10, middle - side // 10:middle + side // 10] = 0
    pixels[0:3, 0:3] = 128
    return write_map_yaml(folder, "room", pixels=pixels, resolution=0.05)


@pytest.fixture
def npy(tmp_path):
    path = tmp_path / "map.npy"
    np.save(path, OCCUPANCY)
    return path


def test_robot_radius_in_metres_with_cells_is_said_in_metres(tmp_path):
    result = run(ros_map(tmp_path, 200), "--start", "75,75", "--goal", "150,150", "--robot-radius", "11")
    assert_bad_input(result, "--start (75, 75) is 0.354 m (7.07 cells) from the nearest obstacle or unknown cell, "
                             "closer than --robot-radius 11 m")
    assert "220" not in result.stderr


def test_robot_radius_in_cells_is_said_in_cells(npy):
    result = run(npy, "--start", "0,0", "--goal", "7,5", "--robot-radius", "4")
    assert_bad_input(result, "--start (0, 0) is 3 cells from the nearest obstacle, closer than --robot-radius 4 cells")


@pytest.mark.parametrize("option, value, message", [
    ("--robot-radius", "1e5", "--robot-radius 100000 m is more than the 20x20 map's width + height (2 m)"),
    ("--clearance", "11", "--clearance 11 m is more than the 20x20 map's longer side (1 m)"),
])
def test_distance_out_of_range_on_a_ros_map_is_metres(tmp_path, option, value, message):
    result = run(ros_map(tmp_path), "--start", "15,15", "--goal", "18,1", option, value)
    assert_bad_input(result, message)
    assert "robot_radius" not in result.stderr and "clearance must" not in result.stderr


@pytest.mark.parametrize("option, value, message", [
    ("--robot-radius", "1e5", "--robot-radius 100000 cells is more than the 8x6 map's width + height (14 cells)"),
    ("--clearance", "9", "--clearance 9 cells is more than the 8x6 map's longer side (8 cells)"),
])
def test_distance_out_of_range_on_cells_is_cells(npy, option, value, message):
    assert_bad_input(run(npy, "--start", "0,0", "--goal", "7,0", option, value), message)


def test_unknown_cell_same_words_in_cells_and_in_metres(tmp_path):
    path = ros_map(tmp_path)
    cells = run(path, "--start", "1,1", "--goal", "15,15")
    assert_bad_input(cells, "--start (1, 1) is on a cell not known to be free (use --unknown free to allow it)")
    metres = run(path, "--world", "--start", "0.075,0.925", "--goal", "0.75,0.25")
    assert_bad_input(metres, "--start 0.075,0.925 m (cell 1,1) is on a cell not known to be free "
                             "(use --unknown free to allow it)")
    assert run(path, "--start", "1,1", "--goal", "15,15", "--unknown", "free").exit_code == 0


@pytest.mark.parametrize("data, shown", [(np.zeros((6, 8), np.float32), "shape (6, 8) of float32"),
                                         (np.array([b"abc"] * 120), "shape (120,) of |S3")])
def test_a_p_store_of_the_wrong_shape_is_refused_before_it_is_counted(npy, tmp_path, data, shown):
    store = tmp_path / "P.h5"
    with h5py.File(store, "w") as handle:
        handle.attrs["format"] = PROB_FORMAT
        handle.create_group("test").create_dataset("P", data=data)
    result = run(npy, "--start", "0,0", "--goal", "7,0", "--cost", store)
    assert_bad_input(result, f"test/P holds {shown}; expected (N, H, W) P fields of floats in [0, 1]")
    assert "P fields, not one" not in result.stderr
