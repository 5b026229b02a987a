"""The public API's compiled fast path and plan_many, against the pipeline
they replace: the full obstacle distance, prepare_grid, search and
path_metrics as separate steps (what Planner.plan did before issue 12)."""

import os
import signal
import threading
import time

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt

import vikpath
from vikpath.costs.costmaps import obstacle_distance
from vikpath.search.astar import search
from vikpath.search.grid import column_distances, prepare_grid
from vikpath.search.path_metrics import exploration_reduction, path_clearance, path_metrics

TIMINGS = ("search_latency_ms", "prob_map_ms")


def reference_plan(occupancy, start, goal, prob_map, *, w_h=1.0, w_o=0.5, w_s=0.2, connectivity=4):
    """The result the step-by-step pipeline gives: (path, cost, length, expanded, metrics)."""
    occupancy = occupancy.astype(np.uint8)
    distance = obstacle_distance(occupancy)
    grid = prepare_grid(occupancy, w_o * prob_map, connectivity=connectivity)
    outcome = search(grid, start, goal, w_h=w_h, w_s=w_s)
    if not outcome.found:
        return None, outcome.cost, float("inf"), outcome.expanded, {}
    values = path_metrics(outcome.path, distance, prob_map)
    reference = search(prepare_grid(occupancy, connectivity=connectivity), start, goal, w_h=1.0, w_s=0.0)
    shortest = path_metrics(reference.path, distance, prob_map)["path_length"]
    values.update(node_exploration_reduction=exploration_reduction(outcome.expanded, reference.expanded),
                  reference_expanded=reference.expanded, shortest_path_length=shortest,
                  length_ratio=values["path_length"] / shortest if shortest > 0 else 1.0)
    return outcome.path, outcome.cost, values["path_length"], outcome.expanded, values


def random_problem(rng, height=None, width=None, density=None):
    height = height or int(rng.integers(2, 40))
    width = width or int(rng.integers(2, 40))
    occupancy = (rng.random((height, width)) < (density if density is not None else rng.uniform(0, 0.4)))
    occupancy = occupancy.astype(np.uint8)
    free = np.argwhere(occupancy == 0)
    if len(free) < 2:
        occupancy[0, 0] = occupancy[-1, -1] = 0
        free = np.argwhere(occupancy == 0)
    a, b = free[rng.choice(len(free), 2, replace=len(free) < 2)]
    prob_map = np.clip(rng.random((height, width)) * rng.uniform(0, 1.5), 0, 1)
    return occupancy, prob_map, (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))


def assert_same(result, expected):
    path, cost, length, expanded, values = expected
    if path is None:
        assert not result.found and result.path is None
    else:
        assert result.found
        np.testing.assert_array_equal(result.path, path)
    assert result.cost == cost and result.length == length and result.expanded == expanded
    assert {k: v for k, v in result.metrics.items() if k not in TIMINGS} == values


@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("w_s", [0.0, 0.2])
def test_plan_equals_the_step_by_step_pipeline_on_random_maps(connectivity, w_s):
    rng = np.random.default_rng(12 + connectivity + int(10 * w_s))
    found = 0
    for _ in range(60):
        occupancy, prob_map, start, goal = random_problem(rng)
        expected = reference_plan(occupancy, start, goal, prob_map, w_s=w_s, connectivity=connectivity)
        result = vikpath.plan(occupancy, start, goal, prob_map=prob_map, w_s=w_s, connectivity=connectivity)
        assert_same(result, expected)
        found += result.found
        quick = vikpath.plan(occupancy, start, goal, prob_map=prob_map, w_s=w_s,
                             connectivity=connectivity, with_metrics=False)
        assert (quick.found, quick.cost, quick.length, quick.expanded) == (
            result.found, result.cost, result.length, result.expanded)
        assert set(quick.metrics) == set(TIMINGS)
    assert found > 30


def test_planner_on_one_map_equals_the_pipeline_for_every_query():
    rng = np.random.default_rng(5)
    occupancy, prob_map, _, _ = random_problem(rng, 48, 48, 0.25)
    planner = vikpath.Planner(occupancy, prob_map=prob_map)
    free = np.argwhere(occupancy == 0)
    for _ in range(40):
        (ay, ax), (by, bx) = free[rng.choice(len(free), 2)]
        start, goal = (int(ax), int(ay)), (int(bx), int(by))
        assert_same(planner.plan(start, goal), reference_plan(occupancy, start, goal, prob_map))


