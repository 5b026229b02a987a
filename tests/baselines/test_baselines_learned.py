"""SAIL-SL and BB-A*: features against brute force, the numba MLP against
torch, the oracle and black-box gradient on hand-checked cases, valid paths
with (tiny) trained weights, and the training command."""

import hashlib
from collections import deque

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="needs torch (the train extra; .ci/run installs the CPU build)")
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from reference import allowed, reachable
from typer.testing import CliRunner

from vikpath.baselines.bbastar import load_encoder
from vikpath.baselines.bbastar_training import blackbox_gradient, train_bbastar
from vikpath.baselines.bbastar_training import save_weights as save_bb
from vikpath.baselines.planners import MapContext, make_planner
from vikpath.baselines.sail import SailWeights, _priority, greedy_search, load_weights, node_features, obstacle_features
from vikpath.baselines.sail_training import _network, cost_to_go, train_sail
from vikpath.baselines.sail_training import save_weights as save_sail
from vikpath.cli.app import app
from vikpath.core.errors import InputError
from vikpath.costs.costmaps import obstacle_distance
from vikpath.io.store import write_map_store
from vikpath.search.grid import prepare_grid
from vikpath.search.workspace import SearchWorkspace


def random_tasks(n_maps=6, side=16, seed=1):
    rng = np.random.default_rng(seed)
    maps = (rng.random((n_maps, side, side)) < 0.25).astype(np.uint8)
    tasks = []
    for i, occupancy in enumerate(maps):
        free = np.argwhere(occupancy == 0)
        a, b = free[rng.integers(len(free), size=2)]
        tasks.append((i, a[1], a[0], b[1], b[0]))
    return maps, np.array(tasks, dtype=np.int64)


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    """Tiny SAIL and BB-A* weights trained here (seconds), as files."""
    folder = tmp_path_factory.mktemp("weights")
    maps, tasks = random_tasks()
    state, info = train_sail(maps, tasks, rounds=2, epochs=2, per_query=32, extra_starts=1,
                             log=lambda line: None)
    save_sail(folder / "sail.pt", state, info)
    state, bb_info = train_bbastar(maps, tasks, epochs=1, batch_size=4, log=lambda line: None)
    save_bb(folder / "bb.pt", state, bb_info)
    return {"sail": str(folder / "sail.pt"), "bbastar": str(folder / "bb.pt"), "sail_info": info}


def test_obstacle_features_match_brute_force():
    rng = np.random.default_rng(4)
    occupancy = (rng.random((7, 9)) < 0.2).astype(np.uint8)
    occupancy[3, :] = 0  # a row with no obstacle
    features = obstacle_features(occupancy)
    obstacles = np.argwhere(occupancy == 1)  # (y, x)
    for y in range(7):
        for x in range(9):
            in_row = [ox for oy, ox in obstacles if oy == y]
            if in_row:
                nearest = min(in_row, key=lambda ox: (abs(ox - x), ox))
                assert features[y, x, 0] == abs(nearest - x)
                assert features[y, x, 1:3].tolist() == [nearest, y]
            else:
                assert features[y, x, 0] == 9 and features[y, x, 1:3].tolist() == [-1, -1]
            in_col = [oy for oy, ox in obstacles if ox == x]
            if in_col:
                assert features[y, x, 3] == min(abs(oy - y) for oy in in_col)
            euclid = min(np.hypot(oy - y, ox - x) for oy, ox in obstacles)
            assert features[y, x, 6] == pytest.approx(euclid)
            oy, ox = int(features[y, x, 8]), int(features[y, x, 7])
            assert occupancy[oy, ox] == 1 and np.hypot(oy - y, ox - x) == pytest.approx(euclid)


def test_the_kernel_mlp_matches_torch_on_the_same_features():
    torch.manual_seed(0)
    network = _network()
    layers = [(layer.weight.detach().numpy().T, layer.bias.detach().numpy())
              for layer in (network[0], network[2], network[4])]
    w = SailWeights(layers, {})
    occupancy = np.zeros((8, 8), dtype=np.uint8)
    occupancy[2:5, 4] = 1
    obstacle = obstacle_features(occupancy)
    grid = prepare_grid(occupancy)
    xs, ys, g = np.array([1, 6, 0]), np.array([1, 7, 3]), np.array([0.0, 5.0, 9.0])
    expected = network(torch.as_tensor(node_features(obstacle, xs, ys, g, (7, 0)),
                                       dtype=torch.float32)).detach().numpy()[:, 0]
    for k in range(3):
        got = _priority(grid.cell((int(xs[k]), int(ys[k]))), g[k], grid.row_stride, 7, 0, 1 / 8,
                        obstacle, w.w1, w.b1, w.w2, w.b2, w.w3, w.b3,
                        np.empty(17), np.empty(100), np.empty(50))
        assert got == pytest.approx(float(expected[k]), rel=1e-5, abs=1e-6)


