"""vikpath.MapPlanner (vikpath/commands/map_planner.py): `vikpath plan MAP.yaml
--world --robot-radius R --smooth` from Python, answering as the command does."""

import json

import numpy as np
import pytest
from support import OCCUPANCY, runner

import vikpath
from conftest import write_ros_map
from vikpath.cli.app import app
from vikpath.core.errors import InputError


def _cli(*args):
    result = runner.invoke(app, ["plan", *map(str, args)])
    return result.exit_code, json.loads(result.stdout) if result.stdout.strip() else None


@pytest.mark.parametrize("cost", ["geometric", "model"])
def test_on_the_depot_map_it_answers_as_the_command(shared_data, cost):
    """Nav2's depot map (0.05 m): path_world, waypoints_world and every
    reported figure equal what `vikpath plan --world --robot-radius 0.2
    --smooth` prints for the same points (timings aside)."""
    depot = shared_data / "ros" / "depot.yaml"
    robot = vikpath.MapPlanner(depot, world=True, robot_radius=0.2, cost=cost)
    route = robot.plan((2.0, 13.0), (28.0, 2.0), smooth=True)
    code, printed = _cli(depot, "--world", "--robot-radius", "0.2", "--smooth", "--cost", cost,
                         "--start", "2.0,13.0", "--goal", "28.0,2.0")
    assert code == 0 and route.found
    np.testing.assert_array_equal(route.path_world, printed["path_world"])
    np.testing.assert_array_equal(route.waypoints_world, printed["waypoints_world"])
    mine = route.to_dict()
    for answer in (mine, printed):
        for timing in ("search_latency_ms", "prob_map_ms"):
            answer["metrics"].pop(timing)
        answer.pop("latency_ms")
    assert mine == printed
    # metres in the map frame: start and goal are the cells under the points
    assert np.allclose(route.path_world[0], (2.025, 13.025)) and np.allclose(route.path_world[-1], (28.025, 2.025))
    assert route.waypoints_world.shape[1] == 3 and len(route.waypoints_world) < len(route.path_world)
    assert mine["metrics"]["smoothed_min_clearance_m"] >= 0.2


def test_many_queries_share_one_planner_and_refuse_in_metres(shared_data):
    robot = vikpath.MapPlanner(shared_data / "ros" / "depot.yaml", world=True, robot_radius=0.2,
                               cost="geometric")
    planner = robot.planner
    first = robot.plan((2.0, 13.0), (28.0, 2.0))
    second = robot.plan((28.0, 2.0), (2.0, 13.0))
    assert robot.planner is planner and first.found and second.found
    assert first.waypoints is None and "waypoints" not in first.to_dict()
    with pytest.raises(InputError, match=r"goal 99,2 m is outside the map \(x in \[0, 30.2\)"):
        robot.plan((2.0, 13.0), (99.0, 2.0))
    with pytest.raises(InputError, match=r"start 15.73,5.03 m is 0.112 m from the nearest obstacle or unknown cell, "
                                         r"closer than --robot-radius 0.2 m"):
        robot.plan((15.73, 5.03), (28.0, 2.0))


def test_a_ros_map_the_test_writes(tmp_path):
    """Without the shared data: a ROS map written here, cells and metres."""
    yaml = write_ros_map(tmp_path, np.where(OCCUPANCY == 1, 0, 254).astype(np.uint8), resolution=0.5)
    in_cells = vikpath.MapPlanner(yaml, cost="geometric").plan((0, 0), (7, 0), smooth=True)
    in_metres = vikpath.MapPlanner(yaml, world=True, cost="geometric").plan((0.25, 2.75), (3.75, 2.75), smooth=True)
    np.testing.assert_array_equal(in_cells.result.path, in_metres.result.path)
    assert in_cells.path_world is None and in_metres.path_world[0].tolist() == [0.25, 2.75]
    assert in_metres.waypoints_world[0, :2].tolist() == [0.25, 2.75]
    with pytest.raises(InputError, match="--world needs a ROS map"):
        np.save(tmp_path / "map.npy", OCCUPANCY)
        vikpath.MapPlanner(tmp_path / "map.npy", world=True, cost="geometric")


def test_no_path_is_a_report_not_an_error(tmp_path):
    walled = OCCUPANCY.copy()
    walled[5, 3] = 1
    np.save(tmp_path / "walled.npy", walled)
    route = vikpath.MapPlanner(tmp_path / "walled.npy", cost="geometric").plan((0, 0), (7, 0), smooth=True)
    assert not route.found and route.waypoints is None and route.to_dict()["waypoints"] is None