@pytest.mark.parametrize("dtype", [bool, np.int64, np.float32])
def test_other_occupancy_dtypes_plan_as_uint8(dtype):
    rng = np.random.default_rng(3)
    occupancy, prob_map, start, goal = random_problem(rng, 20, 30, 0.2)
    expected = vikpath.plan(occupancy, start, goal, prob_map=prob_map)
    result = vikpath.plan(occupancy.astype(dtype), start, goal, prob_map=prob_map.astype(np.float32))
    same_p = vikpath.plan(occupancy.astype(dtype), start, goal, prob_map=prob_map.astype(np.float32).astype(float))
    assert result.cost == same_p.cost and result.expanded == same_p.expanded
    assert expected.found == result.found
    # a non-contiguous view is read as it is
    wide = np.zeros((20, 60), dtype=dtype)
    wide[:, ::2] = occupancy
    view = vikpath.plan(wide[:, ::2], start, goal, prob_map=prob_map)
    assert view.cost == expected.cost and view.metrics == {**expected.metrics, **{k: view.metrics[k] for k in TIMINGS}}


@pytest.mark.parametrize("border", ["free", "obstacle"])
def test_path_clearance_is_the_exact_distance_transform(border):
    rng = np.random.default_rng(8)
    for density in (0.0, 0.02, 0.2, 0.6):
        occupancy = (rng.random((23, 31)) < density).astype(np.uint8)
        walled = border == "obstacle"
        padded = np.pad(occupancy, 1, constant_values=1) if walled else occupancy
        if padded.any():
            expected = distance_transform_edt(padded == 0)
            expected = expected[1:-1, 1:-1] if walled else expected
        else:
            expected = np.full(occupancy.shape, np.inf)
        np.testing.assert_array_equal(obstacle_distance(occupancy, border=border), expected)
        passable = prepare_grid(occupancy).passable
        cells = np.argwhere(np.ones(occupancy.shape, bool))[:, ::-1].copy()  # every (x, y)
        column_sq = column_distances(passable, *occupancy.shape, walled)
        got = path_clearance(cells, column_sq, walled).reshape(occupancy.shape)
        np.testing.assert_array_equal(got, expected)


def test_bad_values_are_still_named():
    occupancy = np.zeros((4, 5))
    occupancy[2, 3] = 0.5
    with pytest.raises(vikpath.InputError, match=r"0\.5\)? at x=3, y=2"):
        vikpath.plan(occupancy, (0, 0), (4, 0), prob_map=np.zeros((4, 5)))
    prob_map = np.zeros((4, 5))
    prob_map[1, 1] = np.inf
    with pytest.raises(vikpath.InputError, match="found 1 NaN or infinite"):
        vikpath.plan(np.zeros((4, 5)), (0, 0), (4, 0), prob_map=prob_map)
    prob_map[1, 1] = -0.25
    with pytest.raises(vikpath.InputError, match=r"found range \[-0\.25, 0\]"):
        vikpath.plan(np.zeros((4, 5)), (0, 0), (4, 0), prob_map=prob_map)


# plan_many -----------------------------------------------------------------------

def _without_timings(result):
    return {k: v for k, v in result.metrics.items() if k not in TIMINGS}


def assert_results_equal(got, expected):
    assert len(got) == len(expected)
    for a, b in zip(got, expected):
        assert (a.found, a.cost, a.length, a.expanded, a.error, a.settings) == (
            b.found, b.cost, b.length, b.expanded, b.error, b.settings)
        assert (a.path is None) == (b.path is None)
        if a.path is not None:
            np.testing.assert_array_equal(a.path, b.path)
        assert _without_timings(a) == _without_timings(b)


def _stack(rng, n=40, side=24):
    maps, probs, starts, goals = [], [], [], []
    for _ in range(n):
        occupancy, prob_map, start, goal = random_problem(rng, side, side)
        maps.append(occupancy), probs.append(prob_map), starts.append(start), goals.append(goal)
    return np.stack(maps), np.stack(probs), np.array(starts), np.array(goals)


