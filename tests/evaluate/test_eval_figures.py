"""``vikpath eval --figures``: the paper's qualitative figure, one PNG per
query; file names and count, image size, path pixels against paths planned
here, the settings in the PNG text chunk, worker processes and bad options."""

import json

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

import vikpath
from vikpath.baselines.planners import MapContext, make_planner
from vikpath.cli.app import app
from vikpath.costs.costmaps import geometric_prob_map, obstacle_distance
from vikpath.evaluate.figures import COLUMNS, GAP, LABEL_HEIGHT, NO_PATH_TEXT, TEXT_KEY, figure_scale
from vikpath.evaluate.runner import run_evaluation
from vikpath.io.render import GOAL_COLOUR, MAX_FREE_GREY, PATH_COLOUR, START_COLOUR
from vikpath.io.store import write_map_store, write_prob_store

SIDE = 16
SCALE = 8  # figure_scale for 16x16 maps (checked below)


@pytest.fixture(autouse=True)
def no_bundled_model(monkeypatch):
    monkeypatch.setattr("vikpath.evaluate.runner.bundled_model_available", lambda: False)


@pytest.fixture()
def store(tmp_path):
    """Three 16x16 maps with walls, two tasks each; task 1's goal is walled in."""
    rng = np.random.default_rng(5)
    maps = (rng.random((3, SIDE, SIDE)) < 0.15).astype(np.uint8)
    maps[:, 3:13, 7] = 1  # a wall to go round
    maps[0, 10:13, 12:15] = 1
    maps[0, 11, 13] = 0  # a free cell with no way in
    tasks = [(0, 1, 8, 14, 8), (0, 1, 1, 13, 11), (1, 0, 0, 15, 15),
             (1, 2, 14, 14, 2), (2, 0, 8, 15, 8), (2, 5, 1, 10, 14)]
    for m, sx, sy, gx, gy in tasks:
        if (m, gx, gy) != (0, 13, 11):
            maps[m, sy, sx] = maps[m, gy, gx] = 0
        else:
            maps[m, sy, sx] = 0
    tasks = np.array(tasks)
    write_map_store(tmp_path / "maps.h5", {"test": {"maps": maps, "tasks": tasks}})
    prob = np.stack([geometric_prob_map(m, radius=3.0) for m in maps])
    write_prob_store(tmp_path / "p.h5", {"test": prob})
    return tmp_path, maps, tasks, prob


def run_eval(*args):
    return CliRunner().invoke(app, ["eval", *map(str, args), "--quiet"])


