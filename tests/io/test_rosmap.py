"""ROS map_server maps (vikpath/rosmap.py): Nav2's loader reproduced cell for
cell against a plain-Python reference, cells <-> metres, and `vikpath plan
MAP.yaml` (with --unknown and --world) end to end, errors included."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from typer.testing import CliRunner

from vikpath.cli.app import app
from vikpath.core.errors import InputError
from vikpath.io.maps import load_map
from vikpath.io.rosmap import MapGeometry, cell_to_world, read_ros_map, read_ros_yaml, world_to_cell
from vikpath.io.store import read_maps

runner = CliRunner()


# --- the reference: Nav2's loader, one pixel at a time ---------------------------------------
#
# Written from the rules in shared/data/README.md ("ros/"), with two points
# taken from nav2_map_server/src/map_io.cpp where the README is loose:
# the comparisons are strict (`occupied_thresh < occ`, `occ < free_thresh`;
# the README writes >= and <=), and in trinary mode an alpha channel is
# averaged in with the colour instead of making the pixel unknown (scale mode
# does make a not-opaque pixel unknown). Nav2 stores the rows bottom-up:
# data[width * (height - y - 1) + x] for image row y.

def reference_cell(v, *, mode, negate, occupied_thresh, free_thresh, alpha=None, maxval=255):
    """Nav2's occupancy value of one grey pixel ``v`` (0..maxval), alpha 0..255 or None."""
    if mode == "trinary" and alpha is not None:
        shade = (3 * v + alpha) / 4 / 255      # R, G, B and alpha averaged
    else:
        shade = v / maxval
    if mode == "raw":
        value = math.floor(shade * 255 + 0.5)   # v itself for 8-bit images
        return value if 0 <= value <= 100 else -1
    p = shade if negate else 1.0 - shade
    if mode == "scale" and alpha is not None and alpha != 255:
        return -1
    if p > occupied_thresh:
        return 100
    if p < free_thresh:
        return 0
    if mode == "trinary":
        return -1
    return round((p - free_thresh) / (occupied_thresh - free_thresh) * 100.0)  # halves to even, as rint


def reference_map(pixels, alphas=None, *, maxval=255, **rules):
    """Nav2's OccupancyGrid data for an image (a list of rows, top row first),
    reshaped to rows bottom-up: ``[row_from_bottom][col]``."""
    height, width = len(pixels), len(pixels[0])
    data = [None] * (width * height)
    for y in range(height):
        for x in range(width):
            alpha = None if alphas is None else alphas[y][x]
            data[width * (height - y - 1) + x] = reference_cell(pixels[y][x], alpha=alpha,
                                                                maxval=maxval, **rules)
    return [data[row * width:(row + 1) * width] for row in range(height)]


def read_pgm(path):
    """A binary PGM (P5) as a list of rows, parsed here without Pillow."""
    data = Path(path).read_bytes()
    fields, position = [], 0
    while len(fields) < 4:
        while data[position:position + 1].isspace():
            position += 1
        if data[position:position + 1] == b"#":
            position = data.index(b"\n", position)
            continue
        end = position
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[position:end])
        position = end
    assert fields[0] == b"P5"
    width, height, maxval = (int(field) for field in fields[1:])
    position += 1  # the single blank after maxval
    size = 2 if maxval > 255 else 1
    samples = [int.from_bytes(data[position + i * size:position + (i + 1) * size], "big")
               for i in range(width * height)]
    return [samples[row * width:(row + 1) * width] for row in range(height)], maxval


def assert_matches_reference(yaml_path, pixels, alphas=None, maxval=255):
    loaded = read_ros_map(yaml_path)
    meta = loaded.metadata
    expected = reference_map(pixels, alphas, maxval=maxval, mode=meta.mode, negate=meta.negate,
                             occupied_thresh=meta.occupied_thresh, free_thresh=meta.free_thresh)
    got = loaded.values[::-1].tolist()  # our rows run top-down, Nav2's bottom-up
    mismatches = [(row, col, got[row][col], expected[row][col])
                  for row in range(len(got)) for col in range(len(got[0]))
                  if got[row][col] != expected[row][col]]
    assert not mismatches, f"{len(mismatches)} cells differ, e.g. (row from bottom, col, ours, Nav2's) {mismatches[:5]}"
    return loaded