@pytest.mark.parametrize("workers", [1, 2, 3])
@pytest.mark.parametrize("with_metrics", [True, False])
def test_plan_many_on_a_stack_equals_a_loop_of_plan(workers, with_metrics):
    maps, probs, starts, goals = _stack(np.random.default_rng(workers))
    expected = [vikpath.plan(m, tuple(s), tuple(g), prob_map=p, with_metrics=with_metrics)
                for m, p, s, g in zip(maps, probs, starts, goals)]
    got = vikpath.plan_many(maps, starts, goals, prob_map=probs, with_metrics=with_metrics, workers=workers)
    assert_results_equal(got, expected)
    for cost in ("geometric", "target"):
        expected = [vikpath.plan(m, tuple(s), tuple(g), prob_map=cost, w_s=0.0, connectivity=8)
                    for m, s, g in zip(maps, starts, goals)]
        got = vikpath.plan_many(maps, starts, goals, prob_map=cost, w_s=0.0, connectivity=8, workers=workers)
        assert_results_equal(got, expected)


def test_plan_many_on_one_map_equals_a_loop_of_plan():
    rng = np.random.default_rng(21)
    occupancy, prob_map, _, _ = random_problem(rng, 40, 40, 0.2)
    free = np.argwhere(occupancy == 0)[:, ::-1]
    starts, goals = free[rng.choice(len(free), 50)], free[rng.choice(len(free), 50)]
    expected = [vikpath.plan(occupancy, tuple(s), tuple(g), prob_map=prob_map) for s, g in zip(starts, goals)]
    assert_results_equal(vikpath.plan_many(occupancy, starts, goals, prob_map=prob_map, workers=2), expected)


def test_plan_many_gives_each_bad_query_its_error_and_runs_the_rest():
    maps, probs, starts, goals = _stack(np.random.default_rng(4), n=8)
    maps[2, 0, 0] = 1
    starts[2] = (0, 0)  # on an obstacle
    goals[4] = (24, 3)  # off the map
    maps[6, 5, 5] = 7  # not a 0/1 map
    results = vikpath.plan_many(maps, starts, goals, prob_map=probs, workers=2)
    for i in (2, 4, 6):
        with pytest.raises(vikpath.InputError) as caught:
            vikpath.plan(maps[i], tuple(starts[i]), tuple(goals[i]), prob_map=probs[i])
        assert results[i].error == str(caught.value)
        assert not results[i].found and results[i].path is None and results[i].expanded == 0
        assert results[i].to_dict()["error"] == str(caught.value)
    good = [i for i in range(8) if i not in (2, 4, 6)]
    assert_results_equal([results[i] for i in good],
                         [vikpath.plan(maps[i], tuple(starts[i]), tuple(goals[i]), prob_map=probs[i])
                          for i in good])
    assert all(results[i].error is None and "error" not in results[i].to_dict() for i in good)
    # one map: a bad point is that query's error too
    one = vikpath.plan_many(maps[0], [(0, 0), (-1, 0), tuple(starts[0])], [tuple(goals[0])] * 3,
                            prob_map=probs[0])
    assert one[1].error == "start (-1, 0) is outside the 24x24 map (x in 0..23, y in 0..23)"
    assert one[2].error is None


@pytest.mark.parametrize("options", [
    dict(),
    dict(connectivity=8, w_h=1.5, border="obstacle"),
    dict(prune_dominated=False, turn_aware_heuristic=False, w_s=0.5),
    dict(w_s=0.0),
])
@pytest.mark.parametrize("with_metrics", [True, False])
def test_planner_plan_many_equals_its_own_plan(options, with_metrics):
    # many chunks (> MAX_CHUNK_QUERIES queries), the Planner's options honoured
    rng = np.random.default_rng(len(options))
    occupancy, prob_map, _, _ = random_problem(rng, 30, 30, 0.25)
    planner = vikpath.Planner(occupancy, prob_map=prob_map, **options)
    free = np.argwhere(occupancy == 0)[:, ::-1]
    starts, goals = free[rng.choice(len(free), 150)], free[rng.choice(len(free), 150)]
    starts[7] = (-3, 2)  # off the map
    expected = []
    for s, g in zip(starts, goals):
        try:
            expected.append(planner.plan(tuple(s.tolist()), tuple(g.tolist()), with_metrics=with_metrics))
        except vikpath.InputError as error:
            expected.append(str(error))
    for workers in (1, 2):
        got = planner.plan_many(starts, goals, with_metrics=with_metrics, workers=workers)
        assert got[7].error == expected[7] and not got[7].found
        assert_results_equal(got[:7] + got[8:], expected[:7] + expected[8:])
    assert planner.plan_many(np.zeros((0, 2), int), np.zeros((0, 2), int)) == []


