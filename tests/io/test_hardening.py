"""Bad input of every kind: one line and exit 2 (or InputError in the API),
never a traceback, never non-JSON on stdout, never a silent wrong answer.

The corpus is made here: real stores, P stores and the micro model, then
truncated and bit-flipped at seeded places; numbers, query lines, YAML
values and option values come from hypothesis strategies.
"""

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image
from typer.testing import CliRunner

import vikpath
from conftest import MICRO_MODEL
from vikpath.cli.app import app
from vikpath.commands.plan_stream import parse_query
from vikpath.core.errors import InputError
from vikpath.io.rosmap import read_ros_yaml
from vikpath.io.store import (
    atomic_path,
    read_map,
    read_maps,
    read_prob_maps,
    read_tasks,
    remove_stale_temps,
    write_map_store,
    write_prob_store,
)

runner = CliRunner()
FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def strict_json(text: str):
    """``json.loads`` that refuses NaN and Infinity, as strict parsers do."""
    def refuse(word):
        raise ValueError(f"not JSON: {word}")
    return json.loads(text, parse_constant=refuse)


def assert_one_line_refusal(result, *fragments):
    """Exit 2, one ``vikpath: error:`` line on stderr, no traceback."""
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert result.exit_code == 2, (result.exit_code, result.output)
    lines = [line for line in result.stderr.splitlines() if not line.startswith("vikpath: first run:")]
    assert len(lines) == 1 and lines[0].startswith("vikpath: error:"), result.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def assert_answered_or_refused(result):
    """A correct answer (exit 0/1, strict JSON) or a one-line refusal."""
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    if result.exit_code == 2:
        assert_one_line_refusal(result)
    else:
        assert result.exit_code in (0, 1), result.output
        strict_json(result.stdout)


# --- numbers in text ------------------------------------------------------------------------

@FAST
@given(st.lists(st.one_of(st.integers(-2 ** 70, 2 ** 70).map(str), st.sampled_from(
    ["1_0", "1e308", "inf", "nan", "3.5", "", " 4 ", "9" * 400, "\ufffd"])), min_size=0, max_size=6))
def test_query_lines_parse_or_refuse_in_one_line(fields):
    text = ",".join(fields)
    try:
        query = parse_query(text)
    except InputError as error:
        assert "\n" not in str(error) and len(str(error)) < 300
        return
    if query is not None:
        assert all(isinstance(v, int) and abs(v) < 10 ** 18 for point in query for v in point)


# --- command-line values --------------------------------------------------------------------

@pytest.fixture
def map_png(tmp_path):
    occupancy = np.zeros((12, 16), dtype=np.uint8)
    occupancy[2:10, 7] = 1
    path = tmp_path / "map.png"
    Image.fromarray(np.where(occupancy == 1, 0, 255).astype(np.uint8)).save(path)
    return path


@pytest.mark.parametrize("option, value, fragment", [
    ("--w-o", "1_0", "--w-o"), ("--w-o", "nan", "--w-o"), ("--w-o", "1e308", "'--w-o': '1e308' is not a weight in [0, 100000]"),
    ("--w-s", "inf", "--w-s"), ("--w-h", "-1", "'--w-h': '-1' is not a weight in"), ("--threshold", "8.0", "--threshold"),
    ("--connectivity", "8.0", "--connectivity"), ("--start", "1_0,2", "--start"), ("--start", "1e308,2", "--start"),
    ("--start", "9" * 5000 + ",2", "more than 18 digits"), ("--max-memory", "lots", "--max-memory"),
    ("--bogus", "1", "No such option"),
])
def test_bad_option_values_are_one_line(map_png, option, value, fragment):
    args = ["plan", str(map_png), "--start", "0,0", "--goal", "15,0", "--cost", "geometric", option, value]
    assert_one_line_refusal(runner.invoke(app, args), fragment)


