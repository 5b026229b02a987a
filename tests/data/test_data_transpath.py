"""TransPath's XML examples and its maps/starts/goals.npy data layout."""

import numpy as np
import pytest
from data_reference import assert_tasks_valid

from vikpath.core.errors import InputError
from vikpath.data.builders import PrepareOptions, prepare
from vikpath.data.transpath import read_transpath_split, read_transpath_xml
from vikpath.io.store import read_maps, read_tasks


def test_real_xml_examples(shared_data):
    sample = read_transpath_xml(shared_data / "transpath_examples" / "heatmap_6_f.xml")
    assert sample.occupancy.shape == (64, 64) and sample.occupancy.dtype == np.uint8
    assert sample.start == (22, 4) and sample.goal == (25, 62)
    assert 0.1 < sample.occupancy.mean() < 0.4  # 1 = obstacle, the minority


def test_transpath_builder_on_the_examples(tmp_path, shared_data):
    out = tmp_path / "tp.h5"
    summary = prepare("transpath", shared_data / "transpath_examples", out, PrepareOptions(), progress=False)
    # 9 files: 3 tasks, each written with 3 targets (_f, _h, _k) on the same grid
    assert summary == {"test": {"maps": 3, "tasks": 3}}
    assert_tasks_valid(read_maps(out, "test"), read_tasks(out, "test"))


XML = """<?xml version="1.0" encoding="UTF-8" ?>
<root>
    <map>
        <startx>0</startx>
        <starty>0</starty>
        <goalx>{goalx}</goalx>
        <goaly>2</goaly>
        <width>3</width>
        <height>3</height>
        <grid>
            <row>0 0 0</row>
            <row>{middle}</row>
            <row>0 0 0</row>
        </grid>
    </map>
</root>
"""


def test_written_xml_and_its_errors(tmp_path):
    good = tmp_path / "good.xml"
    good.write_text(XML.format(goalx=2, middle="1 1 0"))
    sample = read_transpath_xml(good)
    assert sample.occupancy.tolist() == [[0, 0, 0], [1, 1, 0], [0, 0, 0]]
    assert sample.goal == (2, 2)
    cases = {
        "short.xml": (XML.format(goalx=2, middle="1 1"), r"short.xml:12: row 1 has 2 values"),
        "value.xml": (XML.format(goalx=2, middle="1 7 0"), r"value.xml:12: row 1 holds '7'"),
        "goal.xml": (XML.format(goalx=5, middle="0 0 0"), r"goal \(5, 2\) is outside"),
        "number.xml": (XML.format(goalx="x", middle="0 0 0"), r"number.xml:6: <goalx> is 'x'"),
        "cut.xml": (XML.format(goalx=2, middle="0 0 0")[:200], r"cut.xml:\d+: not well-formed"),
        "other.xml": ("<root><thing/></root>", "no <map> element"),
    }
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(InputError, match=message):
            read_transpath_xml(tmp_path / name)


def write_layout(root, count=4, seed=0):
    rng = np.random.default_rng(seed)
    for split in ("train", "val", "test"):
        folder = root / split
        folder.mkdir(parents=True)
        maps = np.zeros((count, 1, 8, 8), dtype=np.float32)
        maps[:, 0, 3, 1:7] = 1
        starts, goals = np.zeros_like(maps), np.zeros_like(maps)
        for index in range(count):
            starts[index, 0, 0, rng.integers(8)] = 1
            goals[index, 0, 7, rng.integers(8)] = 1
        for name, array in (("maps", maps), ("starts", starts), ("goals", goals)):
            np.save(folder / f"{name}.npy", array)
    return root


def test_layout_folder(tmp_path):
    root = write_layout(tmp_path / "TransPath_data")
    maps, tasks = read_transpath_split(root / "train")
    assert maps.shape == (4, 8, 8) and maps[0, 3, 1] == 1
    assert (tasks[:, 2] == 0).all() and (tasks[:, 4] == 7).all()  # start row 0, goal row 7
    out = tmp_path / "tp.h5"
    summary = prepare("transpath", root, out, PrepareOptions(), progress=False)
    assert summary["val"] == {"maps": 4, "tasks": 4}
    assert np.array_equal(read_tasks(out, "val"), read_transpath_split(root / "val")[1])


def test_broken_layout_files(tmp_path):
    root = write_layout(tmp_path / "data")
    np.save(root / "train" / "starts.npy", np.zeros((4, 1, 8, 8)))
    with pytest.raises(InputError, match=r"starts.npy: sample 0 is not one-hot"):
        read_transpath_split(root / "train")
    np.save(root / "val" / "goals.npy", np.zeros((3, 8, 8)))
    with pytest.raises(InputError, match=r"goals.npy: shape \(3, 8, 8\)"):
        read_transpath_split(root / "val")
    (root / "test" / "maps.npy").write_bytes(b"garbage")
    with pytest.raises(InputError, match=r"cannot read .*test/maps.npy"):
        read_transpath_split(root / "test")
    (root / "test" / "maps.npy").unlink()
    with pytest.raises(InputError, match="no maps.npy"):
        read_transpath_split(root / "test")
    blocked = write_layout(tmp_path / "blocked")
    maps = np.load(blocked / "train" / "maps.npy")
    maps[:, 0, 0, :] = 1
    np.save(blocked / "train" / "maps.npy", maps)
    with pytest.raises(InputError, match="start on an obstacle"):
        read_transpath_split(blocked / "train")