def test_shared_chunks_come_in_order_from_both_threads():
    from vikpath.planning.chunks import _SharedChunks

    threads = set()

    def run(bounds):
        threads.add(threading.get_ident())
        time.sleep(0.002 * (bounds[0] % 3))  # uneven chunks, so the threads interleave
        return list(range(*bounds))

    chunks = [(k, k + 1) for k in range(40)]
    assert [x for chunk in _SharedChunks(run, chunks, helpers=1) for x in chunk] == list(range(40))
    assert len(threads) == 2  # the iterating thread and one helper both planned


def test_shared_chunks_raise_an_error_in_its_place_and_stop_when_left():
    from vikpath.planning.chunks import _SharedChunks

    def run(bounds):
        if bounds[0] == 5:
            raise RuntimeError("chunk 5")
        time.sleep(0.001)
        return [bounds[0]]

    got = []
    with pytest.raises(RuntimeError, match="chunk 5"):
        for chunk in _SharedChunks(run, [(k, k + 1) for k in range(20)], helpers=1):
            got.extend(chunk)
    assert got == [0, 1, 2, 3, 4]
    ran = []

    def slow(bounds):
        ran.append(bounds[0])
        time.sleep(0.005)
        return [bounds[0]]

    shared = iter(_SharedChunks(slow, [(k, k + 1) for k in range(200)], helpers=1))
    assert next(shared) == [0]
    shared.close()  # the caller leaves: the helper takes at most the chunk it has
    time.sleep(0.05)
    count = len(ran)
    time.sleep(0.05)
    assert len(ran) == count < 200


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no os.fork on this platform")
def test_plan_many_keeps_its_threads_and_works_in_a_forked_child():
    occupancy = np.zeros((40, 40), dtype=np.uint8)
    planner = vikpath.Planner(occupancy, prob_map="geometric")
    starts, goals = np.zeros((100, 2), int), np.full((100, 2), 39)
    expected = planner.plan_many(starts, goals, workers=2)
    names = {thread.name for thread in threading.enumerate()}
    planner.plan_many(starts, goals, workers=2)
    assert {thread.name for thread in threading.enumerate()} == names  # the same pool, no new threads
    pid = os.fork()  # the child inherits the pool but not its threads
    if pid == 0:
        try:
            got = planner.plan_many(starts, goals, workers=2)
            os._exit(0 if [r.cost for r in got] == [r.cost for r in expected] else 1)
        finally:
            os._exit(2)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.05)
    else:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        pytest.fail("plan_many in a forked child hung")
    assert os.waitstatus_to_exitcode(status) == 0


def test_planner_plan_many_refuses_bad_arrays_and_workers():
    planner = vikpath.Planner(np.zeros((6, 6), dtype=np.uint8), prob_map="geometric")
    with pytest.raises(vikpath.InputError, match=r"goals must be an \(2, 2\) array"):
        planner.plan_many([(0, 0), (1, 1)], [(5, 5)])
    with pytest.raises(vikpath.InputError, match="workers"):
        planner.plan_many([(0, 0)], [(5, 5)], workers=0)


@pytest.mark.parametrize("kwargs, message", [
    (dict(starts=np.zeros((3, 3))), r"starts must be an \(5, 2\) array"),
    (dict(goals=np.zeros((4, 2))), r"goals must be an \(5, 2\) array"),
    (dict(occupancy=np.zeros(5)), "one \\(H, W\\) map or an \\(N, H, W\\) stack"),
    (dict(prob_map=np.zeros((5, 3, 3))), "prob_map has shape"),
    (dict(w_o=-1.0), "w_o"),
    (dict(connectivity=6), "connectivity"),
    (dict(workers=0), "workers"),
    (dict(border="wall"), "border"),
    (dict(prob_map="learned"), "'geometric'"),
])
def test_plan_many_refuses_arguments_that_concern_every_query(kwargs, message):
    arguments = dict(occupancy=np.zeros((5, 6, 6), dtype=np.uint8), starts=np.zeros((5, 2), int),
                     goals=np.ones((5, 2), int), prob_map="geometric")
    arguments.update(kwargs)
    with pytest.raises(vikpath.InputError, match=message):
        vikpath.plan_many(arguments.pop("occupancy"), arguments.pop("starts"), arguments.pop("goals"),
                          **arguments)


