"""Smooth waypoints (issue 21): the segment clearance equals a brute-force
point-to-segment distance, and no point of a smoothed path comes closer to
an obstacle than the grid path or the robot radius (checked by dense
sampling against scipy's KD-tree)."""

import json

import numpy as np
import pytest
from scipy.spatial import cKDTree
from typer.testing import CliRunner

import vikpath
from conftest import write_ros_map
from vikpath.cli.app import app
from vikpath.costs.costmaps import obstacle_distance
from vikpath.planning.smoothing import segment_clearance, smooth_path

runner = CliRunner()


def brute_clearance(a, b, occupancy) -> float:
    """Least distance from segment a-b to any obstacle cell centre, by numpy."""
    obstacles = np.argwhere(occupancy == 1)[:, ::-1].astype(float)
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    u = np.clip(((obstacles - a) @ d) / max(d @ d, 1e-300), 0.0, 1.0) if d @ d > 0 else np.zeros(len(obstacles))
    return float(np.min(np.hypot(*(a + u[:, None] * d - obstacles).T)))


def sampled_clearance(points: np.ndarray, occupancy: np.ndarray) -> float:
    tree = cKDTree(np.argwhere(occupancy == 1)[:, ::-1].astype(float))
    dense = np.concatenate([np.linspace(a, b, 300) for a, b in zip(points[:-1], points[1:])])
    return float(tree.query(dense)[0].min())


def random_map(seed: int, shape=(50, 70), density=0.015) -> np.ndarray:
    rng = np.random.default_rng(seed)
    occupancy = (rng.random(shape) < density).astype(np.uint8)
    occupancy[:4, :4] = occupancy[-4:, -4:] = 0
    return occupancy


@pytest.mark.parametrize("seed", range(4))
def test_segment_clearance_equals_brute_force(seed):
    occupancy = random_map(seed, density=0.1)
    distance = obstacle_distance(occupancy)
    rng = np.random.default_rng(seed)
    for _ in range(60):
        a = np.array([rng.integers(70), rng.integers(50)])
        b = np.array([rng.integers(70), rng.integers(50)])
        assert segment_clearance(a, b, occupancy, distance) == pytest.approx(brute_clearance(a, b, occupancy),
                                                                             abs=1e-9)


def test_segment_clearance_holds_where_the_sampling_slack_matters():
    """A long, nearly vertical segment on a sparse map, where the nearest
    obstacle lies beside a stretch whose samples round to cells more than a
    quarter cell from the segment: found in a sweep of a million random
    segments, the one kind that a slack without its sqrt(1/2) (a sample's
    distance to its cell centre) gets wrong (3.6056 for 3.5969)."""
    occupancy = np.zeros((81, 26), np.uint8)
    for x, y in [(21, 1), (9, 3), (16, 34), (4, 43), (6, 48), (4, 62), (5, 72)]:
        occupancy[y, x] = 1
    distance = obstacle_distance(occupancy)
    a, b = np.array([13, 77]), np.array([12, 5])
    assert segment_clearance(a, b, occupancy, distance) == pytest.approx(brute_clearance(a, b, occupancy), abs=1e-9)
    assert brute_clearance(a, b, occupancy) == pytest.approx(3.596875318, abs=1e-9)
    # and a sweep of long segments on the sparse map it was cut from
    rng = np.random.default_rng(16)
    sparse = (rng.random((200, 200)) < 0.002).astype(np.uint8)
    distance = obstacle_distance(sparse)
    free = np.argwhere(sparse == 0)[:, ::-1]
    for _ in range(400):
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        assert segment_clearance(a, b, sparse, distance) == pytest.approx(brute_clearance(a, b, sparse), abs=1e-9)


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("radius", [0.0, 1.5, 2.5])
def test_smoothed_paths_keep_their_clearance(seed, radius):
    occupancy = random_map(seed)
    result = vikpath.plan(occupancy, (0, 0), (69, 49), prob_map="geometric", robot_radius=radius or None)
    if not result.found:
        pytest.skip("no path")
    waypoints = smooth_path(result.path, occupancy, robot_radius=radius)
    points = waypoints.points
    assert points[0].tolist() == [0, 0] and points[-1].tolist() == [69, 49]
    on_path = {tuple(cell) for cell in result.path.tolist()}
    assert all(tuple(point) in on_path for point in points.astype(int).tolist())
    sampled = sampled_clearance(points, occupancy)
    assert waypoints.min_clearance <= sampled + 1e-9
    assert waypoints.min_clearance >= waypoints.required >= radius
    assert waypoints.required >= result.metrics["min_clearance"] - 1e-9  # 4-connected: the path's own clearance
    assert waypoints.length <= result.length + 1e-9 and waypoints.turns == len(points) - 2
    assert waypoints.turns <= result.metrics["turns"]