# --- the two real Nav2 maps -----------------------------------------------------------------

@pytest.mark.parametrize("name", ["depot", "tb3_sandbox"])
def test_real_maps_match_the_reference_cell_for_cell(shared_data, name):
    yaml_path = shared_data / "ros" / f"{name}.yaml"
    pixels, maxval = read_pgm(yaml_path.with_suffix(".pgm"))
    loaded = assert_matches_reference(yaml_path, pixels, maxval=maxval)
    assert loaded.values.shape == (len(pixels), len(pixels[0]))


def test_depot_free_thresh_quirk_and_tb3_unknown(shared_data):
    """depot's free_thresh 0.25 makes its 205 ('unknown') pixels free, as in
    Nav2; tb3_sandbox's 0.196 keeps them unknown."""
    depot = read_ros_map(shared_data / "ros" / "depot.yaml")
    depot_pixels = np.asarray(read_pgm(shared_data / "ros" / "depot.pgm")[0])
    assert depot.values.shape == (307, 604)
    assert (depot.values[depot_pixels == 205] == 0).all() and (depot.values != -1).all()
    assert np.array_equal(depot.occupancy(), depot_pixels == 0)
    sandbox = read_ros_map(shared_data / "ros" / "tb3_sandbox.yaml")
    sandbox_pixels = np.asarray(read_pgm(shared_data / "ros" / "tb3_sandbox.pgm")[0])
    assert (sandbox.values[sandbox_pixels == 205] == -1).all()
    assert np.count_nonzero(sandbox.values == -1) == np.count_nonzero(sandbox_pixels == 205) > 0
    assert np.array_equal(sandbox.occupancy("obstacle"), sandbox_pixels != 254)
    assert np.array_equal(sandbox.occupancy("free"), sandbox_pixels == 0)
    assert sandbox.geometry.origin == (-10.0, -10.0, 0.0) and sandbox.metadata.resolution == 0.05


# --- synthetic maps in every mode -----------------------------------------------------------

def boundary(level, negate):
    """The threshold that pixel ``level`` sits exactly on, computed as Nav2 computes p."""
    return level / 255 if negate else 1.0 - level / 255


THRESHOLDS = {
    "nav2 defaults": lambda negate: (0.65, 0.25),
    "tb3": lambda negate: (0.65, 0.196),
    # pixel 89 exactly on occupied_thresh, pixel 204 exactly on free_thresh (51, 166 with negate)
    "on a pixel": lambda negate: (boundary(166 if negate else 89, negate),
                                  boundary(51 if negate else 204, negate)),
    "extremes": lambda negate: (1.0, 0.0),
    "narrow": lambda negate: (0.5 + 1e-9, 0.5),
}


@pytest.mark.parametrize("mode", [None, "trinary", "scale", "raw"])
@pytest.mark.parametrize("negate", [0, 1])
@pytest.mark.parametrize("thresholds", sorted(THRESHOLDS))
def test_synthetic_maps_match_the_reference(tmp_path, mode, negate, thresholds):
    occupied, free = THRESHOLDS[thresholds](negate)
    yaml_path = write_ros_map(tmp_path, mode=mode, negate=negate, occupied_thresh=occupied,
                              free_thresh=free)
    loaded = assert_matches_reference(yaml_path, ALL_LEVELS.tolist())
    assert loaded.metadata.mode == (mode or "trinary")