@FAST
@given(st.sampled_from(["--w-o", "--w-s", "--w-h", "--threshold", "--start", "--goal"]),
       st.one_of(st.text(max_size=12), st.floats().map(repr), st.integers(-2 ** 64, 2 ** 64).map(str)))
def test_any_option_value_is_answered_or_refused(map_png, option, value):
    if value.startswith("-") or not value.strip():
        value = "x" + value  # not taken for another option or lost as empty
    args = ["plan", str(map_png), "--start", "0,0", "--goal", "15,0", "--cost", "geometric", option, value]
    assert_answered_or_refused(runner.invoke(app, args))


# --- ROS YAML values ------------------------------------------------------------------------

YAML = {"image": "room.pgm", "resolution": "0.05", "origin": "[-1.0, 2.0, 0.0]", "negate": "0",
        "occupied_thresh": "0.65", "free_thresh": "0.196"}
NUMBERISH = st.one_of(st.floats().map(repr), st.sampled_from(
    ["1e-320", "1e308", "-0.05", "0", "1_0", ".inf", "[1e308, 0, 0]", "[1, 2]", "[a, b, c]", "2", "true", "'x'"]),
    st.text(max_size=10))


@FAST
@given(st.sampled_from(sorted(set(YAML) - {"image"})), NUMBERISH)
def test_ros_yaml_values_are_read_in_range_or_refused(tmp_path, key, value):
    path = tmp_path / "map.yaml"
    fields = dict(YAML, **{key: value.replace("\n", " ").replace("\r", " ")})
    path.write_text("".join(f"{k}: {v}\n" for k, v in fields.items()))
    try:
        meta = read_ros_yaml(path)
    except InputError as error:
        assert str(path) in str(error) and "\n" not in str(error)
        return
    assert 1e-6 <= meta.resolution <= 1e4 and all(np.isfinite(meta.origin))
    assert max(abs(meta.origin[0]), abs(meta.origin[1])) <= 1e7 and 0 <= meta.free_thresh < meta.occupied_thresh <= 1


def test_a_far_world_point_is_off_the_map_not_an_overflow(tmp_path):
    Image.fromarray(np.full((10, 20), 254, dtype=np.uint8)).save(tmp_path / "room.pgm")
    (tmp_path / "map.yaml").write_text("".join(f"{k}: {v}\n" for k, v in YAML.items()))
    result = runner.invoke(app, ["plan", str(tmp_path / "map.yaml"), "--world", "--cost", "geometric",
                                 "--start", "1e300,2.2", "--goal", "-0.5,2.2"])
    assert_one_line_refusal(result, "outside the map")


# --- the API --------------------------------------------------------------------------------

OCC = np.zeros((10, 10), dtype=np.uint8)
BAD_POINTS = [(np.inf, 3), (3, np.nan), (1.5, 2), (True, 2), ("1", 2), (2 ** 80, 1), (1, 2, 3), 5, None]


@pytest.mark.parametrize("point", BAD_POINTS, ids=repr)
def test_plan_refuses_bad_points_with_input_error(point):
    with pytest.raises(InputError, match="start"):
        vikpath.plan(OCC, point, (5, 5), prob_map="geometric")


def test_plan_many_gives_a_bad_query_its_own_error():
    starts = np.array([(0, 0), (np.inf, 3), (1, 1), (np.nan, 0)], dtype=float)
    goals = np.array([(5, 5), (5, 5), (6, 6), (5, 5)], dtype=float)
    results = vikpath.plan_many(OCC, starts, goals, prob_map="geometric")
    assert [r.error is None for r in results] == [True, False, True, False]
    assert results[2].found and results[2].path.tolist() == vikpath.plan(
        OCC, (1, 1), (6, 6), prob_map="geometric").path.tolist()


