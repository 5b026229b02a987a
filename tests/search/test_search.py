"""The weighted A* kernel against independent references (tests/reference.py)."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from reference import allowed, optimal_cost, path_cost, reachable, turn_angle

from vikpath.search.astar import goal_sector, search
from vikpath.search.grid import MOVES, TURN_BOUND, prepare_grid
from vikpath.search.workspace import GENERATION_LIMIT, SearchWorkspace


@st.composite
def problems(draw, max_side=8):
    """A random small map, a P field, and two free cells."""
    h = draw(st.integers(1, max_side))
    w = draw(st.integers(2 if h == 1 else 1, max_side))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    density = draw(st.sampled_from([0.0, 0.15, 0.3, 0.45]))
    occupancy = (rng.random((h, w)) < density).astype(np.uint8)
    free = np.argwhere(occupancy == 0)
    assume(len(free) >= 1)
    start = tuple(int(v) for v in free[rng.integers(len(free))][::-1])
    goal = tuple(int(v) for v in free[rng.integers(len(free))][::-1])
    prob_map = rng.random((h, w))
    return occupancy, prob_map, start, goal


def _check_path(path, occupancy, start, goal, connectivity):
    assert path[0].tolist() == list(start) and path[-1].tolist() == list(goal)
    for (x0, y0), (x1, y1) in zip(path[:-1].tolist(), path[1:].tolist()):
        assert allowed(occupancy, x0, y0, x1 - x0, y1 - y0), (x0, y0, x1, y1)
        step = (abs(x1 - x0), abs(y1 - y0))
        assert step in ((1, 0), (0, 1)) or (connectivity == 8 and step == (1, 1))


@pytest.mark.parametrize("prune_dominated, turn_aware", [(True, True), (False, False),
                                                         (True, False), (False, True)])
@pytest.mark.parametrize("connectivity", [4, 8])
@settings(max_examples=60, deadline=None)
@given(problem=problems(), w_o=st.sampled_from([0.0, 0.5, 2.0]), w_s=st.sampled_from([0.0, 0.2, 1.0]))
def test_cost_is_optimal_with_unit_heuristic_weight(problem, w_o, w_s, connectivity, prune_dominated,
                                                    turn_aware):
    occupancy, prob_map, start, goal = problem
    grid = prepare_grid(occupancy, w_o * prob_map, connectivity=connectivity)
    outcome = search(grid, start, goal, w_h=1.0, w_s=w_s, prune_dominated=prune_dominated,
                     turn_aware_heuristic=turn_aware)
    expected = optimal_cost(occupancy, prob_map, start, goal, w_o=w_o, w_s=w_s,
                            connectivity=connectivity)
    assert outcome.found == math.isfinite(expected)
    assert outcome.found == reachable(occupancy, start, goal, connectivity)
    if outcome.found:
        _check_path(outcome.path, occupancy, start, goal, connectivity)
        assert outcome.cost == pytest.approx(expected, abs=1e-9)
        # The reported cost is the cost of the path returned.
        assert path_cost(outcome.path.tolist(), prob_map, w_o=w_o, w_s=w_s) == pytest.approx(outcome.cost)
    else:
        assert outcome.path is None and outcome.cost == math.inf


@pytest.mark.parametrize("connectivity", [4, 8])
@settings(max_examples=60, deadline=None)
@given(problem=problems(max_side=12), w_h=st.sampled_from([1.5, 3.0, 10.0]))
def test_inflated_heuristic_still_returns_valid_paths(problem, w_h, connectivity):
    occupancy, prob_map, start, goal = problem
    grid = prepare_grid(occupancy, 0.5 * prob_map, connectivity=connectivity)
    outcome = search(grid, start, goal, w_h=w_h, w_s=0.2)
    assert outcome.found == reachable(occupancy, start, goal, connectivity)
    if outcome.found:
        _check_path(outcome.path, occupancy, start, goal, connectivity)
        optimum = optimal_cost(occupancy, prob_map, start, goal, w_o=0.5, w_s=0.2,
                               connectivity=connectivity)
        assert optimum - 1e-9 <= outcome.cost
        assert path_cost(outcome.path.tolist(), prob_map, w_o=0.5, w_s=0.2) == pytest.approx(outcome.cost)


def test_hand_checked_detour_around_a_wall():
    occupancy = np.array([[0, 0, 1, 0, 0],
                          [0, 0, 1, 0, 0],
                          [0, 0, 0, 0, 0]], dtype=np.uint8)
    grid = prepare_grid(occupancy, None, connectivity=4)
    outcome = search(grid, (0, 0), (4, 0), w_s=1.0)
    # Down the left column and up the right one: two right-angle turns.
    assert outcome.path.tolist() == [[0, 0], [0, 1], [0, 2], [1, 2], [2, 2], [3, 2], [4, 2],
                                     [4, 1], [4, 0]]
    assert outcome.cost == pytest.approx(8 + 2 * (math.pi / 2))


def test_turn_penalty_prefers_the_straighter_of_equal_length_paths():
    occupancy = np.zeros((4, 4), dtype=np.uint8)
    grid = prepare_grid(occupancy, None, connectivity=4)
    smooth = search(grid, (0, 0), (3, 3), w_s=0.5)
    xs = smooth.path[:, 0]
    turns = np.count_nonzero(np.diff(np.diff(xs) != 0))
    assert len(smooth.path) == 7 and turns == 1
    assert smooth.cost == pytest.approx(6 + 0.5 * math.pi / 2)


def test_no_corner_cutting_with_eight_neighbours():
    occupancy = np.array([[0, 1],
                          [1, 0]], dtype=np.uint8)
    grid = prepare_grid(occupancy, None, connectivity=8)
    assert not search(grid, (0, 0), (1, 1)).found
    occupancy = np.array([[0, 0],
                          [1, 0]], dtype=np.uint8)
    grid = prepare_grid(occupancy, None, connectivity=8)
    assert search(grid, (0, 0), (1, 1)).path.tolist() == [[0, 0], [1, 0], [1, 1]]


def test_start_equal_to_goal():
    grid = prepare_grid(np.zeros((3, 3), np.uint8), None)
    outcome = search(grid, (1, 1), (1, 1), w_s=0.2)
    assert outcome.found and outcome.path.tolist() == [[1, 1]] and outcome.cost == 0.0
    assert outcome.expanded == 1


def test_closed_states_are_reopened_when_a_cheaper_path_appears():
    # An inflated heuristic drives the search straight at the goal through a
    # costly cell; the cheaper detour is found later and must replace it.
    occupancy = np.zeros((3, 6), dtype=np.uint8)
    cost = np.zeros((3, 6))
    cost[0, 1:5] = 5.0
    grid = prepare_grid(occupancy, cost, connectivity=4)
    exact = search(grid, (0, 0), (5, 0), w_h=1.0)
    greedy = search(grid, (0, 0), (5, 0), w_h=3.0)
    assert exact.cost == pytest.approx(7.0)
    assert greedy.found and greedy.cost >= exact.cost


def test_cell_state_and_directional_state_agree_without_turn_cost():
    rng = np.random.default_rng(39)
    occupancy = (rng.random((20, 20)) < 0.25).astype(np.uint8)
    occupancy[0, 0] = occupancy[19, 19] = 0
    prob_map = rng.random((20, 20))
    grid = prepare_grid(occupancy, 0.5 * prob_map, connectivity=8)
    cell = search(grid, (0, 0), (19, 19), w_s=0.0, directional=False)
    state = search(grid, (0, 0), (19, 19), w_s=0.0, directional=True)
    assert cell.found == state.found
    if cell.found:
        assert cell.cost == pytest.approx(state.cost)
        assert state.expanded >= cell.expanded


@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("speed_up", ["prune_dominated", "turn_aware_heuristic"])
def test_each_speed_up_keeps_the_cost_and_expands_fewer_states(connectivity, speed_up):
    rng = np.random.default_rng(39)
    pruned_total = full_total = 0
    for _ in range(20):
        occupancy = (rng.random((24, 24)) < 0.2).astype(np.uint8)
        occupancy[0, 0] = occupancy[23, 23] = 0
        grid = prepare_grid(occupancy, 0.5 * rng.random((24, 24)), connectivity=connectivity)
        pruned = search(grid, (0, 0), (23, 23), w_s=0.2, **{speed_up: True})
        full = search(grid, (0, 0), (23, 23), w_s=0.2, **{speed_up: False})
        assert pruned.found == full.found
        if full.found:
            assert pruned.cost == pytest.approx(full.cost)
            pruned_total += pruned.expanded
            full_total += full.expanded
    assert pruned_total < (0.8 if speed_up == "prune_dominated" else 0.99) * full_total


def test_workspace_reuse_gives_the_same_answers_as_a_fresh_one():
    rng = np.random.default_rng(7)
    shared = SearchWorkspace()
    for _ in range(30):
        side = int(rng.integers(2, 30))
        occupancy = (rng.random((side, side + 3)) < 0.3).astype(np.uint8)
        free = np.argwhere(occupancy == 0)
        if len(free) < 2:
            continue
        (sy, sx), (gy, gx) = free[rng.choice(len(free), 2, replace=False)]
        grid = prepare_grid(occupancy, rng.random(occupancy.shape), connectivity=4)
        a = search(grid, (sx, sy), (gx, gy), w_s=0.2, workspace=shared)
        b = search(grid, (sx, sy), (gx, gy), w_s=0.2, workspace=SearchWorkspace())
        assert (a.found, a.cost, a.expanded) == (b.found, b.cost, b.expanded)


def test_generation_counter_wraps_cleanly():
    """Generations wrap at GENERATION_LIMIT (uint16 stamps): the stamps are
    cleared then, or a cell stamped by an early query with the generation
    the counter starts again at would read as reached, with its stale g."""
    workspace = SearchWorkspace()
    occupancy = np.zeros((5, 5), np.uint8)
    occupancy[1:4, 2] = 1
    grid = prepare_grid(occupancy, None)
    for w_s in (0.0, 0.2):
        # an early query stamps its cells with generation 3, which the second
        # query after the wrap takes again (a query takes two: begin, then the kernel)
        search(grid, (0, 0), (4, 4), w_s=w_s, workspace=workspace)  # the arrays (a new one starts at 0)
        workspace.generation = 1
        search(grid, (0, 0), (4, 4), w_s=w_s, workspace=workspace)
        workspace.generation = GENERATION_LIMIT - 2
        for start, goal in (((4, 4), (0, 4)), ((4, 0), (0, 0)), ((0, 2), (4, 2)), ((4, 4), (0, 0))):
            again = search(grid, start, goal, w_s=w_s, workspace=workspace)
            fresh = search(grid, start, goal, w_s=w_s, workspace=SearchWorkspace())
            assert (again.cost, again.expanded, again.path.tolist()) == (
                fresh.cost, fresh.expanded, fresh.path.tolist())
        assert workspace.generation < 10


def _least_turning(connectivity, side=9):
    """Brute force: the least total turning angle from the centre of an open
    ``side`` x ``side`` grid to every cell, for each initial heading (the
    last row: no heading yet), by Dijkstra over (heading, cell)."""
    import heapq

    moves = MOVES[:connectivity]
    centre = side // 2
    least = np.full((connectivity + 1, side, side), np.inf)
    for first_heading in range(connectivity + 1):
        best = {}
        queue = [(0.0, first_heading, centre, centre)]
        while queue:
            turned, heading, x, y = heapq.heappop(queue)
            if best.get((heading, x, y), np.inf) <= turned:
                continue
            best[heading, x, y] = turned
            least[first_heading, y, x] = min(least[first_heading, y, x], turned)
            for move, (dx, dy) in enumerate(moves):
                if 0 <= x + dx < side and 0 <= y + dy < side:
                    turn = 0.0 if heading == connectivity else turn_angle(moves[heading], (dx, dy))
                    heapq.heappush(queue, (turned + turn, move, x + dx, y + dy))
    return least, centre


@pytest.mark.parametrize("connectivity", [4, 8])
def test_turn_bound_is_the_least_turning_on_open_ground(connectivity):
    """The directional search adds w_s x TURN_BOUND to h0. It must never exceed
    the turning any path needs (else the optimum could be missed); on open
    ground it is exactly that least turning, so it is as tight as it can be."""
    least, centre = _least_turning(connectivity)
    table = TURN_BOUND[connectivity]
    side = least.shape[1]
    for heading in range(connectivity + 1):
        for y in range(side):
            for x in range(side):
                sector = goal_sector(y - centre, x - centre)
                assert table[heading, sector] == pytest.approx(least[heading, y, x], abs=1e-12), \
                    (heading, x - centre, y - centre)