def test_thresholds_are_strict_as_in_nav2(tmp_path):
    """A pixel exactly on a threshold is unknown (map_io.cpp compares strictly)."""
    yaml_path = write_ros_map(tmp_path, occupied_thresh=boundary(89, 0), free_thresh=boundary(204, 0))
    values = read_ros_map(yaml_path).values
    level = lambda v: values[v // 16, v % 16]  # noqa: E731
    assert (level(88), level(89), level(90)) == (100, -1, -1)
    assert (level(203), level(204), level(205)) == (-1, -1, 0)
    extremes = read_ros_map(write_ros_map(tmp_path / "x", occupied_thresh=1.0, free_thresh=0.0)).values
    assert (extremes == -1).all()  # even black (p = 1) and white (p = 0): nothing is beyond 1 or 0


def test_depot_quirk_on_a_synthetic_map(tmp_path):
    pixels = np.array([[254, 205, 0]], dtype=np.uint8)
    as_depot = read_ros_map(write_ros_map(tmp_path / "a", pixels=pixels, free_thresh=0.25)).values
    as_tb3 = read_ros_map(write_ros_map(tmp_path / "b", pixels=pixels, free_thresh=0.196)).values
    assert as_depot.tolist() == [[0, 0, 100]] and as_tb3.tolist() == [[0, -1, 100]]


@pytest.mark.parametrize("mode", ["trinary", "scale", "raw"])
def test_sixteen_bit_pgm(tmp_path, mode):
    pixels = np.linspace(0, 65535, 64).astype(np.int64).reshape(8, 8)
    pixels[0, :4] = [100, 101, 25700, 25957]  # raw: around the 100 (= 25700 / 257) limit
    yaml_path = write_ros_map(tmp_path, pixels=pixels, maxval=65535, mode=mode)
    assert_matches_reference(yaml_path, pixels.tolist(), maxval=65535)


@pytest.mark.parametrize("mode", ["trinary", "scale", "raw"])
def test_png_with_alpha(tmp_path, mode):
    """Grey + alpha: trinary averages alpha in, scale makes any transparency unknown."""
    rng = np.random.default_rng(7)
    grey = rng.integers(0, 256, (12, 12)).astype(np.uint8)
    alpha = rng.choice([0, 128, 254, 255], (12, 12)).astype(np.uint8)
    Image.fromarray(np.stack([grey, alpha], axis=2), mode="LA").save(tmp_path / "m.png")
    yaml_path = write_ros_map(tmp_path, image="m.png", mode=mode)
    assert_matches_reference(yaml_path, grey.tolist(), alpha.tolist())


def test_png_without_alpha_and_absolute_image_path(tmp_path):
    Image.fromarray(ALL_LEVELS).save(tmp_path / "levels.png")
    yaml_path = write_ros_map(tmp_path / "elsewhere", image=str(tmp_path / "levels.png"))
    assert_matches_reference(yaml_path, ALL_LEVELS.tolist())


def test_unknown_policy_and_scale_values_between(tmp_path):
    loaded = read_ros_map(write_ros_map(tmp_path, mode="scale"))
    assert set(np.unique(loaded.values)) >= {0, 100, 50}
    between = (loaded.values != 0) & (loaded.values != 100)
    assert np.array_equal(loaded.occupancy("obstacle"), (loaded.values == 100) | between)
    assert np.array_equal(loaded.occupancy("free"), loaded.values == 100)
    assert np.array_equal(load_map(str(tmp_path / "map.yaml"), unknown="free"), loaded.occupancy("free"))
    with pytest.raises(InputError, match="bad --unknown 'maybe'"):
        loaded.occupancy("maybe")


@pytest.mark.parametrize("mode", ["scale", "raw"])
def test_graded_cells_of_scale_and_raw_maps_are_unknown_under_infer(tmp_path, mode):
    """A scale or raw map's values between free and occupied (1..99) are not
    known to be free or occupied: with --unknown infer they are unknown
    cells (hidden from the model, counted in settings), as -1 is."""
    pixels = np.full((12, 16), 254 if mode == "scale" else 0, dtype=np.uint8)  # free (raw: 0 is free)
    pixels[0, :] = pixels[-1, :] = 0 if mode == "scale" else 100                # occupied walls
    pixels[4:8, 6:10] = 128 if mode == "scale" else 50                           # graded: neither
    yaml_path = write_ros_map(tmp_path, pixels=pixels, mode=mode)
    loaded = read_ros_map(yaml_path)
    graded = (loaded.values > 0) & (loaded.values < 100)
    assert graded.sum() == 16 and np.array_equal(graded, pixels == pixels[5, 7])
    assert np.array_equal(loaded.observed(), ((loaded.values == 0) | (loaded.values == 100)).astype(np.uint8))
    assert not loaded.observed()[graded].any()
    outcome = runner.invoke(app, ["plan", str(yaml_path), "--unknown", "infer", "--start", "1,5",
                                  "--goal", "14,5", "--cost", "geometric"])
    assert outcome.exit_code == 0, outcome.output
    assert json.loads(outcome.stdout)["settings"]["observed"]["unknown_cells"] == 16


def test_yaml_syntax_the_reader_accepts(tmp_path):
    write_pgm(tmp_path / "a b.pgm", ALL_LEVELS)
    (tmp_path / "map.yml").write_text(
        "\ufeff# a comment line\n\n"
        "image: \"a b.pgm\"   # quoted, with a comment\n"
        "resolution: 5e-2\n"
        "origin: [ -1.5,+2, 0.0 ]\n"
        "negate: false\n"
        "occupied_thresh: .65\n"
        "free_thresh: 0.196 # tb3's\n"
        "mode: scale\n")
    meta = read_ros_yaml(tmp_path / "map.yml")
    assert meta.image == tmp_path / "a b.pgm" and meta.resolution == 0.05
    assert meta.origin == (-1.5, 2.0, 0.0) and meta.negate is False and meta.mode == "scale"
    assert (meta.occupied_thresh, meta.free_thresh) == (0.65, 0.196)


# --- cells and metres -----------------------------------------------------------------------

geometries = st.builds(
    MapGeometry,
    resolution=st.floats(1e-3, 10.0),
    origin=st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4), st.just(0.0)),
    width=st.integers(1, 5000), height=st.integers(1, 5000))