@pytest.mark.parametrize("options, fragment", [
    ({"connectivity": 8.0}, "connectivity must be an integer"), ({"connectivity": True}, "connectivity"),
    ({"w_o": 1e308}, "w_o must be in"), ({"w_s": float("nan")}, "w_s must be a finite number"),
    ({"w_h": "1"}, "w_h must be a number"), ({"w_o": 1 + 2j}, "w_o must be a number"),
    ({"prob_map": np.zeros((10, 10), complex)}, "real numbers"),
    ({"prob_map": np.full((10, 10), np.nan)}, "NaN"), ({"max_memory": 1000}, "needs about"),
])
def test_plan_refuses_bad_options(options, fragment):
    options = {"prob_map": "geometric", **options}
    with pytest.raises(InputError, match=re.escape(fragment)):
        vikpath.plan(OCC, (0, 0), (5, 5), **options)


@pytest.mark.parametrize("dtype", [np.float16, np.longdouble, ">f8", ">i4", np.bool_, np.int8])
def test_unusual_map_dtypes_plan_as_uint8(dtype):
    occupancy = OCC.astype(dtype)
    expected = vikpath.plan(OCC, (0, 0), (9, 9), prob_map="geometric").path.tolist()
    assert vikpath.plan(occupancy, (0, 0), (9, 9), prob_map="geometric").path.tolist() == expected
    assert vikpath.plan(occupancy, (0, 0), (9, 9), prob_map=np.zeros((10, 10), dtype)).found
    assert [r.found for r in vikpath.plan_many(occupancy[None], [(0, 0)], [(9, 9)], prob_map="geometric")] == [True]


def test_an_empty_stack_is_refused():
    with pytest.raises(InputError, match="empty"):
        vikpath.plan_many(np.zeros((2, 0, 5)), np.zeros((2, 2)), np.zeros((2, 2)))


def test_the_largest_weight_still_finds_the_path():
    occupancy = np.zeros((8, 8), dtype=np.uint8)
    occupancy[1:, 3] = 1
    for weight in ("w_o", "w_s", "w_h"):
        assert vikpath.plan(occupancy, (0, 7), (7, 7), prob_map="geometric", **{weight: 1e5}).found


# --- memory ---------------------------------------------------------------------------------

def test_max_memory_refuses_with_the_estimate(map_png):
    result = runner.invoke(app, ["plan", str(map_png), "--start", "0,0", "--goal", "15,0", "--cost",
                                 "geometric", "--max-memory", "10K"])
    assert_one_line_refusal(result, "needs about", "the limit is 10.0 KiB (--max-memory)")
    ok = runner.invoke(app, ["plan", str(map_png), "--start", "0,0", "--goal", "15,0", "--cost", "geometric",
                             "--max-memory", "1G"])
    assert ok.exit_code == 0, ok.output


# --- damaged files --------------------------------------------------------------------------

def _stores(folder: Path):
    rng = np.random.default_rng(39)
    maps = (rng.random((4, 16, 16)) < 0.2).astype(np.uint8)
    maps[:, 0, 0] = maps[:, 15, 15] = 0
    tasks = np.array([[i, 0, 0, 15, 15] for i in range(4)])
    write_map_store(folder / "maps.h5", {"test": {"maps": maps, "tasks": tasks}, "train": {"maps": maps}})
    write_prob_store(folder / "P.h5", {"test": rng.random((4, 16, 16))})
    return maps


