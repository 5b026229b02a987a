"""Partly observed maps (vikpath.costs.observed): the visibility mask from the
model's input to the search, the command line and ``eval --hide``.

References: R(I) of the whole map (the bounds must hold it), brute-force
checks of which cells P makes obstacles and which paths cross a hidden
obstacle, and plans on hand-made maps whose unknown cells are given."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from typer.testing import CliRunner

import vikpath
from conftest import write_ros_map
from vikpath.cli.app import app
from vikpath.core.arrays import check_visible
from vikpath.core.errors import InputError
from vikpath.costs.costmaps import geometric_prob_map, proximity_target
from vikpath.costs.observed import inferred_obstacles, obstacle_threshold
from vikpath.model import inference
from vikpath.model.masking import group_mask
from vikpath.model.windows import blended_scores
from vikpath.planning.planner import Planner

runner = CliRunner()


def _city_like(seed: int, size: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """A map of random blocks and a group mask hiding a quarter of it."""
    rng = np.random.default_rng(seed)
    occupancy = np.zeros((size, size), dtype=np.uint8)
    for _ in range(12):
        y, x = rng.integers(0, size - 8, 2)
        h, w = rng.integers(2, 9, 2)
        occupancy[y:y + h, x:x + w] = 1
    return occupancy, group_mask(size, size, rng, ratio=(0.25, 0.3))


# -- the bounds the observed cells prove ---------------------------------------------

@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), density=st.floats(0.0, 0.5), hidden=st.floats(0.0, 0.9))
def test_the_whole_maps_r_lies_within_the_bounds_and_clipping_only_helps(seed, density, hidden):
    rng = np.random.default_rng(seed)
    occupancy = (rng.random((17, 23)) < density).astype(np.uint8)
    visible = (rng.random((17, 23)) >= hidden).astype(np.uint8)
    observed = occupancy * visible
    truth = proximity_target(occupancy)
    lower, upper = proximity_target(observed), proximity_target(np.maximum(observed, 1 - visible))
    assert np.all(lower <= truth) and np.all(truth <= upper)
    guess = rng.random((17, 23)).astype(np.float32)
    clipped = inference.bounded_by_known(guess.copy(), observed, visible)
    assert np.all(np.abs(clipped - truth) <= np.abs(guess - truth) + 1e-7)
    # farther than R(I)'s rings from every hidden cell P is R(I) itself
    far = ~(proximity_target(1 - visible) > 0)
    np.testing.assert_array_equal(clipped[far], truth[far])


def test_a_mask_that_hides_nothing_gives_the_p_of_no_mask():
    occupancy, _ = _city_like(1)
    model = inference.load_model(None)
    np.testing.assert_array_equal(inference.predict_prob_maps(model, occupancy, visible=np.ones_like(occupancy)),
                                  inference.predict_prob_maps(model, occupancy))


def test_what_a_map_says_of_its_hidden_cells_is_not_read():
    occupancy, visible = _city_like(2)
    other = occupancy.copy()
    other[visible == 0] = 1 - other[visible == 0]
    model = inference.load_model(None)
    np.testing.assert_array_equal(inference.predict_prob_maps(model, occupancy, visible=visible),
                                  inference.predict_prob_maps(model, other, visible=visible))


def test_the_model_fills_in_a_hidden_wall():
    """A wall across the map, 8 cells of it hidden: the bundled model, told
    which cells are hidden, puts an obstacle's P where the wall goes on;
    not told, it reads the gap as a door (the rings of the wall's two ends);
    so does R(I) of the observed map."""
    occupancy = np.zeros((64, 64), dtype=np.uint8)
    occupancy[30:33, :] = 1
    visible = np.ones_like(occupancy)
    visible[28:36, 28:36] = 0
    observed = occupancy * visible
    model = inference.load_model(None)
    told = inference.predict_prob_maps(model, occupancy, visible=visible)
    blind = inference.predict_prob_maps(model, observed)
    gap = (slice(30, 33), slice(28, 36))
    assert told[gap].mean() > obstacle_threshold() and blind[gap].mean() < 0.6
    assert proximity_target(observed)[gap].mean() < 0.6


def test_mask_errors_name_the_mask():
    model = inference.load_model(None)
    occupancy = np.zeros((8, 8), dtype=np.uint8)
    for mask, words in ((np.ones((8, 7), np.uint8), "shape"), (np.full((8, 8), 2), "only 0"),
                        (np.ones((8, 8)) * 0.5, "dtype")):
        with pytest.raises(InputError, match=words):
            inference.predict_prob_maps(model, occupancy, visible=mask)
    with pytest.raises(InputError, match="visible has shape"):
        Planner(occupancy, prob_map="geometric", visible=np.ones((3, 3), np.uint8))


def test_windows_carry_each_windows_mask():
    visible = (np.random.default_rng(3).random((150, 203)) < 0.6).astype(np.uint8)
    occupancy = np.zeros_like(visible)
    blended = blended_scores(lambda stack, mask: mask, occupancy, 64, overlap=16, margin=4, visible=visible)
    np.testing.assert_allclose(blended, visible, atol=1e-6)


# -- the planner -------------------------------------------------------------------

def test_inferred_obstacles_are_the_unknown_cells_p_is_sure_of():
    """A brute-force check of the rule: unknown and P >= 0.9 (R(I)'s first
    ring 0.8 and an obstacle's 1, halfway), and no observed cell."""
    rng = np.random.default_rng(4)
    prob = rng.random((20, 20))
    visible = (rng.random((20, 20)) < 0.5).astype(np.uint8)
    expected = [(y, x) for y in range(20) for x in range(20) if not visible[y, x] and prob[y, x] >= 0.9]
    assert obstacle_threshold() == pytest.approx(0.9)
    assert [tuple(c) for c in np.argwhere(inferred_obstacles(prob, visible, 0.9))] == expected
    occupancy = np.zeros((20, 20), dtype=np.uint8)
    planner = Planner(occupancy, prob_map=prob, visible=visible)
    assert planner.settings["observed"] == {"unknown_cells": int((visible == 0).sum()),
                                            "inferred_obstacles": len(expected), "obstacle_threshold": 0.9}
    np.testing.assert_array_equal(planner.occupancy, inferred_obstacles(prob, visible, 0.9))


def test_a_path_goes_around_an_inferred_wall_and_through_an_unknown_gap():
    """A corridor map whose middle column is unknown: where P says wall
    (>= 0.9) the search does not enter, where P is low it may."""
    occupancy = np.zeros((7, 9), dtype=np.uint8)
    visible = np.ones_like(occupancy)
    visible[:, 4] = 0
    prob = np.zeros(occupancy.shape)
    prob[:, 4] = 0.95
    prob[5, 4] = 0.3  # the one gap P leaves
    result = vikpath.plan(occupancy, (0, 1), (8, 1), prob_map=prob, visible=visible)
    assert result.found and [4, 5] in result.path.tolist()
    assert not any(x == 4 and y != 5 for x, y in result.path.tolist())
    prob[5, 4] = 0.95  # no gap left: the last resort crosses where P is least (all 0.95: the straight way)
    walled = vikpath.plan(occupancy, (0, 1), (8, 1), prob_map=prob, visible=visible)
    assert walled.found and walled.settings["observed"]["through_inferred_obstacles"] is True
    with pytest.raises(InputError, match=r"start \(4, 2\) is an unknown cell that P makes an obstacle"):
        vikpath.plan(occupancy, (4, 2), (8, 1), prob_map=prob, visible=visible)


def test_the_geometric_p_of_the_observed_map_infers_nothing():
    occupancy, visible = _city_like(5)
    planner = Planner(occupancy, prob_map="geometric", visible=visible)
    np.testing.assert_allclose(planner.prob_map, geometric_prob_map(occupancy * visible))
    np.testing.assert_array_equal(planner.occupancy, occupancy * visible)
    assert planner.settings["observed"]["inferred_obstacles"] == 0
    assert planner.settings["observed"]["obstacle_threshold"] is None


def test_the_learned_p_told_the_mask_plans_and_an_all_observed_mask_changes_nothing():
    occupancy, visible = _city_like(6)
    free = np.argwhere((occupancy == 0) & (visible == 1))
    start, goal = tuple(free[0][::-1]), tuple(free[-1][::-1])
    told = Planner(occupancy, visible=visible)
    np.testing.assert_array_equal(told.inferred, inferred_obstacles(told.prob_map, visible, 0.9))
    np.testing.assert_array_equal(told.prob_map, inference.predict_prob_maps(inference.load_model(None), occupancy,
                                                                            visible=visible))
    assert told.plan(start, goal).found
    plain = vikpath.plan(occupancy, start, goal)
    same = vikpath.plan(occupancy, start, goal, visible=np.ones_like(occupancy))
    assert same.path.tolist() == plain.path.tolist() and "observed" not in same.settings


# -- eval --hide -------------------------------------------------------------------

def test_hidden_masks_are_seeded_per_map_and_keep_starts_and_goals():
    from vikpath.evaluate.runner import hidden_masks

    maps = np.zeros((5, 32, 32), dtype=np.uint8)
    tasks = np.array([[0, 1, 2, 30, 31], [3, 5, 5, 6, 6], [3, 7, 1, 0, 0]])
    masks = hidden_masks(maps, tasks, (0.25, 0.3), seed=39)
    np.testing.assert_array_equal(masks[3], hidden_masks(maps[:4], tasks, (0.25, 0.3), seed=39)[3])
    for m, sx, sy, gx, gy in tasks:
        assert masks[m, sy, sx] == 1 and masks[m, gy, gx] == 1
    assert 0.2 < 1 - masks.mean() < 0.31
    assert not np.array_equal(masks, hidden_masks(maps, tasks, (0.25, 0.3), seed=40))


def test_hidden_masks_keep_every_start_and_goal_observed_at_a_high_ratio():
    """x is the column and y the row: at 60-70 % hidden, 100 starts and goals
    off the diagonal (on a square map, so that swapped coordinates still
    index the map) must all stay observed."""
    from vikpath.evaluate.runner import hidden_masks

    rng = np.random.default_rng(39)
    maps = np.zeros((4, 40, 40), dtype=np.uint8)
    points = rng.integers(0, 40, size=(100, 4))
    points = points[(points[:, 0] != points[:, 1]) & (points[:, 2] != points[:, 3])]
    tasks = np.column_stack([rng.integers(0, 4, len(points)), points])
    masks = hidden_masks(maps, tasks, (0.6, 0.7), seed=39)
    assert 0.5 < 1 - masks.mean() < 0.7
    for m, sx, sy, gx, gy in tasks:
        assert masks[m, sy, sx] == 1 and masks[m, gy, gx] == 1


def test_through_hidden_counts_paths_that_enter_a_hidden_obstacle():
    from vikpath.baselines.planners import Attempt
    from vikpath.evaluate.queries import _through

    hidden = np.zeros((4, 4), dtype=bool)
    hidden[2, 1] = True
    crossing = Attempt(True, np.array([[0, 2], [1, 2], [2, 2]]), 3)
    around = Attempt(True, np.array([[0, 2], [0, 3], [1, 3]]), 3)
    assert _through(crossing, hidden) == 1.0 and _through(around, hidden) == 0.0
    assert np.isnan(_through(Attempt(False, None, 0), hidden)) and np.isnan(_through(crossing, None))


def _store_with_a_hidden_wall(tmp_path):
    """64 x 64 maps with a wall between start and goal, and its store."""
    from vikpath.io.store import write_map_store

    maps = np.zeros((4, 64, 64), dtype=np.uint8)
    maps[:, 10:54, 30:33] = 1
    tasks = np.array([[i, 20, 32, 40, 32] for i in range(4)])
    path = tmp_path / "walls.h5"
    write_map_store(path, {"test": {"maps": maps, "tasks": tasks}})
    return path


def test_eval_hide_scores_on_the_whole_map(tmp_path):
    from vikpath.evaluate.aggregate import summarize
    from vikpath.evaluate.runner import run_evaluation

    store = _store_with_a_hidden_wall(tmp_path)
    result = run_evaluation(store, planner_names=["astar", "vikpath", "vikpath-blind", "vikpath-target"],
                            hide=(0.5, 0.5), workers=1, progress=False)
    assert result.settings["hide"]["ratio"] == [0.5, 0.5] and result.settings["hide"]["seed"] == 39
    summary = summarize(result.rows)
    # start and goal face each other across a wall 44 cells long: the whole map's shortest path goes
    # round it, so a path is shorter exactly when it crosses a hidden stretch of the wall
    for row in result.rows:
        assert row["found"] and (row["through_hidden"] == 1.0) == (row["length_ratio"] < 1 - 1e-9)
    astar_rows = [row for row in result.rows if row["planner"] == "astar"]
    assert summary["astar"]["through_hidden"] == 100 * np.mean([row["through_hidden"] for row in astar_rows]) > 0
    plain = run_evaluation(store, planner_names=["astar"], workers=1, progress=False)
    assert np.isnan(summarize(plain.rows)["astar"]["through_hidden"])


def test_eval_hide_refuses_a_probmap_and_bad_ratios(tmp_path):
    store = _store_with_a_hidden_wall(tmp_path)
    for options, words in ((["--hide", "0.3", "--probmap", "geometric"], "not a --probmap"),
                           (["--hide", "1.2"], "--hide must be"), (["--hide", "0.4,0.2"], "LOW <= HIGH"),
                           (["--hide", "a"], "--hide")):
        outcome = runner.invoke(app, ["eval", str(store), "--planners", "astar", "--quiet", *options])
        assert outcome.exit_code == 2 and words in outcome.output, outcome.output


def test_eval_hide_on_the_command_line_shows_the_row(tmp_path):
    store = _store_with_a_hidden_wall(tmp_path)
    outcome = runner.invoke(app, ["eval", str(store), "--planners", "hidden", "--hide", "0.3", "--quiet",
                                  "--workers", "1", "--json", str(tmp_path / "s.json")])
    assert outcome.exit_code == 0, outcome.output
    assert "Paths Through a Hidden Obstacle (%)" in outcome.output
    plain = runner.invoke(app, ["eval", str(store), "--planners", "astar", "--quiet", "--workers", "1"])
    assert "Hidden" not in plain.output


# -- the command line ---------------------------------------------------------------

def _corridor_files(tmp_path):
    """A PNG map (a room with a wall and a door) and a PNG mask hiding a band."""
    occupancy = np.zeros((40, 40), dtype=np.uint8)
    occupancy[:, 19:21] = 1
    occupancy[30:34, 19:21] = 0
    Image.fromarray(((1 - occupancy) * 255).astype(np.uint8)).save(tmp_path / "room.png")
    visible = np.ones((40, 40), dtype=np.uint8)
    visible[5:25, 15:25] = 0
    Image.fromarray((visible * 255).astype(np.uint8)).save(tmp_path / "mask.png")
    np.save(tmp_path / "mask.npy", visible)
    return occupancy, visible


def test_plan_visible_mask_png_and_npy_agree(tmp_path):
    occupancy, visible = _corridor_files(tmp_path)
    answers = []
    for mask in ("mask.png", "mask.npy"):
        outcome = runner.invoke(app, ["plan", str(tmp_path / "room.png"), "--start", "5,10", "--goal", "35,10",
                                      "--visible", str(tmp_path / mask)])
        assert outcome.exit_code == 0, outcome.output
        answers.append(json.loads(outcome.stdout))
    assert answers[0]["path"] == answers[1]["path"]
    settings_ = answers[0]["settings"]
    assert settings_["visible"].endswith("mask.png")
    assert settings_["observed"]["unknown_cells"] == int((visible == 0).sum())


@pytest.mark.parametrize("options, words", [
    (["--visible", "{tmp}/nothing.png"], "no such file"),
    (["--visible", "{tmp}/small.npy"], "--visible"),
    (["--unknown", "infer"], "--visible MASK says which cells are unknown"),
])
def test_plan_refuses_bad_masks_in_one_line(tmp_path, options, words):
    _corridor_files(tmp_path)
    np.save(tmp_path / "small.npy", np.ones((3, 3), np.uint8))
    outcome = runner.invoke(app, ["plan", str(tmp_path / "room.png"), "--start", "5,10", "--goal", "35,10",
                                  *[o.format(tmp=tmp_path) for o in options]])
    assert outcome.exit_code == 2 and words in outcome.output and "Traceback" not in outcome.output
    assert len(outcome.output.strip().splitlines()) == 1


def _ros_room(tmp_path):
    """A Nav2 map: a walled room whose right third is unknown (205)."""
    image = np.full((30, 40), 254, dtype=np.uint8)
    image[0, :] = image[-1, :] = image[:, 0] = image[:, -1] = 0
    image[:, 27:] = 205
    return write_ros_map(tmp_path, image, resolution=0.1), image


def test_ros_unknown_infer_plans_in_metres_and_renders_inferred_cells(tmp_path):
    yaml_path, image = _ros_room(tmp_path)
    outcome = runner.invoke(app, ["plan", str(yaml_path), "--unknown", "infer", "--world", "--start", "0.5,1.5",
                                  "--goal", "3.5,1.5", "--render", str(tmp_path / "out.png")])
    assert outcome.exit_code == 0, outcome.output
    answer = json.loads(outcome.stdout)
    assert answer["settings"]["unknown"] == "infer"
    assert answer["settings"]["observed"]["unknown_cells"] == int((image == 205).sum())
    assert answer["path_world"][-1] == [3.55, 1.55]
    rendered = np.asarray(Image.open(tmp_path / "out.png").convert("RGB"))
    from vikpath.io.render import INFERRED_OBSTACLE_COLOUR, UNKNOWN_COLOUR

    colours = {tuple(c) for c in rendered.reshape(-1, 3)}
    assert (answer["settings"]["observed"]["inferred_obstacles"] > 0) == (INFERRED_OBSTACLE_COLOUR in colours)
    assert any(c[2] >= UNKNOWN_COLOUR[2] and c[2] > c[0] + 40 for c in colours)  # the blue of unknown cells
    # the default keeps out of unknown space: the goal there is refused
    refused = runner.invoke(app, ["plan", str(yaml_path), "--world", "--start", "0.5,1.5", "--goal", "3.5,1.5"])
    assert refused.exit_code == 2 and "not known to be free" in refused.output


def test_ros_maps_take_unknown_infer_not_visible(tmp_path):
    yaml_path, _ = _ros_room(tmp_path)
    np.save(tmp_path / "mask.npy", np.ones((30, 40), np.uint8))
    outcome = runner.invoke(app, ["plan", str(yaml_path), "--start", "2,2", "--goal", "5,5",
                                  "--visible", str(tmp_path / "mask.npy")])
    assert outcome.exit_code == 2 and "use --unknown infer" in outcome.output


def test_probmap_infers_like_plan_and_records_the_unknown_cells(tmp_path):
    import h5py

    yaml_path, image = _ros_room(tmp_path)
    outcome = runner.invoke(app, ["probmap", str(yaml_path), "--unknown", "infer", "--out", str(tmp_path / "p.h5")])
    assert outcome.exit_code == 0, outcome.output
    with h5py.File(tmp_path / "p.h5") as store:
        prob = store["test/P"][0]
        assert store.attrs["unknown_cells"] == int((image == 205).sum())
    planner = Planner((image == 0).astype(np.uint8), visible=(image != 205).astype(np.uint8))
    np.testing.assert_allclose(prob, planner.prob_map, atol=1e-6)
    again = runner.invoke(app, ["plan", str(yaml_path), "--unknown", "infer", "--cost", str(tmp_path / "p.h5"),
                                "--start", "2,2", "--goal", "25,20"])
    assert again.exit_code == 0, again.output
    assert json.loads(again.stdout)["path"] == planner.plan((2, 2), (25, 20)).path.tolist()


def test_check_visible_takes_bools_and_refuses_the_rest():
    assert check_visible(np.ones((2, 2), bool), (2, 2)).dtype == np.uint8
    with pytest.raises(InputError, match="visible must hold only 0"):
        check_visible(np.array([[0, -1]]), (1, 2))


# -- driving with a sensor (eval --sensor) -------------------------------------------

def test_a_drive_replans_when_it_sees_the_hidden_wall():
    """A wall across a corridor, hidden, its door at the bottom: standard
    A* plans straight through, replans each time it sees more of the wall,
    and gets through the door; every cell it drives is free, each move one
    step, and the length is the moves'. With nothing hidden it drives the
    straight 11 cells without a replan."""
    from vikpath.baselines.planners import make_planner
    from vikpath.evaluate.exploration import Knowledge, drive

    occupancy = np.zeros((5, 12), dtype=np.uint8)
    occupancy[:4, 6] = 1  # a wall with its door at row 4
    visible = np.ones_like(occupancy)
    visible[:, 5:8] = 0
    done = drive(make_planner("astar"), Knowledge(occupancy, visible, "free"), (0, 0), (11, 0), sensor_radius=2)
    cells = np.array(done.cells)
    assert done.reached and done.replans >= 1 and tuple(cells[-1]) == (11, 0)
    assert not occupancy[cells[:, 1], cells[:, 0]].any() and (4, 6) in {(y, x) for x, y in done.cells}
    steps = np.abs(np.diff(cells, axis=0)).sum(axis=1)
    assert set(steps.tolist()) == {1} and done.length == pytest.approx(len(steps))
    assert done.length >= 19  # the whole map's shortest path, through the door
    wide_open = drive(make_planner("astar"), Knowledge(np.zeros_like(occupancy), visible, "free"), (0, 0),
                      (11, 0), sensor_radius=2)
    assert wide_open.reached and wide_open.replans == 0 and wide_open.length == 11


def test_a_drive_with_no_way_is_not_reached():
    from vikpath.baselines.planners import make_planner
    from vikpath.evaluate.exploration import Knowledge, drive

    occupancy = np.zeros((5, 12), dtype=np.uint8)
    occupancy[:, 6] = 1
    visible = np.ones_like(occupancy)
    visible[:, 6] = 0
    done = drive(make_planner("astar"), Knowledge(occupancy, visible, "free"), (0, 0), (11, 0), sensor_radius=1.5)
    assert not done.reached and done.replans >= 1 and max(x for x, _ in done.cells) == 5


def test_eval_sensor_drives_every_planner_and_needs_hide(tmp_path):
    from vikpath.evaluate.aggregate import summarize
    from vikpath.evaluate.runner import run_evaluation

    store = _store_with_a_hidden_wall(tmp_path)
    result = run_evaluation(store, planner_names=["astar", "vikpath"], hide=(0.4, 0.4), sensor=3,
                            workers=1, progress=False)
    for row in result.rows:
        assert row["reached"] == 1.0 and row["driven_ratio"] >= 1 - 1e-9 and row["replans"] >= 0
    summary = summarize(result.rows)
    assert summary["astar"]["reached"] == 100.0
    with pytest.raises(InputError, match="--sensor needs --hide"):
        run_evaluation(store, planner_names=["astar"], sensor=3, workers=1, progress=False)


def test_the_last_resort_goes_through_inferred_obstacles_when_they_wall_the_goal_in():
    occupancy = np.zeros((7, 9), dtype=np.uint8)
    visible = np.ones_like(occupancy)
    visible[:, 4] = 0
    prob = np.zeros(occupancy.shape)
    prob[:, 4] = 0.95
    planner = Planner(occupancy, prob_map=prob, visible=visible)
    result = planner.plan((0, 1), (8, 1))
    assert result.found and result.settings["observed"]["through_inferred_obstacles"] is True
    assert sum(x == 4 for x, _ in result.path.tolist()) == 1
    assert "through_inferred_obstacles" not in planner.plan((0, 1), (3, 5)).settings["observed"]


def test_a_clearance_with_a_mask_bounds_p_by_its_own_rings():
    from vikpath.costs.costmaps import ring_weights_reaching

    occupancy, visible = _city_like(7)
    planner = Planner(occupancy, visible=visible, clearance=10)
    observed = occupancy * visible
    rings = ring_weights_reaching(10)
    lower = proximity_target(observed, ring_weights=rings)
    upper = proximity_target(np.maximum(observed, 1 - visible), ring_weights=rings)
    assert np.all(planner.prob_map >= lower - 1e-6) and np.all(planner.prob_map <= upper + 1e-6)
    assert planner.settings["observed"]["obstacle_threshold"] == pytest.approx((1 + rings[0]) / 2)


def test_a_query_stream_takes_the_mask(tmp_path):
    occupancy, visible = _corridor_files(tmp_path)
    outcome = runner.invoke(app, ["plan", str(tmp_path / "room.png"), "--queries", "-",
                                  "--visible", str(tmp_path / "mask.npy")], input="5,10,35,10\n5,35,35,35\n")
    assert outcome.exit_code == 0, outcome.output
    planner = Planner(occupancy, visible=visible)
    for line, (start, goal) in zip(outcome.stdout.splitlines(), (((5, 10), (35, 10)), ((5, 35), (35, 35)))):
        answer = json.loads(line)
        assert answer["settings"]["observed"] == planner.settings["observed"]
        assert answer["path"] == planner.plan(start, goal).path.tolist()


def test_shard_csvs_from_before_hide_still_merge(tmp_path):
    from vikpath.evaluate.queries import HIDDEN_COLUMNS
    from vikpath.evaluate.results_file import read_csv, write_csv
    from vikpath.evaluate.runner import run_evaluation

    store = _store_with_a_hidden_wall(tmp_path)
    write_csv(run_evaluation(store, planner_names=["astar"], workers=1, progress=False), tmp_path / "new.csv")
    lines = (tmp_path / "new.csv").read_text().splitlines()
    header = lines[1].split(",")
    keep = [i for i, name in enumerate(header) if name not in HIDDEN_COLUMNS]
    old = [lines[0]] + [",".join(line.split(",")[i] for i in keep) for line in lines[1:]]
    (tmp_path / "old.csv").write_text("\n".join(old) + "\n")
    rows = read_csv(tmp_path / "old.csv").rows
    assert len(rows) == 4 and all(np.isnan(row["through_hidden"]) for row in rows)


def test_a_real_nav2_map_with_its_unknown_space(shared_data, tmp_path):
    """The TurtleBot3 sandbox: a SLAM map that is mostly unknown space. The
    pillars' insides were never seen; --unknown infer plans in metres
    between them, and the render shows the cells the model makes obstacles."""
    yaml_path = shared_data / "ros" / "tb3_sandbox.yaml"
    outcome = runner.invoke(app, ["plan", str(yaml_path), "--unknown", "infer", "--world", "--start", "-1.8,-0.5",
                                  "--goal", "1.8,0.5", "--robot-radius", "0.1", "--render", str(tmp_path / "tb3.png")])
    assert outcome.exit_code == 0, outcome.output
    answer = json.loads(outcome.stdout)
    observed = answer["settings"]["observed"]
    assert observed["unknown_cells"] > 100_000 and observed["inferred_obstacles"] > 0
    assert answer["metrics"]["min_clearance_m"] >= 0.1
    from vikpath.io.render import INFERRED_OBSTACLE_COLOUR

    rendered = np.asarray(Image.open(tmp_path / "tb3.png").convert("RGB"))
    assert (rendered == INFERRED_OBSTACLE_COLOUR).all(axis=2).any()


def test_smoothing_keeps_to_the_observed_and_inferred_obstacles(tmp_path):
    """--smooth on a partly observed map: the waypoints' segments keep off
    every obstacle the planner knows (observed or inferred), however the
    hidden cells of the map file read."""
    occupancy, visible = _corridor_files(tmp_path)
    outcome = runner.invoke(app, ["plan", str(tmp_path / "room.png"), "--start", "5,10", "--goal", "35,10",
                                  "--visible", str(tmp_path / "mask.png"), "--smooth"])
    assert outcome.exit_code == 0, outcome.output
    answer = json.loads(outcome.stdout)
    obstacles = np.argwhere(Planner(occupancy, visible=visible).occupancy)[:, ::-1].astype(float)
    points = np.array(answer["waypoints"], dtype=float)
    # brute force: dense samples of every segment, against every obstacle cell centre
    samples = np.concatenate([a + (b - a) * np.linspace(0, 1, 400)[:, None] for a, b in zip(points, points[1:])])
    nearest = np.sqrt(((samples[:, None, :] - obstacles[None]) ** 2).sum(axis=2)).min()
    assert nearest >= answer["metrics"]["min_clearance"] - 0.01 > 0
    assert answer["metrics"]["smoothed_min_clearance"] >= answer["metrics"]["min_clearance"] - 1e-9


def test_eval_sensor_refuses_a_radius_that_cannot_see_the_next_cell(tmp_path):
    from vikpath.evaluate.runner import run_evaluation

    store = _store_with_a_hidden_wall(tmp_path)
    with pytest.raises(InputError, match="must see the next cell"):
        run_evaluation(store, planner_names=["astar"], hide=(0.3, 0.3), sensor=1.0, workers=1, progress=False)


def test_a_planner_without_the_proximity_term_plans_alike_whatever_runs_beside_it(tmp_path):
    """vikpath-no-proximity (w_o = 0) ignores P, so it infers no obstacles
    from it: its rows are the same alone and beside vikpath."""
    from vikpath.evaluate.runner import run_evaluation

    store = _store_with_a_hidden_wall(tmp_path)
    rows = []
    for names in (["vikpath-no-proximity"], ["vikpath", "vikpath-no-proximity"]):
        result = run_evaluation(store, planner_names=names, hide=(0.4, 0.4), sensor=3, workers=1, progress=False)
        rows.append([(row["path_length"], row["driven_ratio"]) for row in result.rows
                     if row["planner"] == "vikpath-no-proximity"])
    assert rows[0] == rows[1]


def test_world_refusals_on_inferred_obstacles_are_in_metres(tmp_path):
    yaml_path, image = _ros_room(tmp_path)
    planner = Planner((image == 0).astype(np.uint8), visible=(image != 205).astype(np.uint8))
    rows, cols = np.nonzero(planner.inferred)
    assert rows.size, "the model should wall in the unknown beside the outer wall"
    from vikpath.io.rosmap import cell_to_world, read_ros_map

    x, y = cell_to_world(read_ros_map(yaml_path).geometry, int(cols[0]), int(rows[0]))
    outcome = runner.invoke(app, ["plan", str(yaml_path), "--unknown", "infer", "--world", "--start", "0.5,1.5",
                                  "--goal", f"{x},{y}"])
    assert outcome.exit_code == 2 and " m (cell " in outcome.output and "P makes an obstacle" in outcome.output


def test_plan_many_takes_a_mask_per_map_and_agrees_with_plan():
    pairs = [_city_like(seed) for seed in (8, 9, 10)]
    maps = np.stack([occupancy for occupancy, _ in pairs])
    masks = np.stack([visible for _, visible in pairs])
    starts, goals = [], []
    for occupancy, visible in pairs:
        free = np.argwhere((occupancy == 0) & (visible == 1))
        starts.append(free[0][::-1])
        goals.append(free[-1][::-1])
    many = vikpath.plan_many(maps, np.array(starts), np.array(goals), visible=masks, workers=1)
    for i, result in enumerate(many):
        one = vikpath.plan(maps[i], tuple(starts[i]), tuple(goals[i]), visible=masks[i])
        assert result.path.tolist() == one.path.tolist()
        assert result.settings["observed"] == one.settings["observed"]
    single = vikpath.plan_many(maps[0], np.array(starts[:1] * 2), np.array(goals[:1] * 2), visible=masks[0])
    assert single[0].path.tolist() == many[0].path.tolist()
    with pytest.raises(InputError, match="visible has shape"):
        vikpath.plan_many(maps, np.array(starts), np.array(goals), visible=masks[0])


def test_eval_hide_figures_show_the_hidden_obstacles(tmp_path):
    """With --hide the figure draws the whole map with its unknown cells
    blue and the obstacles hidden in them light blue; without, neither."""
    from vikpath.io.render import HIDDEN_OBSTACLE_COLOUR

    store = _store_with_a_hidden_wall(tmp_path)
    for options, expected in ((["--hide", "0.5"], True), ([], False)):
        folder = tmp_path / f"figures{len(options)}"
        outcome = runner.invoke(app, ["eval", str(store), "--planners", "astar,vikpath-target", "--quiet",
                                      "--workers", "1", "--figures", str(folder), "--figure-count", "1", *options])
        assert outcome.exit_code == 0, outcome.output
        image = np.asarray(Image.open(next(folder.glob("*.png"))).convert("RGB"))
        assert (image == HIDDEN_OBSTACLE_COLOUR).all(axis=2).any() == expected