@settings(max_examples=300, deadline=None)
@given(geometries, st.data())
def test_cell_to_world_to_cell_round_trips(geometry, data):
    col = data.draw(st.integers(0, geometry.width - 1))
    row = data.draw(st.integers(0, geometry.height - 1))
    x, y = cell_to_world(geometry, col, row)
    assert world_to_cell(geometry, x, y) == (col, row)


@settings(max_examples=300, deadline=None)
@given(geometries, st.floats(0, 1, exclude_max=True), st.floats(0, 1, exclude_max=True))
def test_world_to_cell_to_world_is_within_half_a_cell(geometry, u, v):
    x0, x1, y0, y1 = geometry.extent()
    x, y = x0 + u * (x1 - x0), y0 + v * (y1 - y0)
    col, row = world_to_cell(geometry, x, y)
    tolerance = 1e-9 * (1 + abs(x) + abs(y))
    if not geometry.contains(col, row):  # only by rounding, a hair from the far edge
        assert min(abs(x - x1), abs(y - y1)) <= tolerance
        return
    cx, cy = cell_to_world(geometry, col, row)
    half = geometry.resolution / 2
    assert abs(cx - x) <= half + tolerance and abs(cy - y) <= half + tolerance


def test_y_points_up_and_rows_down():
    geometry = MapGeometry(1.0, (10.0, 20.0, 0.0), width=3, height=2)
    assert world_to_cell(geometry, 10.5, 20.5) == (0, 1)   # lower-left pixel: bottom row
    assert world_to_cell(geometry, 12.5, 21.5) == (2, 0)   # upper-right: top row
    assert cell_to_world(geometry, 0, 0) == (10.5, 21.5)
    cols, rows = np.array([0, 2]), np.array([1, 0])
    xs, ys = cell_to_world(geometry, cols, rows)
    assert xs.tolist() == [10.5, 12.5] and ys.tolist() == [20.5, 21.5]