def _damaged(original: Path, folder: Path, count: int, seed: int) -> list[Path]:
    """Copies of ``original``: truncated at several lengths, and with one byte
    flipped at seeded offsets."""
    data = original.read_bytes()
    rng = np.random.default_rng(seed)
    made = []
    for length in sorted({0, 8, 100, 512, 2048, len(data) // 3, len(data) // 2, len(data) - 1}):
        path = folder / f"{original.stem}.cut{length}{original.suffix}"
        path.write_bytes(data[:length])
        made.append(path)
    for offset in rng.integers(0, len(data), count):
        flipped = bytearray(data)
        flipped[offset] ^= 1 << int(rng.integers(8))
        path = folder / f"{original.stem}.flip{offset}{original.suffix}"
        path.write_bytes(bytes(flipped))
        made.append(path)
    return made


def _read_or_refuse(read, *args):
    try:
        return read(*args)
    except InputError as error:
        assert "\n" not in str(error)
        return None


def test_damaged_map_stores_read_right_or_are_refused(tmp_path):
    maps = _stores(tmp_path)
    for path in _damaged(tmp_path / "maps.h5", tmp_path, 60, seed=1):
        read = _read_or_refuse(read_maps, path, "test")
        if read is not None:  # the flip missed the data, or it is a value we check
            assert read.shape == maps.shape and set(np.unique(read)) <= {0, 1}
        tasks = _read_or_refuse(read_tasks, path, "test")
        if tasks is not None:
            assert tasks.shape[1] == 5 and (tasks[:, 0] < 4).all()
        one = _read_or_refuse(read_map, path, "test", 3)
        assert one is None or one.shape == (16, 16)


def test_damaged_p_stores_read_right_or_are_refused(tmp_path):
    _stores(tmp_path)
    for path in _damaged(tmp_path / "P.h5", tmp_path, 60, seed=2):
        read = _read_or_refuse(read_prob_maps, path, "test")
        if read is not None:
            assert read.shape == (4, 16, 16) and np.isfinite(read).all() and 0 <= read.min() <= read.max() <= 1


def test_damaged_stores_through_every_command(tmp_path):
    _stores(tmp_path)
    damaged = _damaged(tmp_path / "maps.h5", tmp_path, 6, seed=3)[2::3]
    for path in damaged:
        for args in (["plan", f"{path}:0", "--start", "0,0", "--goal", "15,15", "--cost", "geometric"],
                     ["inspect", str(path), "--json"],
                     ["eval", str(path), "--planners", "astar,vikpath", "--probmap", "geometric", "--quiet",
                      "--workers", "1"],
                     ["plan", f"{tmp_path / 'maps.h5'}:0", "--start", "0,0", "--goal", "15,15", "--cost",
                      f"{path}:0"]):
            result = runner.invoke(app, args)
            assert result.exception is None or isinstance(result.exception, SystemExit), (args, result.exception)
            assert result.exit_code in (0, 1, 2), (args, result.output)
            if result.exit_code == 2:
                assert_one_line_refusal(result)


def _malformed(folder: Path) -> dict:
    import h5py

    cases = {}

    def variant(name, change, source="maps.h5"):
        path = folder / f"{name}.h5"
        path.write_bytes((folder / source).read_bytes())
        with h5py.File(path, "a") as handle:
            change(handle)
        cases[name] = path

    def replace(handle, name, value):
        del handle[name]
        handle[name] = value

    variant("scalar_maps", lambda h: replace(h, "test/maps", np.uint8(3)))
    variant("split_is_a_dataset", lambda h: replace(h, "test", np.zeros(3)))
    variant("tasks_3_columns", lambda h: replace(h, "test/tasks", np.zeros((3, 3), int)))
    variant("float_maps", lambda h: replace(h, "test/maps", np.full((4, 16, 16), 0.5)))
    variant("maps_of_7", lambda h: replace(h, "test/maps", np.full((4, 16, 16), 7, np.uint8)))
    variant("task_off_the_map", lambda h: replace(h, "test/tasks", np.array([[0, 0, 0, 16, 3]])))
    variant("task_of_no_map", lambda h: replace(h, "test/tasks", np.array([[9, 0, 0, 1, 1]])))
    variant("no_format", lambda h: h.attrs.__delitem__("format"))
    variant("format_not_utf8", lambda h: h.attrs.__setitem__("format", np.bytes_(b"\xff\xfe")))
    variant("format_array", lambda h: h.attrs.__setitem__("format", ["vikpath-maps", "x"]))
    variant("format_version_99", lambda h: h.attrs.__setitem__("format_version", 99))
    variant("scalar_p", lambda h: replace(h, "test/P", np.float32(0.5)), source="P.h5")
    variant("nan_p", lambda h: replace(h, "test/P", np.full((4, 16, 16), np.nan, np.float32)), source="P.h5")
    variant("p_above_1", lambda h: replace(h, "test/P", np.full((4, 16, 16), 2, np.float32)), source="P.h5")
    variant("complex_p", lambda h: replace(h, "test/P", np.zeros((4, 16, 16), complex)), source="P.h5")
    return cases


@pytest.mark.parametrize("name", ["scalar_maps", "split_is_a_dataset", "tasks_3_columns", "float_maps", "maps_of_7",
                                  "task_off_the_map", "task_of_no_map", "no_format", "format_not_utf8",
                                  "format_array", "format_version_99"])
def test_malformed_map_stores_are_one_line(tmp_path, name):
    _stores(tmp_path)
    path = _malformed(tmp_path)[name]
    commands = [["eval", str(path), "--planners", "astar", "--probmap", "geometric", "--quiet", "--workers", "1"]]
    if "task" not in name:  # plan and probmap read the maps only
        commands.append(["plan", f"{path}:0", "--start", "0,0", "--goal", "15,15", "--cost", "geometric"])
        commands.append(["probmap", str(path), "--out", str(tmp_path / "P_out.h5")])
    for args in commands:
        assert_one_line_refusal(runner.invoke(app, args), path.name)


@pytest.mark.parametrize("name", ["scalar_p", "nan_p", "p_above_1", "complex_p"])
def test_malformed_p_stores_are_one_line(tmp_path, name):
    _stores(tmp_path)
    path = _malformed(tmp_path)[name]
    result = runner.invoke(app, ["plan", f"{tmp_path / 'maps.h5'}:0", "--start", "0,0", "--goal", "15,15",
                                 "--cost", str(path)])
    assert_one_line_refusal(result, path.name)
    result = runner.invoke(app, ["eval", str(tmp_path / "maps.h5"), "--probmap", str(path), "--planners",
                                 "vikpath", "--quiet", "--workers", "1"])
    assert_one_line_refusal(result, path.name)


def test_a_store_with_no_split_gives_no_empty_p_store(tmp_path):
    import h5py

    with h5py.File(tmp_path / "none.h5", "w") as handle:
        handle.attrs["format"] = "vikpath-maps"
        handle.attrs["format_version"] = 1
    result = runner.invoke(app, ["probmap", str(tmp_path / "none.h5"), "--out", str(tmp_path / "P.h5")])
    assert_one_line_refusal(result, "has no split")
    assert not (tmp_path / "P.h5").exists()


def test_an_npy_whose_header_promises_more_than_the_file_holds(tmp_path):
    path = tmp_path / "lying.npy"
    with open(path, "wb") as handle:
        np.lib.format.write_array_header_1_0(handle, {"descr": "|u1", "fortran_order": False,
                                                      "shape": (200000, 200000)})
        handle.write(bytes(100))
    result = runner.invoke(app, ["plan", str(path), "--start", "0,0", "--goal", "1,1", "--cost", "geometric"])
    assert_one_line_refusal(result, "shorter than its header says")


def test_a_p_store_is_not_matched_to_a_map_of_an_npy_stack(tmp_path):
    _stores(tmp_path)
    np.save(tmp_path / "stack.npy", np.zeros((3, 16, 16), np.uint8))
    result = runner.invoke(app, ["plan", f"{tmp_path / 'stack.npy'}:2", "--start", "0,0", "--goal", "5,5",
                                 "--cost", str(tmp_path / "P.h5")])
    assert_one_line_refusal(result, "it holds 4 P fields, not one; say which")


def test_damaged_model_files_load_right_or_are_refused(tmp_path):
    from vikpath.model.inference import load_model, predict_prob_maps

    for path in _damaged(MICRO_MODEL, tmp_path, 40, seed=4):
        model = _read_or_refuse(load_model, path)
        if model is not None:
            prob = _read_or_refuse(predict_prob_maps, model, OCC)
            assert prob is None or (np.isfinite(prob).all() and prob.min() >= 0 and prob.max() <= 1)


def test_model_files_with_bad_settings_or_weights_are_refused(tmp_path, monkeypatch):
    from vikpath.model import inference

    good = inference.read_model_arrays(MICRO_MODEL)
    cases = {
        "patch_size": dict(good, model_config=dict(good["model_config"], patch_size=0)),
        "not a multiple": dict(good, model_config=dict(good["model_config"], image_size=63)),
        "delta": dict(good, model_config=dict(good["model_config"], delta=0.0)),
        "NaN or infinite": dict(good, model_state={k: np.full_like(v, np.nan) if v.dtype.kind == "f" else v
                                                   for k, v in good["model_state"].items()}),
        "not a vikpath model": {"weights": 1},
    }
    for fragment, content in cases.items():
        path = tmp_path / f"{len(fragment)}.pt"
        path.write_bytes(MICRO_MODEL.read_bytes())
        monkeypatch.setattr(inference, "read_model_arrays", lambda _path, content=content: content)
        with pytest.raises(InputError, match=re.escape(fragment)):
            inference.load_model(path)
    huge = dict(good, model_state={k: v * np.float32(1e30) if v.dtype.kind == "f" else v
                                   for k, v in good["model_state"].items()})
    monkeypatch.setattr(inference, "read_model_arrays", lambda _path: huge)
    path = tmp_path / "huge.pt"
    path.write_bytes(MICRO_MODEL.read_bytes())
    with _no_warnings():  # overflow inside the numpy engine is refused, not warned about
        try:
            prob = inference.predict_prob_maps(inference.load_model(path), OCC)
            assert np.isfinite(prob).all()
        except InputError as error:
            assert "not finite" in str(error)
    zero = dict(good, model_state={k: np.zeros_like(v) for k, v in good["model_state"].items()})
    monkeypatch.setattr(inference, "read_model_arrays", lambda _path: zero)
    path = tmp_path / "zero.pt"
    path.write_bytes(MICRO_MODEL.read_bytes())
    try:
        prob = inference.predict_prob_maps(inference.load_model(path), OCC)
    except InputError as error:
        assert "not finite" in str(error) and "zero.pt" in str(error)
    else:
        assert np.isfinite(prob).all()


def _no_warnings():
    import warnings

    catcher = warnings.catch_warnings()

    class Strict:
        def __enter__(self):
            catcher.__enter__()
            warnings.simplefilter("error")

        def __exit__(self, *exc):
            return catcher.__exit__(*exc)

    return Strict()


def test_damaged_images_are_one_line(tmp_path):
    path = tmp_path / "map.png"
    Image.fromarray(np.full((40, 60), 255, dtype=np.uint8)).save(path)
    for damaged in _damaged(path, tmp_path, 20, seed=5):
        result = runner.invoke(app, ["plan", str(damaged), "--start", "0,0", "--goal", "5,5", "--cost", "geometric"])
        assert_answered_or_refused(result)


def test_an_image_above_the_size_rule_is_refused_from_its_header(tmp_path, monkeypatch):
    from vikpath.io import images

    path = tmp_path / "big.png"
    Image.new("1", (300, 200), 1).save(path)
    monkeypatch.setattr(images, "MAX_IMAGE_PIXELS", 300 * 200 - 1)
    result = runner.invoke(app, ["plan", str(path), "--start", "0,0", "--goal", "5,5", "--cost", "geometric"])
    assert_one_line_refusal(result, "300x200 pixels, more than vikpath reads")


def test_bad_shard_csvs_are_one_line(tmp_path):
    cases = {"garbage.csv": os.urandom(300), "settings.csv": b'# vikpath-eval {"a": 1}\nx,y\n',
             "nan.csv": b"# vikpath-eval NaN\n", "empty.csv": b""}
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        assert_one_line_refusal(runner.invoke(app, ["eval", str(tmp_path / name), "--merge"]), name)
    assert_one_line_refusal(runner.invoke(app, ["eval", str(tmp_path), "--merge"]))


# --- query streams --------------------------------------------------------------------------

@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.one_of(st.just("good"), st.sampled_from(
    ["1e308,0,1,1", "9" * 5000 + ",0,1,1", "1_0,0,1,1", "0,0,1", "", "# note", "\xff\xfe,1,1,1", "nan,1,1,1",
     "0,0,7,3", "-1,0,1,1"])), min_size=1, max_size=12))