def bfs_from(occupancy, goal):
    h, w = occupancy.shape
    distance = np.full((h, w), np.inf)
    distance[goal[1], goal[0]] = 0
    queue = deque([goal])
    while queue:
        x, y = queue.popleft()
        for dx, dy in ((1, 0), (0, 1), (-1, 0), (0, -1)):
            nx, ny = x + dx, y + dy
            if 0 <= nx < w and 0 <= ny < h and not occupancy[ny, nx] and distance[ny, nx] == np.inf:
                distance[ny, nx] = distance[y, x] + 1
                queue.append((nx, ny))
    return distance


def test_oracle_guided_greedy_search_walks_a_shortest_path_and_nothing_else():
    maps, tasks = random_tasks(n_maps=5, side=20, seed=7)
    for m, sx, sy, gx, gy in tasks:
        oracle = cost_to_go(maps[m], gx, gy)
        assert np.array_equal(oracle, bfs_from(maps[m], (gx, gy)))
        assume_reachable = np.isfinite(oracle[sy, sx])
        if not assume_reachable:
            continue
        grid = prepare_grid(maps[m])
        padded = np.full((22, 22), np.inf)
        padded[1:-1, 1:-1] = oracle
        path, expanded, _ = greedy_search(grid, obstacle_features(maps[m]), SailWeights.zeros(),
                                          (sx, sy), (gx, gy), oracle=padded.ravel())
        assert len(path) - 1 == oracle[sy, sx]
        assert expanded == len(path)  # neighbours differ by exactly 1: it never strays


def test_sail_training_beats_predicting_zero(weights):
    maps, tasks = random_tasks()
    targets = np.concatenate([cost_to_go(maps[m], gx, gy)[np.isfinite(cost_to_go(maps[m], gx, gy))]
                              for m, _, _, gx, gy in tasks]) / 16
    assert weights["sail_info"]["final_mse"][-1] < np.mean(targets ** 2)


def test_blackbox_gradient_lowers_costs_on_the_expert_path_and_raises_them_off_it():
    occupancy = np.zeros((5, 5), dtype=np.uint8)
    grid = prepare_grid(occupancy, np.zeros((5, 5)))
    costs = np.full((5, 5), 0.5)
    expert = np.zeros((5, 5))
    expert[:, 0] = 1  # up the left column, then along the top row
    expert[0, :] = 1
    gradient, loss, _ = blackbox_gradient(grid, costs, (0, 4), (4, 0), expert, SearchWorkspace())
    assert loss > 0, "A* should have taken another of the equally short paths"
    assert gradient[expert == 1].sum() > 0  # descent lowers the expert path's costs...
    assert gradient[expert == 0].sum() < 0  # ...and raises those of the path A* took instead


@pytest.mark.parametrize("name", ["sail", "bbastar"])
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), side=st.integers(2, 14))
def test_learned_planners_find_valid_paths_exactly_when_one_exists(weights, name, seed, side):
    rng = np.random.default_rng(seed)
    occupancy = (rng.random((side, side)) < 0.3).astype(np.uint8)
    free = np.argwhere(occupancy == 0)
    assume(len(free) >= 1)
    start, goal = (tuple(int(v) for v in free[k][::-1]) for k in rng.integers(len(free), size=2))
    planner = make_planner(name, weights=weights[name])
    attempt = planner.prepare(MapContext(occupancy, obstacle_distance(occupancy)))(start, goal)
    assert attempt.found == reachable(occupancy, start, goal, 4)
    if attempt.found:
        path = attempt.path.tolist()
        assert path[0] == list(start) and path[-1] == list(goal)
        for (x0, y0), (x1, y1) in zip(path[:-1], path[1:]):
            assert abs(x1 - x0) + abs(y1 - y0) == 1 and allowed(occupancy, x0, y0, x1 - x0, y1 - y0)
    if name == "bbastar":
        assert attempt.model_ms > 0


def test_missing_or_foreign_weights_are_input_errors(tmp_path, weights):
    with pytest.raises(InputError, match="no SAIL weights"):
        load_weights(str(tmp_path / "none.pt"))
    with pytest.raises(InputError, match="not a BB-A\\* weights file"):
        load_encoder(weights["sail"])
    assert make_planner("sail", weights=str(tmp_path / "none.pt")).unavailable_reason()


def test_train_baseline_command_writes_weights_with_their_settings(tmp_path):
    maps, tasks = random_tasks(n_maps=3)
    write_map_store(tmp_path / "maps.h5", {"train": {"maps": maps, "tasks": tasks}})
    runner = CliRunner()
    result = runner.invoke(app, ["train-baseline", "sail", str(tmp_path / "maps.h5"), "--out",
                                 str(tmp_path / "s.pt"), "--tasks", "3", "--epochs", "1"])
    assert result.exit_code == 0, result.output
    content = torch.load(tmp_path / "s.pt", weights_only=True)
    assert content["settings"]["data_sha256"] == hashlib.sha256((tmp_path / "maps.h5").read_bytes()).hexdigest()
    assert content["settings"]["n_tasks"] == 3
    bad = runner.invoke(app, ["train-baseline", "dqn", str(tmp_path / "maps.h5"), "--out", str(tmp_path / "x.pt")])
    assert bad.exit_code == 2 and "unknown baseline 'dqn'" in bad.output