def test_yaw_is_refused():
    geometry = MapGeometry(1.0, (0.0, 0.0, 0.3), width=3, height=2, source="turned.yaml")
    for convert in (world_to_cell, cell_to_world):
        with pytest.raises(InputError, match="turned.yaml: origin yaw 0.3 rad is not supported"):
            convert(geometry, 0, 0)


# --- vikpath plan MAP.yaml ------------------------------------------------------------------

from support import ALL_LEVELS, assert_bad_input, run, write_pgm  # noqa: E402  (the plan command's test helpers)
from support import write_map_yaml as write_ros_map


def check_world_path(answer, loaded, start, goal):
    """path_world against the map's own geometry."""
    geometry, occupancy = loaded.geometry, loaded.occupancy()
    world = np.asarray(answer["path_world"])
    cells = np.asarray(answer["path"])
    assert world.shape == cells.shape
    for (x, y), cell in zip(world, cells):
        col, row = world_to_cell(geometry, x, y)
        assert geometry.contains(col, row) and occupancy[row, col] == 0
        assert [col, row] == cell.tolist()
    half = geometry.resolution / 2 + 1e-9
    for point, wanted in ((world[0], start), (world[-1], goal)):
        assert abs(point[0] - wanted[0]) <= half and abs(point[1] - wanted[1]) <= half
    steps = np.hypot(*np.diff(world, axis=0).T)
    assert np.allclose(steps, geometry.resolution, atol=1e-9)  # 4-connected: one cell a move


def test_plan_across_the_depot_in_metres(shared_data):
    depot = shared_data / "ros" / "depot.yaml"
    result = run(depot, "--world", "--start", "1.0,2.0", "--goal", "20.0,8.0")
    assert result.exit_code == 0, result.output
    answer = json.loads(result.stdout)
    assert answer["found"] and answer["settings"]["unknown"] == "obstacle"
    loaded = read_ros_map(depot)
    check_world_path(answer, loaded, (1.0, 2.0), (20.0, 8.0))
    assert answer["path_world"][0] == [1.025, 2.025]  # cell centres, rounded clean
    (c0, r0), (c1, r1) = answer["path"][0], answer["path"][-1]
    assert len(answer["path"]) - 1 >= abs(c1 - c0) + abs(r1 - r0)  # 4-connected: at least Manhattan
    text = run(depot, "--world", "--start", "1.0,2.0", "--goal", "20.0,8.0", "--format", "csv")
    lines = text.stdout.split()
    assert lines[0] == "x,y" and lines[1] == "1.025,2.025" and len(lines) == len(answer["path"]) + 1


def test_plan_on_the_depot_with_the_bundled_model(shared_data):
    """The user story exactly: the default P (bundled model, numpy engine)."""
    depot = shared_data / "ros" / "depot.yaml"
    result = runner.invoke(app, ["plan", str(depot), "--world", "--start", "1.0,2.0",
                                 "--goal", "20.0,8.0"])
    assert result.exit_code == 0, result.output
    answer = json.loads(result.stdout)
    assert answer["settings"]["cost"].startswith("model ")
    check_world_path(answer, read_ros_map(depot), (1.0, 2.0), (20.0, 8.0))


def test_unknown_space_on_tb3_sandbox(shared_data):
    sandbox = shared_data / "ros" / "tb3_sandbox.yaml"
    loaded = read_ros_map(sandbox)
    col, row = world_to_cell(loaded.geometry, -9.0, -9.0)
    assert (col, row) == (20, 383 - 20) and loaded.values[row, col] == -1
    assert_bad_input(run(sandbox, "--world", "--start", "-9.0,-9.0", "--goal", "1.8,0.5"),
                     "--start -9,-9 m", "not known to be free", "--unknown free")
    inside = run(sandbox, "--world", "--start", "-1.8,-0.5", "--goal", "1.8,0.5")
    assert inside.exit_code == 0, inside.output
    check_world_path(json.loads(inside.stdout), loaded, (-1.8, -0.5), (1.8, 0.5))
    # unknown as free: the outside is open, but the arena's walls are closed
    walled = run(sandbox, "--world", "--start", "-9.0,-9.0", "--goal", "1.8,0.5", "--unknown", "free")
    assert walled.exit_code == 1
    answer = json.loads(walled.stdout)
    assert answer["found"] is False and answer["path_world"] is None
    assert answer["settings"]["unknown"] == "free"
    around = run(sandbox, "--world", "--start", "-9.0,-9.0", "--goal", "8.0,8.0", "--unknown", "free")
    assert around.exit_code == 0, around.output
    cells = np.asarray(json.loads(around.stdout)["path"])
    assert (loaded.values[cells[:, 1], cells[:, 0]] == -1).any()