def test_every_good_query_line_is_answered_despite_bad_ones(map_png, lines):
    text = "\n".join("0,0,15,0" if line == "good" else line for line in lines) + "\n"
    result = runner.invoke(app, ["plan", str(map_png), "--queries", "-", "--cost", "geometric"], input=text)
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    answers = [strict_json(line) for line in result.stdout.splitlines()]
    expected = [i + 1 for i, line in enumerate(text.splitlines()) if line.split("#")[0].strip()]
    assert [a["line"] for a in answers] == expected
    for answer, line in zip(answers, [line for line in lines if line.split("#")[0].strip()]):
        assert ("error" not in answer and answer["found"]) if line == "good" else "error" in answer


# --- outputs --------------------------------------------------------------------------------

def test_a_stale_temporary_file_is_removed_and_a_live_ones_kept(tmp_path):
    target = tmp_path / "P.h5"
    dead = tmp_path / ".P.h5.vikpath-999999999-abcd1234.tmp"
    alive = tmp_path / f".P.h5.vikpath-{os.getpid()}-abcd1234.tmp"
    other = tmp_path / ".Q.h5.vikpath-999999999-abcd1234.tmp"
    for path in (dead, alive, other):
        path.write_bytes(b"half")
    assert remove_stale_temps(target) == [dead]
    with atomic_path(target) as tmp:
        Path(tmp).write_bytes(b"done")
    assert target.read_bytes() == b"done" and alive.exists() and other.exists()


