"""The chunk engine (vikpath/planning/chunks.py): its point checks, the
chunking of queries over threads, and a chunk's answers against the
one-query planner they must equal."""

import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vikpath
from vikpath.core.errors import InputError
from vikpath.planning import chunks
from vikpath.planning.chunks import check_points, integer_points, run_chunks


def test_check_points_takes_n_by_2_and_names_the_argument():
    assert check_points("starts", [(1, 2), (3, 4)], None).shape == (2, 2)
    assert check_points("goals", np.zeros((3, 2)), 3).shape == (3, 2)
    with pytest.raises(InputError, match=r"starts must be an \(N, 2\) array of \(x, y\), got shape \(3,\)"):
        check_points("starts", [1, 2, 3], None)
    with pytest.raises(InputError, match=r"goals must be an \(2, 2\) array .* got shape \(3, 2\)"):
        check_points("goals", np.zeros((3, 2)), 2)


def test_integer_points_marks_what_is_not_a_whole_number_off_the_map():
    floats = np.array([[1.0, 2.0], [1.5, 2.0], [np.nan, 0.0], [np.inf, 1.0], [2.0**63, 1.0]])
    np.testing.assert_array_equal(integer_points(floats),
                                  [[1, 2], [-1, 2], [-1, 0], [-1, 1], [-1, 1]])
    np.testing.assert_array_equal(integer_points(np.array([[3, 4]], dtype=np.uint8)), [[3, 4]])
    assert integer_points(np.array([[True, False]])).tolist() == [[-1, -1]]
    assert integer_points(np.array([["a", "b"]])).tolist() == [[-1, -1]]


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 400), workers=st.integers(1, 3), cells=st.sampled_from([16, 4096, 10**6]))
def test_run_chunks_covers_every_query_once_in_order(n, workers, cells):
    seen_threads = set()

    def run(bounds):
        seen_threads.add(threading.get_ident())
        first, stop = bounds
        return list(range(first, stop))

    flat = [i for chunk in run_chunks(run, n, workers, cells) for i in chunk]
    assert flat == list(range(n))
    if workers == 1:
        assert seen_threads <= {threading.get_ident()}


def test_run_chunks_raises_a_chunks_error_in_its_place():
    def run(bounds):
        if bounds[0] > 0:
            raise RuntimeError(f"chunk at {bounds[0]}")
        return [bounds]

    results = run_chunks(run, 1000, 2, 16)
    assert next(results) == [(0, 1000 // len(list(_chunk_bounds(1000, 2, 16))))]
    with pytest.raises(RuntimeError, match="chunk at"):
        list(results)


def _chunk_bounds(n, workers, cells):
    collected = []
    list(run_chunks(lambda bounds: collected.append(bounds) or [], n, workers, cells))
    return sorted(collected)


def test_chunks_are_contiguous_and_many_enough_for_the_threads():
    bounds = _chunk_bounds(1000, 2, 64 * 64)
    assert bounds[0][0] == 0 and bounds[-1][1] == 1000
    assert all(a[1] == b[0] for a, b in zip(bounds, bounds[1:]))
    assert len(bounds) >= 2  # both threads get work
    # on one thread too, chunks stay small enough that results stream
    assert max(stop - first for first, stop in _chunk_bounds(1000, 1, 64 * 64)) <= chunks.MAX_CHUNK_QUERIES
    assert _chunk_bounds(10, 1, 64 * 64) == [(0, 10)]


def test_a_chunk_answers_as_plan_does_and_bad_queries_get_their_error():
    """A stack through the compiled chunk kernel, with a start on an
    obstacle and a goal off the map among good queries: the good ones equal
    vikpath.plan (path, cost, expanded, metrics), the bad ones carry the
    message vikpath.plan raises for them."""
    rng = np.random.default_rng(39)
    maps = (rng.random((12, 20, 20)) < 0.2).astype(np.uint8)
    starts = np.array([[0, 0]] * 12)
    goals = np.array([[19, 19]] * 12)
    maps[:, 0, 0] = maps[:, 19, 19] = 0
    maps[3, 0, 0] = 1            # start on an obstacle
    goals[7] = (20, 5)           # goal off the map
    results = vikpath.plan_many(maps, starts, goals, prob_map="geometric", workers=2)
    for i, result in enumerate(results):
        if i in (3, 7):
            with pytest.raises(InputError) as refused:
                vikpath.plan(maps[i], tuple(starts[i]), tuple(goals[i]), prob_map="geometric")
            assert result.error == str(refused.value) and not result.found
            continue
        one = vikpath.plan(maps[i], tuple(starts[i]), tuple(goals[i]), prob_map="geometric")
        assert result.error is None and result.found == one.found
        if one.found:
            np.testing.assert_array_equal(result.path, one.path)
            assert result.cost == one.cost and result.expanded == one.expanded
            timing = {"search_latency_ms"}
            assert {k: v for k, v in result.metrics.items() if k not in timing} == \
                   {k: v for k, v in one.metrics.items() if k not in timing}


def test_the_thread_pool_is_kept_between_calls():
    assert chunks._thread_pool(2) is chunks._thread_pool(2)