def test_plan_a_ros_map_in_cells(tmp_path):
    pixels = np.full((5, 8), 254, dtype=np.uint8)
    pixels[0:4, 3] = 0                       # a wall open at the bottom row
    pixels[4, 6] = 205                       # unknown (free_thresh 0.196)
    yaml_path = write_ros_map(tmp_path, pixels=pixels, free_thresh=0.196, origin=(-1.0, 2.0, 0.0))
    answer = json.loads(run(yaml_path, "--start", "0,0", "--goal", "7,0").stdout)
    assert answer["found"] and [3, 4] in answer["path"] and "path_world" not in answer
    assert [6, 4] not in answer["path"]
    world = json.loads(run(yaml_path, "--world", "--start", "-0.975,2.225", "--goal", "-0.625,2.225").stdout)
    assert world["path"] == answer["path"]
    assert world["path_world"][0] == [-0.975, 2.225] and world["path_world"][-1] == [-0.625, 2.225]
    assert_bad_input(run(yaml_path, "--world", "--start", "-0.975,2.225", "--goal", "-0.675,2.025"),
                     "--goal -0.675,2.025 m (cell 6,4)", "not known to be free")
    assert_bad_input(run(yaml_path, "--world", "--start", "-0.825,2.225", "--goal", "-0.625,2.225"),
                     "--start -0.825,2.225 m (cell 3,0) is on an obstacle")
    assert_bad_input(run(yaml_path, "--world", "--start", "5,2.1", "--goal", "-0.625,2.225"),
                     "--start 5,2.1 m is outside the map", "x in [-1, -0.6)", "y in [2, 2.25)")


def test_option_errors(tmp_path):
    yaml_path = write_ros_map(tmp_path)
    Image.fromarray(ALL_LEVELS).save(tmp_path / "plain.png")
    cases = [
        ([tmp_path / "plain.png", "--world", "--start", "0,0", "--goal", "1,1"],
         ["--world needs a ROS map", "plain.png"]),
        ([tmp_path / "plain.png", "--unknown", "free", "--start", "0,0", "--goal", "1,1"],
         ["--unknown applies to ROS maps", "plain.png"]),
        ([yaml_path, "--unknown", "maybe", "--start", "15,15", "--goal", "14,15"],
         ["bad --unknown 'maybe'", "obstacle, free or infer"]),
        ([yaml_path, "--invert", "--start", "15,15", "--goal", "14,15"],
         ["do not apply to a ROS map"]),
        ([yaml_path, "--world", "--start", "1;2", "--goal", "0.1,0.1"],
         ["bad --start '1;2'", "metres"]),
        ([yaml_path, "--world", "--start", "nan,2", "--goal", "0.1,0.1"], ["bad --start 'nan,2'"]),
    ]
    for args, fragments in cases:
        assert_bad_input(run(*args), *fragments)
    turned = write_ros_map(tmp_path, "turned", origin=(0.0, 0.0, 0.5))
    assert run(turned, "--start", "15,15", "--goal", "14,15").exit_code == 0  # cells: yaw is harmless
    assert_bad_input(run(turned, "--world", "--start", "0.7,0.1", "--goal", "0.75,0.1"),
                     "turned.yaml", "origin yaw 0.5 rad is not supported")


GOOD = {"image": "map.pgm", "resolution": "0.05", "origin": "[0.0, 0.0, 0]", "negate": "0",
        "occupied_thresh": "0.65", "free_thresh": "0.25"}


