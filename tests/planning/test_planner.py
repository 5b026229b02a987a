"""The public API: vikpath.plan and Planner."""

import math

import numpy as np
import pytest
from reference import euclidean_distance, optimal_cost

import vikpath
from vikpath.costs.costmaps import geometric_prob_map
from vikpath.model.inference import BUNDLED_MODEL_NAME


@pytest.fixture
def corridor():
    occupancy = np.zeros((7, 12), dtype=np.uint8)
    occupancy[0:5, 5] = 1
    return occupancy


def test_plan_returns_the_documented_fields(corridor):
    result = vikpath.plan(corridor, (0, 0), (11, 0), prob_map="geometric")
    assert result.found
    assert result.path.dtype.kind == "i" and result.path.shape[1] == 2
    assert result.path[0].tolist() == [0, 0] and result.path[-1].tolist() == [11, 0]
    assert result.length == pytest.approx(result.metrics["path_length"])
    assert result.expanded > 0 and result.latency_ms >= 0
    for key in ("path_safety_score", "average_obstacle_distance", "angular_deviation",
                "average_obstacle_cost", "node_exploration_reduction", "search_latency_ms",
                "prob_map_ms", "shortest_path_length", "length_ratio"):
        assert key in result.metrics
    assert result.metrics["length_ratio"] >= 1.0
    assert result.settings == {"w_h": 1.0, "w_o": 0.5, "w_s": 0.2, "connectivity": 4,
                               "cost": "geometric", "prune_dominated": True,
                               "turn_aware_heuristic": True, "border": "free"}


def test_geometric_cost_is_optimal_and_equals_passing_the_map(corridor):
    result = vikpath.plan(corridor, (0, 6), (11, 6), prob_map="geometric")
    prob_map = geometric_prob_map(corridor)
    expected = optimal_cost(corridor, prob_map, (0, 6), (11, 6), w_o=0.5, w_s=0.2, connectivity=4)
    assert result.cost == pytest.approx(expected)
    explicit = vikpath.plan(corridor, (0, 6), (11, 6), prob_map=prob_map)
    assert explicit.cost == pytest.approx(result.cost)
    assert explicit.settings["cost"] == "prob_map"


def test_target_cost_is_r_of_i_and_equals_passing_it(corridor):
    from vikpath.costs.costmaps import proximity_target

    result = vikpath.plan(corridor, (0, 6), (11, 6), prob_map="target")
    same = vikpath.plan(corridor, (0, 6), (11, 6), prob_map=proximity_target(corridor))
    assert result.settings["cost"] == "target" and same.settings["cost"] == "prob_map"
    np.testing.assert_array_equal(result.path, same.path)
    assert result.cost == same.cost
    np.testing.assert_array_equal(vikpath.Planner(corridor, prob_map="target").prob_map, proximity_target(corridor))


def test_obstacle_weight_keeps_the_path_further_from_obstacles():
    occupancy = np.zeros((15, 30), dtype=np.uint8)
    occupancy[0, :] = 1  # a wall along the top; the goal is along it
    plain = vikpath.plan(occupancy, (0, 1), (29, 1), prob_map="geometric", w_o=0.0, w_s=0.0)
    careful = vikpath.plan(occupancy, (0, 1), (29, 1), prob_map="geometric", w_o=3.0, w_s=0.0)
    assert careful.metrics["average_obstacle_distance"] > plain.metrics["average_obstacle_distance"]
    assert careful.length >= plain.length


def test_unreachable_goal_is_not_found_not_an_error():
    occupancy = np.zeros((5, 5), dtype=np.uint8)
    occupancy[:, 2] = 1
    result = vikpath.plan(occupancy, (0, 0), (4, 4), prob_map="geometric")
    assert not result.found and result.path is None
    assert result.cost == math.inf and result.length == math.inf
    assert result.to_dict()["cost"] is None and result.to_dict()["path"] is None


def test_planner_answers_many_queries_on_one_map(corridor):
    planner = vikpath.Planner(corridor, prob_map="geometric", w_s=0.0, w_o=0.0)
    distance = euclidean_distance(corridor)
    for goal in [(11, 0), (11, 6), (6, 3)]:
        result = planner.plan((0, 0), goal)
        clearance = distance[result.path[:, 1], result.path[:, 0]]
        assert result.metrics["path_safety_score"] == pytest.approx(clearance.sum())
        # Without P or turns this is standard A*: the shortest path.
        assert result.metrics["length_ratio"] == pytest.approx(1.0)
        assert result.metrics["node_exploration_reduction"] == 0.0


@pytest.mark.parametrize("kwargs, message", [
    (dict(occupancy=np.zeros(5)), "2-D"),
    (dict(occupancy=np.zeros((0, 4))), "empty"),
    (dict(occupancy=np.full((3, 3), 0.5)), "only 0"),
    (dict(occupancy=np.array([["a"]])), "numeric"),
    (dict(start=(12, 0)), "start (12, 0) is outside"),
    (dict(goal=(0, -1)), "goal (0, -1) is outside"),
    (dict(start=(5, 0)), "start (5, 0) is on an obstacle"),
    (dict(start=(0.5, 1)), "pair of integers"),
    (dict(start="0,0"), "pair of integers"),
    (dict(prob_map=np.zeros((2, 2))), "shape"),
    (dict(prob_map=np.full((7, 12), 2.0)), "[0, 1]"),
    (dict(prob_map=np.full((7, 12), np.nan)), "[0, 1]"),
    (dict(w_o=-1), "w_o"),
    (dict(w_h=float("inf")), "w_h"),
    (dict(w_s="x"), "w_s"),
    (dict(connectivity=6), "connectivity"),
    (dict(prob_map="learned"), "'geometric'"),
    (dict(prob_map=np.zeros((7, 12)), model="m.pt"), "not both"),
    (dict(prob_map=None, model="missing-model.pt"), "no such model file"),
])
def test_bad_arguments_raise_value_error_naming_the_value(corridor, kwargs, message):
    arguments = dict(occupancy=corridor, start=(0, 0), goal=(11, 0), prob_map="geometric")
    arguments.update(kwargs)
    occupancy = arguments.pop("occupancy")
    start, goal = arguments.pop("start"), arguments.pop("goal")
    with pytest.raises(ValueError) as caught:
        vikpath.plan(occupancy, start, goal, **arguments)
    assert message in str(caught.value)


def test_default_p_is_the_bundled_model(corridor):
    result = vikpath.plan(corridor, (0, 6), (11, 6))
    assert result.found
    assert result.settings["cost"].startswith(f"model {BUNDLED_MODEL_NAME} sha256:")
    assert result.metrics["prob_map_ms"] > 0
    # Obstacles weigh more than open space in the learned P too.
    planner = vikpath.Planner(corridor)
    assert planner.prob_map[corridor == 1].mean() > planner.prob_map[corridor == 0].mean()
    assert planner.prob_map.min() >= 0 and planner.prob_map.max() <= 1
