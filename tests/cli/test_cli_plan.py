"""`vikpath plan` end to end: input formats, outputs, exit codes, messages."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from support import OCCUPANCY, assert_bad_input, run
from typer.testing import CliRunner

from vikpath.cli.app import app
from vikpath.io.store import write_map_store, write_prob_store
from vikpath.model.inference import BUNDLED_MODEL_NAME

REPO = Path(__file__).resolve().parents[2]
runner = CliRunner()


@pytest.fixture
def png(tmp_path):
    path = tmp_path / "map.png"
    Image.fromarray(np.where(OCCUPANCY == 1, 0, 255).astype(np.uint8)).save(path)
    return path


def test_json_output_on_a_png(png):
    result = run(png, "--start", "0,0", "--goal", "7,0")
    assert result.exit_code == 0, result.output
    answer = json.loads(result.stdout)
    assert answer["found"] is True
    assert answer["path"][0] == [0, 0] and answer["path"][-1] == [7, 0]
    assert [3, 5] in answer["path"]  # through the gap at the bottom
    for key in ("length", "cost", "expanded", "latency_ms", "metrics"):
        assert key in answer
    assert answer["metrics"]["path_safety_score"] > 0


def test_csv_and_text_outputs(png):
    csv = run(png, "--start", "0,0", "--goal", "7,0", "--format", "csv")
    text = run(png, "--start", "0,0", "--goal", "7,0", "--format", "text")
    assert csv.exit_code == text.exit_code == 0
    lines = csv.stdout.split()
    assert lines[0] == "x,y" and lines[1] == "0,0" and lines[-1] == "7,0"
    assert text.stdout.split() == lines[1:]


def test_no_path_exits_1_with_json(tmp_path):
    blocked = OCCUPANCY.copy()
    blocked[5, 3] = 1
    path = tmp_path / "blocked.npy"
    np.save(path, blocked)
    result = run(path, "--start", "0,0", "--goal", "7,0")
    assert result.exit_code == 1
    answer = json.loads(result.stdout)
    assert answer["found"] is False and answer["path"] is None


def test_npy_npz_movingai_and_hdf5_inputs_agree(tmp_path, png):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    np.savez(tmp_path / "map.npz", occupancy=OCCUPANCY)
    np.save(tmp_path / "stack.npy", np.stack([np.zeros_like(OCCUPANCY), OCCUPANCY]))
    rows = ["".join("@" if v else "." for v in row) for row in OCCUPANCY]
    (tmp_path / "map.map").write_text("type octile\r\nheight 6\r\nwidth 8\r\nmap\r\n"
                                      + "\r\n".join(rows) + "\r\n")
    write_map_store(tmp_path / "maps.h5", {"test": {"maps": [OCCUPANCY]},
                                           "train": {"maps": [np.zeros_like(OCCUPANCY)]}})
    specs = [png, tmp_path / "map.npy", tmp_path / "map.npz", f"{tmp_path}/stack.npy:1",
             tmp_path / "map.map", f"{tmp_path}/maps.h5:0", f"{tmp_path}/maps.h5:test/0"]
    paths = []
    for spec in specs:
        result = run(spec, "--start", "0,0", "--goal", "7,0")
        assert result.exit_code == 0, (spec, result.output)
        paths.append(json.loads(result.stdout)["path"])
    assert all(p == paths[0] for p in paths)
    open_map = json.loads(run(f"{tmp_path}/maps.h5:train/0", "--start", "0,0", "--goal", "7,0").stdout)
    assert open_map["length"] == 7


def test_png_from_stdin_via_the_checkout_script(png):
    completed = subprocess.run(
        [sys.executable, str(REPO / "cli.py"), "plan", "-", "--start", "0,0", "--goal", "7,0",
         "--format", "text", "--cost", "geometric"],
        input=png.read_bytes(), capture_output=True, check=False)
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.decode().split()[-1] == "7,0"


def test_invert_and_threshold(tmp_path):
    path = tmp_path / "light_obstacles.png"
    Image.fromarray(np.where(OCCUPANCY == 1, 200, 20).astype(np.uint8)).save(path)
    assert run(path, "--start", "0,0", "--goal", "7,0").exit_code == 2  # all obstacle, start too
    assert run(path, "--start", "0,0", "--goal", "7,0", "--invert").exit_code == 0
    assert run(path, "--start", "0,0", "--goal", "7,0", "--invert", "--threshold", "10").exit_code == 2


def test_cost_from_a_p_store_and_npy(tmp_path, png):
    write_map_store(tmp_path / "maps.h5", {"test": {"maps": [OCCUPANCY]}})
    field = np.zeros(OCCUPANCY.shape, np.float32)
    field[5, :] = 1.0  # make the gap row expensive
    write_prob_store(tmp_path / "p.h5", {"test": [field]})
    np.save(tmp_path / "p.npy", field)
    results = [json.loads(run(f"{tmp_path}/maps.h5:0", "--start", "0,0", "--goal", "7,0",
                              "--cost", cost, "--w-s", "0").stdout)
               for cost in (f"{tmp_path}/p.h5", f"{tmp_path}/p.h5:0", f"{tmp_path}/p.npy")]
    assert all(r["settings"]["cost"] == "prob_map" for r in results)
    assert results[0]["path"] == results[1]["path"] == results[2]["path"]
    # The only way round the wall is the bottom row, where P = 1: the best
    # path enters three of its cells (x = 2, 3, 4), each costing w_o * 1 = 0.5.
    for answer in results:
        assert answer["length"] == 17
        assert answer["cost"] == pytest.approx(17 + 3 * 0.5)


def test_cost_target_is_r_of_i(tmp_path):
    from vikpath.costs.costmaps import proximity_target

    np.save(tmp_path / "map.npy", OCCUPANCY)
    np.save(tmp_path / "target.npy", proximity_target(OCCUPANCY))
    by_name = json.loads(run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0", "--cost", "target").stdout)
    by_file = json.loads(run(tmp_path / "map.npy", "--start", "0,0", "--goal", "7,0",
                             "--cost", tmp_path / "target.npy").stdout)
    assert by_name["settings"]["cost"] == "target"
    assert by_name["path"] == by_file["path"] and by_name["cost"] == pytest.approx(by_file["cost"])


def test_render_writes_a_scaled_png(tmp_path, png):
    out = tmp_path / "out" / "path.png"
    result = run(png, "--start", "0,0", "--goal", "7,0", "--render", out)
    assert result.exit_code == 0
    picture = np.asarray(Image.open(out))
    assert picture.shape[1:] == (8 * 64, 3) and picture.shape[0] > 6 * 64  # 512 // 8 pixels per cell, the legend below
    assert tuple(picture[0, 0]) == (0, 230, 230)  # start cyan
    assert tuple(picture[0, 7 * 64]) == (255, 220, 0)  # goal yellow
    assert tuple(picture[5 * 64, 3 * 64]) == (230, 30, 30)  # the gap, on the path
    assert tuple(picture[0, 3 * 64]) == (255, 255, 255)  # obstacle white
    assert not list(out.parent.glob(".*tmp"))


@pytest.mark.parametrize("args, fragments", [
    (["--start", "3,0", "--goal", "7,0"], ["start (3, 0) is on an obstacle"]),
    (["--start", "0,0", "--goal", "8,0"], ["goal (8, 0) is outside the 8x6 map"]),
    (["--start", "0;0", "--goal", "7,0"], ["bad --start '0;0'"]),
    (["--start", "0,0,1", "--goal", "7,0"], ["bad --start"]),
    (["--start", "0,0", "--goal", "7,0", "--w-o", "-1"], ["'--w-o'", "not a weight in [0, 100000]"]),
    (["--start", "0,0", "--goal", "7,0", "--cost", "missing.h5"], ["no such file", "missing.h5"]),
    (["--start", "0,0", "--goal", "7,0", "--cost", "P_STACK:5"], ["index 5 out of range", "2 P fields"]),
])
def test_bad_arguments(png, tmp_path, args, fragments):
    np.save(tmp_path / "stack.npy", np.zeros((2,) + OCCUPANCY.shape))
    args = [a.replace("P_STACK", str(tmp_path / "stack.npy")) for a in args]
    assert_bad_input(run(png, *args), *fragments)


def test_bad_files(tmp_path):
    (tmp_path / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    np.save(tmp_path / "values.npy", np.full((3, 3), 7))
    np.save(tmp_path / "empty.npy", np.zeros((0, 0)))
    (tmp_path / "bad.map").write_text("type octile\nheight 2\nwidth 2\nmap\n..\n.x\n")
    (tmp_path / "short.map").write_text("...\n..\n")
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    write_map_store(tmp_path / "maps.h5", {"test": {"maps": [OCCUPANCY]}})
    cases = [
        ("missing.png", ["no such file", "missing.png"]),
        (tmp_path / "broken.png", ["cannot read", "broken.png"]),
        (tmp_path / "values.npy", ["values.npy", "only 0"]),
        (tmp_path / "empty.npy", ["empty.npy", "empty"]),
        (tmp_path / "bad.map", ["bad.map:6", "'x'"]),
        (tmp_path / "short.map", ["short.map:2", "2 cells, expected 3"]),
        (tmp_path / "junk.h5", ["junk.h5", "HDF5"]),
        (f"{tmp_path}/maps.h5:5", ["index 5 out of range"]),
        (f"{tmp_path}/maps.h5:val/0", ["no split 'val'"]),
        (f"{tmp_path}/maps.h5:x", ["bad index 'x'"]),
    ]
    for spec, fragments in cases:
        assert_bad_input(run(spec, "--start", "0,0", "--goal", "1,0"), *fragments)


def test_default_cost_is_the_bundled_model(png):
    answer = json.loads(runner.invoke(app, ["plan", str(png), "--start", "0,0", "--goal", "7,0"]).stdout)
    assert answer["found"] and answer["settings"]["cost"].startswith(f"model {BUNDLED_MODEL_NAME}")
    assert answer["metrics"]["prob_map_ms"] > 0


def test_model_option_uses_that_model(png, model_file):
    result = run(png, "--start", "0,0", "--goal", "7,0", "--model", model_file)
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["settings"]["cost"].startswith("model micro.pt sha256:")


def test_model_errors(png, tmp_path, model_file):
    assert_bad_input(run(png, "--start", "0,0", "--goal", "7,0", "--model", tmp_path / "none.pt"),
                     "no such model file")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    assert_bad_input(run(png, "--start", "0,0", "--goal", "7,0", "--model", tmp_path / "junk.pt"),
                     "junk.pt")
    assert_bad_input(run(png, "--start", "0,0", "--goal", "7,0", "--model", model_file,
                         "--cost", "geometric"), "--model needs --cost model")


def test_the_geometric_path_imports_neither_torch_nor_scipy_linalg(png):
    code = ("import sys, runpy\n"
            f"sys.argv = ['vikpath', 'plan', {str(png)!r}, '--start', '0,0', '--goal', '7,0', "
            "'--cost', 'geometric']\n"
            "try:\n    runpy.run_module('vikpath.cli', run_name='__main__')\n"
            "except SystemExit:\n    pass\n"
            "print('torch' in sys.modules, 'scipy.linalg' in sys.modules, file=sys.stderr)\n")
    completed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert completed.stderr.strip().splitlines()[-1] == "False False", completed.stderr


def test_skipping_numba_blas_probe_leaves_blas_for_code_that_needs_it():
    """After vikpath.commands.startup's skip, numba still compiles np.dot with BLAS
    (importing scipy.linalg then, not before)."""
    code = ("import sys\n"
            "from vikpath.commands.startup import skip_numba_blas_probe\n"
            "skip_numba_blas_probe()\n"
            "import numpy as np, numba\n"
            "before = 'scipy.linalg' in sys.modules\n"
            "dot = numba.njit(lambda a, b: np.dot(a, b))\n"
            "a = np.arange(6.0).reshape(2, 3)\n"
            "assert np.allclose(dot(a, a.T), a @ a.T)\n"
            "print(before, 'scipy.linalg' in sys.modules)\n")
    completed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert completed.stdout.split() == ["False", "True"], completed.stderr


def test_a_p_store_of_one_map_serves_that_map_and_no_other(tmp_path, png):
    """Replanning on a big map: P computed once (`vikpath probmap MAP`), then
    `plan MAP --cost P.h5` with no index."""
    from vikpath.costs.costmaps import geometric_prob_map

    write_prob_store(tmp_path / "P.h5", {"test": geometric_prob_map(OCCUPANCY)[None]})
    result = run(png, "--start", "0,0", "--goal", "7,0", "--cost", tmp_path / "P.h5")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["path"] == json.loads(run(png, "--start", "0,0", "--goal", "7,0").stdout)["path"]
    other = tmp_path / "other.npy"
    np.save(other, np.zeros((5, 5), dtype=np.uint8))
    assert_bad_input(run(other, "--start", "0,0", "--goal", "4,4", "--cost", tmp_path / "P.h5"),
                     "its P field is 8x6, the map is 5x5")


def test_counts_and_cells_print_as_integers(png):
    """Waypoints in cells are cells ([3, 5], not [3.0, 5.0]); turns and
    smoothed_turns are both counts (issue 29 #11)."""
    answer = json.loads(run(png, "--start", "0,0", "--goal", "7,0", "--smooth").stdout)
    assert all(type(value) is int for point in answer["waypoints"] for value in point), answer["waypoints"]
    assert type(answer["metrics"]["turns"]) is int and type(answer["metrics"]["smoothed_turns"]) is int
    csv = run(png, "--start", "0,0", "--goal", "7,0", "--smooth", "--format", "csv")
    assert csv.stdout.split()[1] == "0,0" and csv.stdout.split()[-1] == "7,0"


def test_smooth_without_a_path_keeps_the_waypoint_keys(tmp_path):
    blocked = OCCUPANCY.copy()
    blocked[5, 3] = 1
    path = tmp_path / "blocked.npy"
    np.save(path, blocked)
    result = run(path, "--start", "0,0", "--goal", "7,0", "--smooth")
    assert result.exit_code == 1
    answer = json.loads(result.stdout)
    assert answer["waypoints"] is None and answer["settings"]["smooth"] is True