@pytest.mark.parametrize("change, fragments", [
    ({"image": None}, ["missing key 'image'"]),
    ({"image": ""}, ["map.yaml:1", "image is empty"]),
    ({"image": "nothing.pgm"}, ["image file", "nothing.pgm", "not found"]),
    ({"image": "junk.pgm"}, ["cannot read", "junk.pgm"]),
    ({"resolution": "abc"}, ["map.yaml:2", "bad resolution 'abc'", "expected a finite number"]),
    ({"resolution": "-0.05"}, ["bad resolution -0.05", "a number in [1e-06, 10000]"]),
    ({"resolution": "1e-320"}, ["bad resolution", "a number in [1e-06, 10000]"]),
    ({"origin": "[1e308, 0, 0]"}, ["bad origin", "within 1e+07 m"]),
    ({"resolution": ".inf"}, ["bad resolution '.inf'"]),
    ({"origin": "[0, 0]"}, ["map.yaml:3", "bad origin '[0, 0]'", "[x, y, yaw]"]),
    ({"negate": "2"}, ["bad negate '2'", "0, 1, true or false"]),
    ({"occupied_thresh": "1.5"}, ["bad occupied_thresh 1.5", "[0, 1]"]),
    ({"free_thresh": "0.7"}, ["free_thresh 0.7 must be smaller than occupied_thresh 0.65"]),
    ({"mode": "fancy"}, ["map.yaml:7", "unknown mode 'fancy'", "trinary, scale or raw"]),
    ({"occupied_tresh": "0.65"}, ["unknown key 'occupied_tresh'"]),
    ({"negate": "0\nnegate: 1"}, ["map.yaml:5", "key 'negate' given twice (first on line 4)"]),
    ({"origin": "\n  - 0.0"}, ["map.yaml:4", "expected 'key: value'"]),
    ({"image": "'map.pgm"}, ["bad image", "unbalanced quotes"]),
])
def test_bad_yaml_is_one_line_naming_the_problem(tmp_path, change, fragments):
    write_pgm(tmp_path / "map.pgm", ALL_LEVELS)
    (tmp_path / "junk.pgm").write_bytes(b"P5\nnot a pgm")
    keys = {**GOOD, **change}
    text = "".join(f"{key}: {value}\n" if value else f"{key}:\n" for key, value in keys.items()
                   if value is not None)
    (tmp_path / "map.yaml").write_text(text)
    assert_bad_input(run(tmp_path / "map.yaml", "--start", "15,15", "--goal", "14,15"), *fragments)


def test_missing_yaml_file(tmp_path):
    assert_bad_input(run(tmp_path / "none.yaml", "--start", "0,0", "--goal", "1,1"),
                     "no such file", "none.yaml")


# --- vikpath prepare files on a folder of ROS maps ------------------------------------------

def test_prepare_files_reads_ros_maps(tmp_path):
    rng = np.random.default_rng(3)
    folder = tmp_path / "ros"
    expected = []
    for index in range(10):
        pixels = rng.choice(np.array([0, 205, 254], dtype=np.uint8), (16, 16), p=[0.08, 0.07, 0.85])
        write_ros_map(folder, f"m{index}", pixels=pixels, free_thresh=0.196, negate=0)
        expected.append((pixels != 254).astype(np.uint8))  # unknown (205) as obstacle
    out = tmp_path / "ros.h5"
    result = runner.invoke(app, ["prepare", "files", "--from", str(folder), "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    got = np.concatenate([read_maps(out, split) for split in ("train", "val", "test")])
    assert sorted(m.tobytes() for m in got) == sorted(m.tobytes() for m in expected)


def test_prepare_files_refuses_ros_maps_of_two_sizes(shared_data, tmp_path):
    result = runner.invoke(app, ["prepare", "files", "--from", str(shared_data / "ros"),
                                 "--out", str(tmp_path / "o.h5"), "--quiet"])
    assert_bad_input(result, "tb3_sandbox.yaml: 384x384, but", "depot.yaml is 604x307")
    assert not (tmp_path / "o.h5").exists()