def _same_result(a, b):
    assert (a.found, a.cost, a.length, a.expanded, a.settings, a.error) == \
        (b.found, b.cost, b.length, b.expanded, b.settings, b.error)
    assert type(a.expanded) is int and type(a.cost) is float and type(a.length) is float
    if a.path is None:
        assert b.path is None
    else:
        np.testing.assert_array_equal(a.path, b.path)
    strip = lambda m: {k: v for k, v in m.items() if k not in TIMINGS}  # noqa: E731
    assert strip(a.metrics) == strip(b.metrics) and set(a.metrics) == set(b.metrics)


@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("border", ["free", "obstacle"])
def test_one_call_fast_path_equals_a_planner(connectivity, border):
    """vikpath.plan with an array P runs without a Planner, on the thread's
    scratch arrays of the last map shape: maps of changing and repeating
    shapes, both modes, with and without metrics, give what Planner gives."""
    rng = np.random.default_rng(1212)
    shapes = [(9, 13), (9, 13), (20, 7), (9, 13), (31, 31), (31, 31)]
    for height, width in shapes * 3:
        occupancy, prob_map, start, goal = random_problem(rng, height, width)
        for w_s in (0.0, 0.2):
            for with_metrics in (True, False):
                options = dict(prob_map=prob_map, w_s=w_s, connectivity=connectivity, border=border)
                fast = vikpath.plan(occupancy, start, goal, with_metrics=with_metrics, **options)
                slow = vikpath.Planner(occupancy, **options).plan(start, goal, with_metrics=with_metrics)
                _same_result(fast, slow)
                if not with_metrics:
                    assert set(fast.metrics) == set(TIMINGS)


def test_one_call_fast_path_leaves_odd_inputs_to_the_planner():
    """Points as numpy integers or arrays, bool maps, float32 P, integer
    weights: the same answers; bad ones raise what Planner raises."""
    rng = np.random.default_rng(7)
    occupancy, prob_map, start, goal = random_problem(rng, 15, 17, density=0.2)
    expected = vikpath.Planner(occupancy, prob_map=prob_map).plan(start, goal)
    for variant in (dict(start=np.array(start), goal=list(goal)),
                    dict(start=(np.int64(start[0]), start[1])),
                    dict(occupancy=occupancy.astype(bool)),
                    dict(w_h=1, w_o=0.5)):
        arguments = dict(occupancy=occupancy, start=start, goal=goal, prob_map=prob_map) | variant
        _same_result(vikpath.plan(**arguments), expected)
    blocked = tuple(int(v) for v in np.argwhere(occupancy == 1)[0][::-1])
    for kwargs, message in ((dict(start=blocked), "is on an obstacle"),
                            (dict(goal=(17, 0)), "outside the 17x15 map"),
                            (dict(prob_map=prob_map + 1.5), r"values in \[0, 1\]"),
                            (dict(w_s=float("nan")), "w_s must be"),
                            (dict(connectivity=6), "connectivity must be 4 or 8")):
        arguments = dict(occupancy=occupancy, start=start, goal=goal, prob_map=prob_map) | kwargs
        with pytest.raises(vikpath.InputError, match=message):
            vikpath.plan(**arguments)


def test_default_workspace_is_one_per_thread():
    import threading

    from vikpath.search.workspace import default_workspace

    seen = []
    thread = threading.Thread(target=lambda: seen.append(default_workspace()))
    thread.start()
    thread.join()
    assert seen[0] is not default_workspace() and default_workspace() is default_workspace()


