"""The evaluation's non-learned planners against independent references
(tests/reference.py, a plain breadth-first search here) and hand-checked small
maps. SAIL and BB-A*: tests/test_baselines_learned.py."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from reference import allowed, bfs_length, euclidean_distance, optimal_cost, reachable

from vikpath.baselines.apf import repulsive_potential
from vikpath.baselines.fdw import dynamic_weighted_search
from vikpath.baselines.jps import jump_point_search, padded_distance
from vikpath.baselines.planners import PLANNERS, MapContext, make_planner, parse_overrides, parse_planner_list
from vikpath.core.errors import InputError
from vikpath.costs.costmaps import obstacle_distance
from vikpath.search.grid import prepare_grid


def context_for(occupancy, learned_p=None):
    occupancy = np.asarray(occupancy, dtype=np.uint8)
    if learned_p is None:
        learned_p = np.random.default_rng(0).random(occupancy.shape)
    return MapContext(occupancy, obstacle_distance(occupancy), learned_p)


def check_path(path, occupancy, start, goal):
    assert path[0].tolist() == list(start) and path[-1].tolist() == list(goal)
    for (x0, y0), (x1, y1) in zip(path[:-1].tolist(), path[1:].tolist()):
        assert abs(x1 - x0) + abs(y1 - y0) == 1, "not a 4-connected step"
        assert allowed(occupancy, x0, y0, x1 - x0, y1 - y0)


@st.composite
def problems(draw, max_side=12):
    h = draw(st.integers(1, max_side))
    w = draw(st.integers(2 if h == 1 else 1, max_side))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    density = draw(st.sampled_from([0.0, 0.2, 0.35, 0.5]))
    occupancy = (rng.random((h, w)) < density).astype(np.uint8)
    free = np.argwhere(occupancy == 0)
    assume(len(free) >= 1)
    start = tuple(int(v) for v in free[rng.integers(len(free))][::-1])
    goal = tuple(int(v) for v in free[rng.integers(len(free))][::-1])
    return occupancy, start, goal


@pytest.mark.parametrize("name", [n for n in PLANNERS if n not in ("sail", "bbastar")])
@settings(max_examples=40, deadline=None)
@given(problem=problems())
def test_every_planner_finds_a_valid_path_exactly_when_one_exists(name, problem):
    occupancy, start, goal = problem
    attempt = make_planner(name).prepare(context_for(occupancy))(start, goal)
    assert attempt.found == reachable(occupancy, start, goal, 4)
    if attempt.found:
        check_path(attempt.path, occupancy, start, goal)
        assert len(attempt.path) - 1 >= bfs_length(occupancy, start, goal)
    assert attempt.expanded >= 1


@settings(max_examples=80, deadline=None)
@given(problem=problems(max_side=16))
def test_jps_without_safety_terms_is_as_short_as_breadth_first_search(problem):
    occupancy, start, goal = problem
    attempt = make_planner("jps-safe", r=0, k_s=0).prepare(context_for(occupancy))(start, goal)
    expected = bfs_length(occupancy, start, goal)
    assert attempt.found == (expected is not None)
    if attempt.found:
        assert len(attempt.path) - 1 == expected
        assert attempt.scanned >= 1 or start == goal


@settings(max_examples=40, deadline=None)
@given(problem=problems(), w=st.sampled_from([1.0, 1.5, 4.0]))
def test_astar_family_costs_match_scipy_dijkstra(problem, w):
    """astar is optimal; apf-astar is optimal for 1 + U_rep; wastar is
    within w of the optimum (the weighted A* bound)."""
    occupancy, start, goal = problem
    context = context_for(occupancy)
    shortest = optimal_cost(occupancy, np.zeros(occupancy.shape), start, goal, w_o=0, w_s=0,
                            connectivity=4)
    assume(math.isfinite(shortest))
    assert len(make_planner("astar").prepare(context)(start, goal).path) - 1 == shortest
    weighted = make_planner("wastar", w=w).prepare(context)(start, goal)
    assert shortest <= len(weighted.path) - 1 <= w * shortest + 1e-9
    # scipy's transform has no "no obstacle" case: with none, every distance is infinite.
    distance = euclidean_distance(occupancy) if occupancy.any() else np.full(occupancy.shape, np.inf)
    potential = repulsive_potential(distance)
    apf = make_planner("apf-astar").prepare(context)(start, goal).path
    apf_cost = sum(1 + potential[y, x] for x, y in apf[1:].tolist())
    assert apf_cost == pytest.approx(optimal_cost(occupancy, potential, start, goal, w_o=1.0,
                                                  w_s=0.0, connectivity=4))


def test_jps_on_an_open_map_jumps_to_one_corner_then_the_goal():
    occupancy = np.zeros((5, 5), dtype=np.uint8)
    attempt = make_planner("jps-safe", r=0).prepare(context_for(occupancy))((0, 0), (4, 4))
    assert len(attempt.path) == 9
    assert attempt.expanded == 3  # start, the turn at (0, 4), the goal
    assert attempt.path.tolist()[:5] == [[0, y] for y in range(5)]


def test_jps_safe_keeps_away_from_a_single_obstacle():
    occupancy = np.zeros((7, 7), dtype=np.uint8)
    occupancy[3, 3] = 1
    context = context_for(occupancy)
    attempt = make_planner("jps-safe").prepare(context)((0, 3), (6, 3))
    assert not attempt.fell_back
    distance = euclidean_distance(occupancy)
    assert all(distance[y, x] > 1 for x, y in attempt.path[1:-1].tolist())
    assert len(attempt.path) - 1 == 10  # two rows up to clear the inflation, two back down
    plain = make_planner("astar").prepare(context)((0, 3), (6, 3))
    assert len(plain.path) - 1 == 8


def test_jps_safe_falls_back_to_the_plain_map_in_a_one_cell_corridor():
    occupancy = np.ones((3, 5), dtype=np.uint8)
    occupancy[1, :] = 0  # every free cell is at distance 1: inflation closes the corridor
    attempt = make_planner("jps-safe").prepare(context_for(occupancy))((0, 1), (4, 1))
    assert attempt.found and attempt.fell_back
    assert attempt.path.tolist() == [[x, 1] for x in range(5)]


def test_jps_counts_scanned_cells_apart_from_jump_points():
    occupancy = np.zeros((1, 6), dtype=np.uint8)
    grid = prepare_grid(occupancy)
    outcome = jump_point_search(grid, padded_distance(grid, obstacle_distance(occupancy)),
                                (0, 0), (5, 0), safety_weight=0.0)
    assert outcome.expanded == 2  # start and goal
    assert outcome.scanned == 5  # the five cells east of the start; west, north, south are walls


TRAP = np.array([[0, 0, 0, 0, 0],
                 [0, 1, 1, 1, 0],
                 [0, 1, 0, 1, 0],
                 [0, 0, 0, 1, 0],
                 [0, 0, 0, 1, 0]], dtype=np.uint8)


def test_fdw_leaves_a_trap_that_faces_away_from_the_goal():
    """From (2, 2) the goal (4, 2) is east, but the way out is south then
    west: the goal-facing search strands, the unpruned rerun finds the path."""
    grid = prepare_grid(TRAP)
    outcome = dynamic_weighted_search(grid, (2, 2), (4, 2))
    assert outcome.found and outcome.fell_back
    assert len(outcome.path) - 1 == bfs_length(TRAP, (2, 2), (4, 2)) == 12


def test_fdw_heads_straight_for_the_goal_on_an_open_map():
    grid = prepare_grid(np.zeros((6, 6), dtype=np.uint8))
    outcome = dynamic_weighted_search(grid, (0, 0), (5, 5))
    assert not outcome.fell_back and len(outcome.path) - 1 == 10
    assert outcome.expanded == 11  # one expansion per path cell, nothing else


def _mean_expansions(query_for, n_maps=25, seed=5):
    rng = np.random.default_rng(seed)
    totals = []
    for _ in range(n_maps):
        occupancy = (rng.random((24, 24)) < 0.3).astype(np.uint8)
        query = query_for(occupancy)
        free = np.argwhere(occupancy == 0)
        for _ in range(8):
            a, b = free[rng.integers(len(free), size=2)]
            start, goal = (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))
            if reachable(occupancy, start, goal, 4):
                totals.append(query(start, goal).expanded)
    return float(np.mean(totals))


def test_heuristic_weight_cuts_expansions_on_random_maps():
    def with_weight(w):
        return _mean_expansions(lambda occ: make_planner("wastar", w=w).prepare(context_for(occ)))

    astar = _mean_expansions(lambda occ: make_planner("astar").prepare(context_for(occ)))
    assert with_weight(1.0) == astar
    assert with_weight(4.0) < with_weight(2.0) < astar


def test_dynamic_weight_cuts_expansions_on_random_maps():
    def fdw(epsilon, pruned=False):
        def query_for(occupancy):
            grid = prepare_grid(occupancy)
            return lambda s, g: dynamic_weighted_search(grid, s, g, epsilon=epsilon,
                                                        goal_facing_only=pruned)
        return _mean_expansions(query_for)

    astar = _mean_expansions(lambda occ: make_planner("astar").prepare(context_for(occ)))
    assert fdw(0.0) == astar  # epsilon = 0: w(n) = 1, plain A*
    assert fdw(3.0) < fdw(1.0) < astar


def test_vikpath_variants_use_their_weights_and_p():
    occupancy = np.zeros((4, 4), dtype=np.uint8)
    assert make_planner("vikpath").params == {"w_h": 1.0, "w_o": 0.5, "w_s": 0.2, "p": "learned",
                                              "robot_radius": 0.0}
    assert make_planner("vikpath-no-proximity").params["w_o"] == 0.0
    assert make_planner("vikpath-no-smoothing").params["w_s"] == 0.0
    assert make_planner("improved-astar").params["p"] == "geometric"
    assert make_planner("vikpath-target").params == {"w_h": 1.0, "w_o": 0.5, "w_s": 0.2, "p": "target",
                                                     "robot_radius": 0.0}
    assert not make_planner("vikpath-no-proximity").needs_learned_p
    assert not make_planner("vikpath-target").needs_learned_p
    with pytest.raises(InputError, match="needs a learned P"):
        make_planner("vikpath").prepare(MapContext(occupancy, obstacle_distance(occupancy)))


def test_vikpath_avoids_high_p_cells_and_the_no_proximity_variant_does_not():
    occupancy = np.zeros((3, 5), dtype=np.uint8)
    learned_p = np.zeros((3, 5))
    learned_p[0, 1:4] = 1.0  # the straight way along row 0 is "dangerous"
    context = context_for(occupancy, learned_p)
    safe = make_planner("vikpath", w_o=5.0).prepare(context)((0, 0), (4, 0))
    plain = make_planner("vikpath-no-proximity").prepare(context)((0, 0), (4, 0))
    assert all(learned_p[y, x] == 0 for x, y in safe.path.tolist())
    assert plain.path.tolist() == [[x, 0] for x in range(5)]


def test_bad_planner_names_and_parameters_are_input_errors():
    with pytest.raises(InputError, match="unknown planner 'dijkstra'"):
        make_planner("dijkstra")
    with pytest.raises(InputError, match="no parameter 'weight'"):
        make_planner("wastar", weight=2)
    with pytest.raises(InputError, match="bad wastar.w .heavy.: expected a number"):
        make_planner("wastar", w="heavy")
    with pytest.raises(InputError, match="bad fdw-astar.connectivity .4.5.: expected an integer"):
        make_planner("fdw-astar", connectivity="4.5")
    with pytest.raises(InputError, match="unknown planner 'bogus'"):
        parse_planner_list("astar,bogus")
    with pytest.raises(InputError, match="bad --set"):
        parse_overrides(["wastar.w"])
    assert parse_planner_list("table1,astar") == ["wastar", "jps-safe", "sail", "bbastar", "fdw-astar",
                                                  "apf-astar", "vikpath", "astar"]
    assert parse_overrides(["wastar.w=2", "jps-safe.r=0"]) == {"wastar": {"w": "2"},
                                                               "jps-safe": {"r": "0"}}


def test_repulsive_potential_matches_its_formula():
    d = np.array([0.0, 1.0, 1.5, 3.0, 3.5])
    expected = [0.5 * 4 * (1 / max(v, 1) - 1 / 3) ** 2 if v <= 3 else 0.0 for v in d]
    assert repulsive_potential(d).tolist() == pytest.approx(expected)


# --- eval's vikpath planners are the shipped Planner ----------------------------------------

def _eval_vs_plan_many_cases():
    rng = np.random.default_rng(39)
    maps = (rng.random((4, 24, 24)) < 0.07).astype(np.uint8)
    visible = np.ones_like(maps)
    visible[:, 6:14, 8:18] = 0  # a hidden rectangle in every map
    tasks = []
    for m, occupancy in enumerate(maps):
        free = np.argwhere((occupancy == 0) & (visible[m] == 1))[:, ::-1]
        for _ in range(6):
            a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
            tasks.append((m, tuple(int(v) for v in a), tuple(int(v) for v in b)))
    return maps, visible, tasks


@pytest.mark.parametrize("p", ["learned", "geometric", "target"])
@pytest.mark.parametrize("radius", [0.0, 1.5])
@pytest.mark.parametrize("hidden", [False, True])
@pytest.mark.parametrize("border", ["free", "obstacle"])
def test_eval_vikpath_plans_as_plan_many(p, radius, hidden, border):
    """The vikpath row of eval runs what a user calls: per task the same
    path and expansions as vikpath.plan_many with the same options, the
    learned P made by eval's batch (evaluate/learned_p) and by plan_many's
    own, with a robot radius, a visibility mask and each P source; a task
    plan_many refuses (an endpoint in the robot's zone or on an inferred
    obstacle) is not found in eval."""
    from vikpath.evaluate.learned_p import model_prob_maps
    from vikpath.planning.api import plan_many

    maps, visible, tasks = _eval_vs_plan_many_cases()
    masks = visible if hidden else None
    observed = maps * visible if hidden else maps
    learned = model_prob_maps(None, observed, border=border, visible=masks)[0] if p == "learned" else None
    planner = make_planner("vikpath", p=p, robot_radius=radius)
    prob = {"learned": None, "geometric": "geometric", "target": "target"}[p]
    found = refused = 0
    for m in range(len(maps)):
        context = MapContext(observed[m], obstacle_distance(observed[m], border=border),
                             None if learned is None else learned[m], border,
                             visible=None if masks is None else masks[m])
        query = planner.prepare(context)
        mine = [(start, goal) for k, start, goal in tasks if k == m]
        shipped = plan_many(observed[m], np.array([s for s, _ in mine]), np.array([g for _, g in mine]),
                            prob_map=prob, robot_radius=radius or None, border=border, with_metrics=False,
                            visible=None if masks is None else masks[m], workers=1)
        for (start, goal), result in zip(mine, shipped):
            attempt = query(start, goal)
            if result.error is not None:
                refused += 1
                assert not attempt.found
                continue
            assert attempt.found == result.found and attempt.expanded == result.expanded
            if result.found:
                found += 1
                assert np.array_equal(attempt.path, result.path)
    assert found > 0
    if radius:
        assert refused > 0  # some endpoints lie in the robot's zone: both sides refuse them