def test_an_open_map_is_one_segment_and_a_shortcut_never_nears_an_obstacle():
    occupancy = np.zeros((20, 30), dtype=np.uint8)
    result = vikpath.plan(occupancy, (2, 18), (29, 5), prob_map="geometric")
    waypoints = smooth_path(result.path, occupancy)
    assert waypoints.points.tolist() == [[2, 18], [29, 5]] and waypoints.turns == 0
    assert waypoints.length == pytest.approx(np.hypot(27, 13))
    occupancy[0, 0] = 1  # the straight line passes 17.1 from it, the grid path no nearer than 18.1
    result = vikpath.plan(occupancy, (2, 18), (29, 5), prob_map="geometric")
    waypoints = smooth_path(result.path, occupancy)
    assert waypoints.turns >= 1 and waypoints.min_clearance >= result.metrics["min_clearance"]


def test_the_border_counts_when_it_is_a_wall():
    occupancy = np.zeros((12, 12), dtype=np.uint8)
    result = vikpath.plan(occupancy, (0, 6), (11, 6), prob_map="geometric", border="obstacle")
    waypoints = smooth_path(result.path, occupancy, border="obstacle")
    assert waypoints.min_clearance <= 7.0  # the wall is 1 cell outside the map's edge


def test_the_command_line_gives_waypoints_and_headings(tmp_path):
    image = np.full((30, 40), 254, dtype=np.uint8)
    image[8:22, 18:22] = 0
    write_ros_map(tmp_path, image, resolution=0.1, origin=(1.0, 2.0))
    result = runner.invoke(app, ["plan", str(tmp_path / "room.yaml"), "--world", "--cost", "geometric",
                                 "--start", "1.5,3.5", "--goal", "4.5,3.5", "--robot-radius", "0.3", "--smooth"])
    assert result.exit_code == 0, result.output
    answer = json.loads(result.stdout)
    world = np.array(answer["waypoints_world"])
    assert len(world) == len(answer["waypoints"]) >= 3  # around the pillar
    headings = np.arctan2(np.diff(world[:, 1]), np.diff(world[:, 0]))
    assert np.allclose(world[:-1, 2], headings) and world[-1, 2] == pytest.approx(headings[-1])
    metrics = answer["metrics"]
    assert metrics["smoothed_min_clearance_m"] >= 0.3 - 1e-9 and metrics["smoothed_length"] <= metrics["path_length"]
    assert answer["settings"]["smooth"] is True
    occupancy = (image != 254).astype(np.uint8)
    assert sampled_clearance(np.array(answer["waypoints"]), occupancy) * 0.1 >= 0.3 - 1e-9
    csv = runner.invoke(app, ["plan", str(tmp_path / "room.yaml"), "--world", "--cost", "geometric",
                              "--start", "1.5,3.5", "--goal", "4.5,3.5", "--smooth", "--format", "csv"])
    lines = csv.stdout.splitlines()
    assert csv.exit_code == 0 and lines[0] == "x,y,yaw" and all(len(line.split(",")) == 3 for line in lines[1:])


@pytest.mark.parametrize("name", ["depot", "tb3_sandbox"])
def test_smoothed_paths_on_the_shared_nav2_maps_keep_a_quarter_metre(shared_data, name):
    from vikpath.io.rosmap import read_ros_map

    ros_map = read_ros_map(shared_data / "ros" / f"{name}.yaml")
    occupancy = ros_map.occupancy("obstacle")
    radius = 0.25 / ros_map.metadata.resolution
    distance = obstacle_distance(occupancy)
    free = np.argwhere(distance >= radius + 1)
    rng = np.random.default_rng(40)
    checked = 0
    for _ in range(8):
        (sy, sx), (gy, gx) = free[rng.integers(0, len(free), 2)]
        result = vikpath.plan(occupancy, (sx, sy), (gx, gy), prob_map="geometric", robot_radius=radius)
        if not result.found:
            continue
        waypoints = smooth_path(result.path, occupancy, robot_radius=radius)
        if len(waypoints.points) > 1:
            assert sampled_clearance(waypoints.points, occupancy) >= radius
        checked += 1
    assert checked