def _serpentine(height: int, width: int) -> np.ndarray:
    """Walls across every other row, with a gap at alternating ends: the only
    path from top to bottom runs the whole width on every corridor."""
    occupancy = np.zeros((height, width), dtype=np.uint8)
    for row in range(1, height - 1, 2):
        occupancy[row, :] = 1
        occupancy[row, width - 1 if row % 4 == 1 else 0] = 0
    return occupancy


def test_plan_many_keeps_every_path_when_they_outgrow_the_first_buffer():
    """One chunk of long paths (each longer than H + W, 40 of them: past the
    kernel's first path buffer, which must then grow without losing any)."""
    occupancy = _serpentine(21, 21)
    starts = np.array([(x % 21, 0) for x in range(40)])
    goals = np.array([((3 * x) % 21, 20) for x in range(40)])
    expected = [vikpath.plan(occupancy, tuple(s), tuple(g), prob_map="geometric")
                for s, g in zip(starts, goals)]
    assert sum(len(result.path) for result in expected) > 1024
    got = vikpath.plan_many(occupancy, starts, goals, prob_map="geometric", workers=1)
    assert_results_equal(got, expected)


def test_plan_many_takes_float_points_and_names_bad_ones():
    rng = np.random.default_rng(33)
    occupancy, prob_map, start, goal = random_problem(rng, 12, 12, density=0.0)
    starts = np.array([start, (1.5, 0.0), start, (np.nan, 0.0)], dtype=float)
    goals = np.array([goal, goal, (float(goal[0]), 1e300), goal], dtype=float)
    results = vikpath.plan_many(occupancy, starts, goals, prob_map=prob_map)
    assert_results_equal([results[0]], [vikpath.plan(occupancy, start, goal, prob_map=prob_map)])
    assert results[1].error == "start must be a pair of integers (x, y), got (1.5, 0.0)"
    assert results[2].error.endswith("is outside the 12x12 map (x in 0..11, y in 0..11)")
    assert results[3].error == "start must be a pair of integers (x, y), got (nan, 0.0)"


def test_plan_many_times_each_search():
    """The kernel's clock: every search gets its own positive time, in ms,
    and none longer than the whole call."""
    import time

    maps, probs, starts, goals = _stack(np.random.default_rng(8), n=30, side=32)
    began = time.perf_counter()
    results = vikpath.plan_many(maps, starts, goals, prob_map=probs, workers=2)
    elapsed_ms = (time.perf_counter() - began) * 1e3
    latencies = [r.latency_ms for r in results if r.error is None]
    assert latencies and all(0.0 < t < elapsed_ms for t in latencies)
    assert all(r.metrics["search_latency_ms"] == r.latency_ms for r in results if r.error is None)


def test_the_compiled_clock_reads_the_monotonic_clock():
    import time

    from numba import njit

    from vikpath.search.clock import HAVE_CLOCK, monotonic_ns

    @njit
    def two_readings():
        first = monotonic_ns()
        total = 0.0
        for i in range(200_000):
            total += i ** 0.5
        return first, monotonic_ns(), total

    if not HAVE_CLOCK:
        assert two_readings()[0] == -1
        return
    before = time.monotonic_ns()
    first, second, _ = two_readings()
    after = time.monotonic_ns()
    assert before <= first <= second <= after


def test_plan_many_counts_a_search_per_worker_against_max_memory():
    """Each worker thread searches with its own workspace: two workers need
    one search's states more than one worker does, and a limit between the
    two refuses the two and plans with the one."""
    from vikpath.core.errors import InputError
    from vikpath.core.memory import OPEN_LIST_BYTES, STATE_BYTES, plan_bytes, search_states

    occupancy = np.zeros((64, 64), np.uint8)
    prob = np.zeros((64, 64))
    starts, goals = np.array([[0, 0]] * 40), np.array([[63, 63]] * 40)
    one = plan_bytes(64, 64, connectivity=4, directional=True)
    states = search_states(64, 64, connectivity=4, directional=True)
    assert one + 1024 < one + states * (STATE_BYTES + OPEN_LIST_BYTES)
    with pytest.raises(InputError, match="needs about"):
        vikpath.plan_many(occupancy, starts, goals, prob_map=prob, workers=2, max_memory=one + 1024)
    results = vikpath.plan_many(occupancy, starts, goals, prob_map=prob, workers=1, max_memory=one + 1024)
    assert all(result.found for result in results)