def test_write_errors_name_the_output_not_its_temporary_file(tmp_path, monkeypatch, map_png):
    def refuse(source, target):
        raise PermissionError(13, "Permission denied", str(source))

    monkeypatch.setattr(os, "replace", refuse)
    out = tmp_path / "picture.png"
    result = runner.invoke(app, ["plan", str(map_png), "--start", "0,0", "--goal", "15,0", "--cost", "geometric",
                                 "--render", str(out)])
    assert_one_line_refusal(result, f"cannot write {out}: Permission denied")
    assert not list(tmp_path.glob(".picture.png.*"))


def test_an_output_is_never_a_device_or_a_pipe(tmp_path, map_png):
    pipe = tmp_path / "pipe.png"
    os.mkfifo(pipe)
    result = runner.invoke(app, ["plan", str(map_png), "--start", "0,0", "--goal", "15,0", "--cost", "geometric",
                                 "--render", str(pipe)])
    assert_one_line_refusal(result, "not a regular file")
    assert pipe.is_fifo()


def test_a_store_the_disk_cannot_hold_is_refused_before_writing(tmp_path, monkeypatch, map_png):
    import shutil
    from collections import namedtuple

    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda _path: usage(10 ** 6, 10 ** 6 - 1000, 1000))
    result = runner.invoke(app, ["probmap", str(map_png), "--out", str(tmp_path / "P.h5")])
    assert_one_line_refusal(result, "the disk has")
    assert not list(tmp_path.glob("*.h5")) and not list(tmp_path.glob(".P.h5*"))


def test_outputs_are_checked_before_the_work(tmp_path, map_png):
    (tmp_path / "folder.h5").mkdir()
    result = runner.invoke(app, ["probmap", str(map_png), "--out", str(tmp_path / "folder.h5")])
    assert_one_line_refusal(result, "it is a folder")
    blocked = tmp_path / "file"
    blocked.write_text("x")
    result = runner.invoke(app, ["probmap", str(map_png), "--out", str(blocked / "P.h5")])
    assert_one_line_refusal(result, "is not a folder")
