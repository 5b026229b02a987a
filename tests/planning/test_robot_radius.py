"""A footprint (issue 21): ``robot_radius`` keeps the path out of the cells
closer than R to an obstacle, checked against scipy's Euclidean distance
transform, with the same path as planning on the map scipy inflates."""

import json

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt
from typer.testing import CliRunner

import vikpath
from conftest import write_ros_map
from vikpath.cli.app import app
from vikpath.core.errors import InputError
from vikpath.costs.costmaps import geometric_prob_map

runner = CliRunner()


def clearance(occupancy: np.ndarray) -> np.ndarray:
    """Distance from each cell centre to the nearest obstacle cell centre (scipy)."""
    return distance_transform_edt(occupancy == 0)


def random_map(seed: int, shape=(40, 50), density=0.12) -> np.ndarray:
    rng = np.random.default_rng(seed)
    occupancy = (rng.random(shape) < density).astype(np.uint8)
    occupancy[0:4, 0:4] = occupancy[-4:, -4:] = 0
    return occupancy


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("radius", [0.5, 1.0, 1.5, 2.3])
def test_the_path_keeps_the_radius_and_equals_planning_on_the_inflated_map(seed, radius):
    occupancy = random_map(seed)
    distance = clearance(occupancy)
    start, goal = (0, 0), (49, 39)
    if distance[0, 0] < radius or distance[39, 49] < radius:
        pytest.skip("corner inside the zone")
    prob = geometric_prob_map(occupancy)
    result = vikpath.plan(occupancy, start, goal, prob_map=prob, robot_radius=radius)
    inflated = (distance < radius).astype(np.uint8)  # obstacles and the zone around them
    expected = vikpath.plan(inflated, start, goal, prob_map=prob)
    assert result.found == expected.found
    if result.found:
        assert result.path.tolist() == expected.path.tolist() and result.cost == expected.cost
        along = distance[result.path[:, 1], result.path[:, 0]]
        assert along.min() >= radius
        assert result.metrics["min_clearance"] == pytest.approx(along.min())
        assert result.metrics["average_obstacle_distance"] == pytest.approx(along.mean())  # the real obstacles
    assert result.settings["robot_radius"] == radius


def test_a_start_or_goal_in_the_zone_is_refused_with_its_distance():
    occupancy = np.zeros((10, 10), dtype=np.uint8)
    occupancy[5, 5] = 1
    with pytest.raises(InputError, match=r"start \(5, 3\) is 2 cells from the nearest obstacle, closer than "
                                         r"the robot radius 2.5"):
        vikpath.plan(occupancy, (5, 3), (0, 0), prob_map="geometric", robot_radius=2.5)
    with pytest.raises(InputError, match="goal"):
        vikpath.Planner(occupancy, prob_map="geometric", robot_radius=1.5).plan((0, 0), (6, 6))
    results = vikpath.plan_many(occupancy, [(0, 0), (5, 4)], [(9, 9), (0, 0)], prob_map="geometric",
                                robot_radius=1.5)
    assert results[0].found and "closer than the robot radius" in results[1].error
    with pytest.raises(InputError, match="robot_radius"):
        vikpath.plan(occupancy, (0, 0), (9, 9), prob_map="geometric", robot_radius=float("nan"))


def test_stacks_keep_the_radius_too():
    maps = np.stack([random_map(seed) for seed in range(3)])
    starts, goals = [(0, 0)] * 3, [(49, 39)] * 3
    together = vikpath.plan_many(maps, starts, goals, prob_map="geometric", robot_radius=1.5)
    for occupancy, result in zip(maps, together):
        alone = vikpath.plan(occupancy, (0, 0), (49, 39), prob_map="geometric", robot_radius=1.5)
        assert result.found == alone.found and (not alone.found or result.path.tolist() == alone.path.tolist())


def test_metres_on_a_ros_map_and_cells_elsewhere(tmp_path):
    image = np.full((30, 40), 254, dtype=np.uint8)
    image[10:20, 18:22] = 0  # a pillar
    image[0:3, 30:33] = 205  # unknown: an obstacle by default
    write_ros_map(tmp_path, image, resolution=0.1)
    result = runner.invoke(app, ["plan", str(tmp_path / "room.yaml"), "--world", "--cost", "geometric",
                                 "--start", "0.5,1.5", "--goal", "3.5,1.5", "--robot-radius", "0.3"])
    assert result.exit_code == 0, result.output
    answer = json.loads(result.stdout)
    assert answer["settings"]["robot_radius"] == 0.3 and answer["settings"]["robot_radius_unit"] == "m"
    assert answer["settings"]["robot_radius_cells"] == pytest.approx(3.0)
    assert answer["metrics"]["min_clearance_m"] >= 0.3
    blocked = (image != 254)
    distance = distance_transform_edt(~blocked)
    path = np.array(answer["path"])
    assert distance[path[:, 1], path[:, 0]].min() >= 3.0
    near = runner.invoke(app, ["plan", str(tmp_path / "room.yaml"), "--world", "--cost", "geometric",
                               "--start", "1.65,1.5", "--goal", "3.5,1.5", "--robot-radius", "0.3"])
    assert near.exit_code == 2 and "m from the nearest obstacle or unknown cell" in near.stderr
    np.save(tmp_path / "map.npy", blocked.astype(np.uint8))
    cells = runner.invoke(app, ["plan", str(tmp_path / "map.npy"), "--cost", "geometric",
                                "--start", "5,15", "--goal", "35,15", "--robot-radius", "3"])
    assert cells.exit_code == 0 and json.loads(cells.stdout)["settings"]["robot_radius_unit"] == "cells"


@pytest.mark.parametrize("name", ["depot", "tb3_sandbox"])
def test_the_shared_nav2_maps_keep_a_quarter_metre(shared_data, name):
    from vikpath.io.rosmap import read_ros_map

    path = shared_data / "ros" / f"{name}.yaml"
    ros_map = read_ros_map(path)
    occupancy = ros_map.occupancy("obstacle")  # unknown cells count as obstacles
    radius_cells = 0.25 / ros_map.metadata.resolution
    distance = clearance(occupancy)
    free = np.argwhere(distance >= radius_cells + 1)
    rng = np.random.default_rng(39)
    starts = free[rng.integers(0, len(free), 12)][:, ::-1]
    goals = free[rng.integers(0, len(free), 12)][:, ::-1]
    results = vikpath.plan_many(occupancy, starts, goals, prob_map="geometric", robot_radius=radius_cells)
    found = [r for r in results if r.found]
    assert found
    for result in found:
        assert distance[result.path[:, 1], result.path[:, 0]].min() >= radius_cells


def test_clearance_is_metres_on_a_ros_map(tmp_path):
    image = np.full((40, 60), 254, dtype=np.uint8)
    image[15:25, 25:30] = 0
    args = ["plan", str(write_ros_map(tmp_path, image, resolution=0.05)), "--world", "--start", "0.3,1.0", "--goal", "2.7,1.0"]
    for cost in ("geometric", "target", "model"):
        result = runner.invoke(app, [*args, "--cost", cost, "--clearance", "0.5"])
        assert result.exit_code == 0, result.output
        settings = json.loads(result.stdout)["settings"]
        assert (settings["clearance"], settings["clearance_unit"]) == (0.5, "m")
        assert settings["clearance_cells"] == pytest.approx(10.0)
    tiny = runner.invoke(app, [*args, "--cost", "geometric", "--clearance", "0.01"])
    assert tiny.exit_code == 2 and "less than one cell" in tiny.stderr
