"""``border="obstacle"`` / ``--border obstacle``: the outside of the map counts
as obstacle, as if the map were padded with a ring of obstacle cells."""

import json

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt
from typer.testing import CliRunner

import vikpath
from vikpath.cli.app import app
from vikpath.costs.costmaps import geometric_prob_map, obstacle_distance, proximity_target

runner = CliRunner()

# 9 rows x 20 columns, a block in the middle: the short way from (0, 0) to
# (19, 0) runs along the top edge, the block keeps the path from the middle.
EDGE = np.zeros((9, 20), dtype=np.uint8)
EDGE[3:9, 4:16] = 1


def padded_distance(occupancy):
    return distance_transform_edt(np.pad(occupancy, 1, constant_values=1) == 0)[1:-1, 1:-1]


def test_with_a_free_border_the_path_hugs_the_edge_and_with_a_wall_it_keeps_off():
    free = vikpath.plan(EDGE, (0, 0), (19, 0), prob_map="geometric")
    walled = vikpath.plan(EDGE, (0, 1), (19, 1), prob_map="geometric", border="obstacle")
    assert free.found and walled.found
    # free: the top row is as good as any, and the shortest; walled: row 0 is next to the wall
    assert np.all(free.path[:, 1] == 0)
    middle = walled.path[(walled.path[:, 0] >= 4) & (walled.path[:, 0] < 16)]
    assert np.all(middle[:, 1] == 1)  # midway between the wall (row -1) and the block (row 3)
    assert walled.settings["border"] == "obstacle"
    # the metrics measure the distance to the wall too
    distance = padded_distance(EDGE)
    clearance = distance[walled.path[:, 1], walled.path[:, 0]]
    assert walled.metrics["path_safety_score"] == pytest.approx(clearance.sum())
    assert walled.metrics["average_obstacle_distance"] == pytest.approx(clearance.mean())
    prob_map = geometric_prob_map(EDGE, border="obstacle")
    assert walled.metrics["average_obstacle_cost"] == pytest.approx(
        prob_map[walled.path[:, 1], walled.path[:, 0]].mean())


def test_distances_and_p_agree_with_scipy_on_the_padded_map():
    rng = np.random.default_rng(2)
    for _ in range(5):
        occupancy = (rng.random((17, 23)) < 0.1).astype(np.uint8)
        expected = padded_distance(occupancy)
        np.testing.assert_array_equal(obstacle_distance(occupancy, border="obstacle"), expected)
        np.testing.assert_array_equal(geometric_prob_map(occupancy, border="obstacle"),
                                      np.clip(1 - expected / 6.0, 0, 1))
        padded = np.pad(occupancy, 4, constant_values=1)
        np.testing.assert_array_equal(proximity_target(occupancy, border="obstacle"),
                                      proximity_target(padded)[4:-4, 4:-4])
        planner = vikpath.Planner(occupancy, prob_map="target", border="obstacle")
        np.testing.assert_array_equal(planner.prob_map, proximity_target(padded)[4:-4, 4:-4])
        np.testing.assert_array_equal(planner.distance, expected)
    # on an empty map the wall is the only obstacle
    empty = np.zeros((5, 7), dtype=np.uint8)
    assert obstacle_distance(empty, border="obstacle")[2, 3] == 3.0
    assert np.all(np.isinf(obstacle_distance(empty)))


def test_learned_p_sees_the_wall(monkeypatch):
    import vikpath.model.inference as inference

    seen = []

    def fake_predict(network, maps, **_):
        seen.append(np.asarray(maps).copy())
        return np.asarray(maps, dtype=np.float32) * 0.5

    monkeypatch.setattr(inference, "infer_prob_maps", fake_predict)
    planner = vikpath.Planner(EDGE, border="obstacle")
    pad = vikpath.core.defaults.LEARNED_BORDER_WIDTH
    np.testing.assert_array_equal(seen[-1], np.pad(EDGE, pad, constant_values=1))
    np.testing.assert_array_equal(planner.prob_map, EDGE * 0.5)


def test_plan_many_and_the_cli_take_the_border(tmp_path):
    many = vikpath.plan_many(EDGE, [(0, 1)], [(19, 1)], prob_map="geometric", border="obstacle")
    one = vikpath.plan(EDGE, (0, 1), (19, 1), prob_map="geometric", border="obstacle")
    np.testing.assert_array_equal(many[0].path, one.path)
    np.save(tmp_path / "edge.npy", EDGE)
    result = runner.invoke(app, ["plan", str(tmp_path / "edge.npy"), "--start", "0,1", "--goal", "19,1",
                                 "--cost", "geometric", "--border", "obstacle"])
    assert result.exit_code == 0, result.output
    answer = json.loads(result.stdout)
    assert answer["path"] == one.path.tolist() and answer["settings"]["border"] == "obstacle"
    queries = tmp_path / "q.txt"
    queries.write_text("0,1,19,1\n")
    streamed = runner.invoke(app, ["plan", str(tmp_path / "edge.npy"), "--queries", str(queries),
                                   "--cost", "geometric", "--border", "obstacle"])
    assert json.loads(streamed.stdout.splitlines()[0])["path"] == one.path.tolist()
    bad = runner.invoke(app, ["plan", str(tmp_path / "edge.npy"), "--start", "0,1", "--goal", "19,1",
                              "--border", "wall"])
    assert bad.exit_code == 2


def test_eval_with_a_walled_border(tmp_path):
    from vikpath.evaluate.runner import run_evaluation
    from vikpath.io.store import write_map_store

    maps = np.stack([EDGE, EDGE])
    tasks = np.array([[0, 0, 1, 19, 1], [1, 0, 0, 19, 0]])
    write_map_store(tmp_path / "m.h5", {"test": {"maps": maps, "tasks": tasks}})
    rows = {}
    for border in ("free", "obstacle"):
        result = run_evaluation(tmp_path / "m.h5", planner_names=["vikpath", "astar"],
                                overrides={"vikpath": {"p": "geometric"}}, workers=1, progress=False,
                                border=border)
        assert result.settings["border"] == border
        rows[border] = {(r["task"], r["planner"]): r for r in result.rows}
    walled = rows["obstacle"][(0, "vikpath")]
    one = vikpath.plan(EDGE, (0, 1), (19, 1), prob_map="geometric", border="obstacle", w_s=0.2)
    assert walled["path_safety_score"] == pytest.approx(one.metrics["path_safety_score"])
    assert walled["path_length"] == pytest.approx(one.length)
    assert rows["free"][(0, "vikpath")]["path_safety_score"] != walled["path_safety_score"]
    cli = runner.invoke(app, ["eval", str(tmp_path / "m.h5"), "--planners", "astar", "--border", "obstacle",
                              "--quiet", "--workers", "1", "--json", str(tmp_path / "r.json")])
    assert cli.exit_code == 0, cli.output
    assert json.loads((tmp_path / "r.json").read_text())["settings"]["border"] == "obstacle"