def panel_cell(image, panel, x, y, n_panels):
    """The RGB colour at the centre of cell (x, y) of panel ``panel``."""
    columns = min(n_panels, COLUMNS)
    row, column = divmod(panel, columns)
    left = GAP + column * (SIDE * SCALE + GAP)
    top = GAP + row * (LABEL_HEIGHT + SIDE * SCALE + GAP) + LABEL_HEIGHT
    return tuple(image[top + y * SCALE + SCALE // 2, left + x * SCALE + SCALE // 2])


def astar_path(occupancy, start, goal):
    query = make_planner("astar").prepare(MapContext(occupancy, obstacle_distance(occupancy)))
    return query(start, goal).path


def test_files_count_names_size_and_text_chunk(store):
    folder, maps, tasks, _ = store
    assert figure_scale((SIDE, SIDE)) == SCALE and figure_scale((64, 64)) == 6
    out = folder / "figs"
    result = run_eval(folder / "maps.h5", "--planners", "astar,vikpath", "--probmap", folder / "p.h5",
                      "--workers", "1", "--figures", out, "--figure-count", "3")
    assert result.exit_code == 0, result.output
    expected = [f"query-{k:04d}-map-{tasks[k, 0]}.png" for k in range(3)]
    assert sorted(p.name for p in out.iterdir()) == expected
    for k, name in enumerate(expected):
        with Image.open(out / name) as picture:
            # 3 panels (two planners and P) in one row, each a label strip over the scaled map
            assert picture.size == (3 * SIDE * SCALE + 4 * GAP, LABEL_HEIGHT + SIDE * SCALE + 2 * GAP)
            record = json.loads(picture.text[TEXT_KEY])
        assert record["planners"] == ["astar", "vikpath"]
        assert record["data"] == str(folder / "maps.h5")
        assert record["task"] == k and record["map_index"] == tasks[k, 0]
        assert record["start"] == tasks[k, 1:3].tolist() and record["goal"] == tasks[k, 3:5].tolist()
        assert record["planner_params"]["vikpath"]["w_s"] == 0.2
        assert record["p"] == "P: learned (from the P store)"
    assert "wrote 3 figure(s)" in result.output

    default = run_eval(folder / "maps.h5", "--planners", "astar", "--workers", "1", "--figures", folder / "d")
    assert default.exit_code == 0, default.output
    assert len(list((folder / "d").iterdir())) == 4  # --figure-count defaults to 4
    many = run_eval(folder / "maps.h5", "--planners", "astar", "--workers", "1", "--figures",
                    folder / "m", "--figure-count", "50")
    assert many.exit_code == 0 and len(list((folder / "m").iterdir())) == len(tasks)


def test_path_pixels_are_the_planners_paths(store):
    folder, maps, tasks, prob = store
    out = folder / "figs"
    result = run_eval(folder / "maps.h5", "--planners", "astar,vikpath", "--probmap", folder / "p.h5",
                      "--workers", "1", "--figures", out, "--figure-count", "6")
    assert result.exit_code == 0, result.output
    for k in (0, 2, 3, 5):
        m, sx, sy, gx, gy = (int(v) for v in tasks[k])
        occupancy = maps[m]
        image = np.asarray(Image.open(out / f"query-{k:04d}-map-{m}.png").convert("RGB"))
        paths = [astar_path(occupancy, (sx, sy), (gx, gy)),
                 vikpath.plan(occupancy, (sx, sy), (gx, gy), prob_map=prob[m].astype(np.float64)).path]
        for panel, path in enumerate(paths):
            cells = {(int(x), int(y)) for x, y in path}
            for x, y in list(cells)[:: max(1, len(cells) // 8)]:
                if (x, y) not in ((sx, sy), (gx, gy)):
                    assert panel_cell(image, panel, x, y, 3) == PATH_COLOUR, (k, panel, x, y)
            free_off_path = [(x, y) for y, x in np.argwhere(occupancy == 0) if (x, y) not in cells]
            for x, y in free_off_path[:10]:
                assert panel_cell(image, panel, x, y, 3) == (0, 0, 0)
            for y, x in np.argwhere(occupancy != 0)[:10]:
                assert panel_cell(image, panel, x, y, 3) == (255, 255, 255)
            assert panel_cell(image, panel, sx, sy, 3) == START_COLOUR
            assert panel_cell(image, panel, gx, gy, 3) == GOAL_COLOUR
            red = np.all(image == PATH_COLOUR, axis=2).sum()
            assert red >= (len(cells) - 2) * SCALE * SCALE
        # the P panel: free cells shaded by the P the evaluation used, no path
        for y, x in np.argwhere(occupancy == 0)[:20]:
            if (x, y) not in ((sx, sy), (gx, gy)):
                grey = round(float(prob[m, y, x]) * MAX_FREE_GREY)
                assert panel_cell(image, 2, x, y, 3) == (grey, grey, grey)


def test_a_planner_without_a_path_is_labelled_no_path(store):
    folder, maps, tasks, _ = store
    out = folder / "figs"
    result = run_eval(folder / "maps.h5", "--planners", "astar,jps-safe", "--workers", "1",
                      "--figures", out, "--figure-count", "2")
    assert result.exit_code == 0, result.output
    found = np.asarray(Image.open(out / "query-0000-map-0.png").convert("RGB"))
    lost_file = Image.open(out / "query-0001-map-0.png")
    record = json.loads(lost_file.text[TEXT_KEY])
    assert record["found"] == {"astar": False, "jps-safe": False}
    assert record["p"] == "P: geometric (no learned P)"
    lost = np.asarray(lost_file.convert("RGB"))
    panel_width = SIDE * SCALE
    for panel in range(2):
        left = GAP + panel * (panel_width + GAP)
        label = lost[GAP:GAP + LABEL_HEIGHT, left:left + panel_width]
        mapped = lost[GAP + LABEL_HEIGHT:GAP + LABEL_HEIGHT + panel_width, left:left + panel_width]
        assert np.all(label == NO_PATH_TEXT, axis=2).any()  # "no path" in its colour
        assert not np.all(mapped == PATH_COLOUR, axis=2).any()
        found_label = found[GAP:GAP + LABEL_HEIGHT, left:left + panel_width]
        assert not np.all(found_label == NO_PATH_TEXT, axis=2).any()
    # no learned P: the P panel shows the geometric P
    m = 0
    geometric = geometric_prob_map(maps[m])
    y, x = np.argwhere((maps[m] == 0) & (geometric > 0.2))[0]
    grey = round(float(geometric[y, x]) * MAX_FREE_GREY)
    assert panel_cell(lost, 2, x, y, 3) == (grey, grey, grey)


def test_shard_and_limit_pick_the_figure_queries(store):
    folder, _, tasks, _ = store
    out = folder / "figs"
    result = run_eval(folder / "maps.h5", "--planners", "astar", "--workers", "1", "--shard", "1/2",
                      "--figures", out, "--figure-count", "2")
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == [f"query-{k:04d}-map-{tasks[k, 0]}.png" for k in (3, 4)]
    limited = run_eval(folder / "maps.h5", "--planners", "astar", "--workers", "1", "--limit", "1",
                       "--figures", folder / "one")
    assert limited.exit_code == 0 and [p.name for p in (folder / "one").iterdir()] == ["query-0000-map-0.png"]


def test_two_workers_draw_the_same_figures_and_rows_keep_no_paths(store):
    folder, _, _, _ = store
    images = {}
    for workers in (1, 2):
        out = folder / f"w{workers}"
        result = run_eval(folder / "maps.h5", "--planners", "astar,wastar,vikpath", "--probmap",
                          folder / "p.h5", "--workers", workers, "--figures", out, "--figure-count", "5")
        assert result.exit_code == 0, result.output
        images[workers] = {p.name: np.asarray(Image.open(p).convert("RGB")) for p in sorted(out.iterdir())}
    assert list(images[1]) == list(images[2]) and len(images[1]) == 5
    for name in images[1]:
        assert np.array_equal(images[1][name], images[2][name]), name

    kwargs = dict(planner_names=["astar", "wastar"], progress=False, workers=2)
    with_figures = run_evaluation(folder / "maps.h5", figure_count=3, **kwargs)
    assert [q.task for q in with_figures.figure_queries] == [0, 1, 2]
    assert all("path" not in row for row in with_figures.rows)
    plain = run_evaluation(folder / "maps.h5", **kwargs)
    assert plain.figure_queries == []
    assert len(plain.rows) == len(with_figures.rows)


def test_bad_figure_options_are_one_line_and_exit_2(store):
    folder, _, _, _ = store
    (folder / "a-file.png").write_bytes(b"x")
    data = folder / "maps.h5"
    cases = [
        ([data, "--figures", folder / "f", "--figure-count", "0"], "--figure-count must be >= 1"),
        ([data, "--figures", folder / "f", "--figure-count", "-3"], "--figure-count must be >= 1"),
        ([data, "--figures", folder / "a-file.png"], "is a file, not a folder"),
        ([data, "--figures", folder / "a-file.png" / "sub"], "cannot make or write a folder there"),
        ([data, "--figure-count", "2"], "--figure-count needs --figures"),
        (["--merge", folder / "x.csv", "--figures", folder / "f"], "--figures needs the maps"),
    ]
    for args, message in cases:
        result = run_eval(*args, "--planners", "astar", "--workers", "1")
        assert result.exit_code == 2, (args, result.output)
        assert message in result.output, (args, result.output)
        assert len(result.output.strip().splitlines()) == 1, result.output
    assert not (folder / "f").exists()
