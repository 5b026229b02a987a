"""Which map and which P a plan used, said in its answer, and a P file that
does not fit how the plan reads the map refused (issue 29 #5)."""

import json

import numpy as np
from support import OCCUPANCY, assert_bad_input, run, runner

from conftest import write_ros_map
from vikpath.cli.app import app
from vikpath.io.store import write_map_store, write_prob_store


def test_a_store_of_many_maps_needs_an_index(tmp_path):
    store = tmp_path / "maps.h5"
    write_map_store(store, {"test": {"maps": np.stack([OCCUPANCY, OCCUPANCY])}})
    assert_bad_input(run(store, "--start", "0,0", "--goal", "7,0"),
                     f"{store} holds 2 maps in split 'test': say which, e.g. {store}:test/0")
    assert run(f"{store}:test/1", "--start", "0,0", "--goal", "7,0").exit_code == 0
    one = tmp_path / "one.h5"
    write_map_store(one, {"test": {"maps": OCCUPANCY[None]}})
    assert run(one, "--start", "0,0", "--goal", "7,0").exit_code == 0


def test_the_answer_names_the_p_field_and_the_model_that_made_it(tmp_path):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    prob = tmp_path / "P.h5"
    write_prob_store(prob, {"test": np.zeros((1, *OCCUPANCY.shape), dtype=np.float32)},
                     attrs={"model_sha256": "ab" * 32, "model_path": "/models/mine.pt"})
    answer = json.loads(run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0", "--cost", prob).stdout)
    assert answer["settings"]["prob_map"] == {"file": f"{prob}:test/0", "model": "mine.pt sha256:abababababab"}
    np.save(tmp_path / "P.npy", np.zeros(OCCUPANCY.shape))
    answer = json.loads(run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0",
                            "--cost", tmp_path / "P.npy").stdout)
    assert answer["settings"]["prob_map"] == {"file": str(tmp_path / "P.npy")}


def _ros_room(tmp_path):
    image = np.full((12, 12), 254, dtype=np.uint8)
    image[0:9, 5] = 0          # a wall, open at the bottom
    image[2:5, 8:11] = 205     # unknown space
    return write_ros_map(tmp_path, image, resolution=0.1)


def _probmap(*args):
    result = runner.invoke(app, ["probmap", *map(str, args)])
    assert result.exit_code == 0, result.output


def test_a_p_made_reading_unknown_cells_otherwise_is_refused(tmp_path):
    room = _ros_room(tmp_path)
    _probmap(room, "--out", tmp_path / "P-obstacle.h5")
    _probmap(room, "--unknown", "infer", "--out", tmp_path / "P-infer.h5")
    _probmap(room, "--unknown", "free", "--out", tmp_path / "P-free.h5")
    plan = ["--start", "0,11", "--goal", "11,11"]
    assert_bad_input(run(room, *plan, "--unknown", "infer", "--cost", tmp_path / "P-obstacle.h5"),
                     "its P was made with --unknown obstacle, this plan reads the map with --unknown infer")
    assert_bad_input(run(room, *plan, "--cost", tmp_path / "P-free.h5"),
                     "its P was made with --unknown free, this plan reads the map with --unknown obstacle")
    assert_bad_input(run(room, *plan, "--cost", tmp_path / "P-infer.h5"), "--unknown infer")
    for store, unknown in (("P-obstacle.h5", "obstacle"), ("P-infer.h5", "infer"), ("P-free.h5", "free")):
        result = run(room, *plan, "--unknown", unknown, "--cost", tmp_path / store)
        assert result.exit_code == 0, result.output
        assert json.loads(result.stdout)["settings"]["prob_map"]["unknown"] == unknown


def test_a_p_of_a_whole_map_is_refused_for_a_partly_observed_one(tmp_path):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    seen = np.ones_like(OCCUPANCY)
    seen[0:3, 5:7] = 0
    np.save(tmp_path / "seen.npy", seen)
    write_prob_store(tmp_path / "P.h5", {"test": np.zeros((1, *OCCUPANCY.shape), dtype=np.float32)})
    assert_bad_input(run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0", "--cost", tmp_path / "P.h5",
                         "--visible", tmp_path / "seen.npy"),
                     "its P was made without the unknown cells", "vikpath probmap MAP --visible")
