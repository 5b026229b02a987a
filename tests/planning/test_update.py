"""Planner.update (vikpath/planning/planner.py): after any sequence of
changes the planner answers exactly as a Planner made from scratch on the
changed map: the same P to the last bit, the same search arrays, the same
paths, costs, metrics and settings (issue 30)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import vikpath
from vikpath.core.errors import InputError

TIMINGS = ("search_latency_ms", "prob_map_ms")


def _same_answers(updated, fresh, queries):
    np.testing.assert_array_equal(updated.occupancy, fresh.occupancy)
    np.testing.assert_array_equal(updated.prob_map, fresh.prob_map)  # bit for bit
    assert (updated.inferred is None) == (fresh.inferred is None)
    if fresh.inferred is not None:
        np.testing.assert_array_equal(updated.inferred, fresh.inferred)
    assert updated.settings == fresh.settings
    for start, goal in queries:
        mine, theirs = (_answer(planner, start, goal) for planner in (updated, fresh))
        assert mine == theirs, (start, goal)


def _answer(planner, start, goal):
    try:
        result = planner.plan(start, goal)
    except InputError as error:
        return ("refused", str(error))
    metrics = {k: v for k, v in result.metrics.items() if k not in TIMINGS}
    path = None if result.path is None else result.path.tolist()
    return result.found, path, result.cost, result.expanded, metrics, result.settings


@st.composite
def scenarios(draw):
    height, width = draw(st.integers(4, 18)), draw(st.integers(4, 18))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    density = draw(st.sampled_from([0.0, 0.15, 0.35]))
    occupancy = (rng.random((height, width)) < density).astype(np.uint8)
    source = draw(st.sampled_from(["geometric", "target", "array", "learned"]))
    options = {"connectivity": draw(st.sampled_from([4, 8])), "border": draw(st.sampled_from(["free", "obstacle"])),
               "w_s": draw(st.sampled_from([0.0, 0.2]))}
    if draw(st.booleans()):
        options["robot_radius"] = draw(st.sampled_from([0.5, 1.0, 1.5, 2.3]))
    if draw(st.booleans()) and source != "array":
        options["clearance"] = min(draw(st.sampled_from([1.0, 2.5, 4.0, 9.0])), float(max(height, width)))
    visible = None
    if draw(st.booleans()):
        visible = (rng.random((height, width)) < 0.8).astype(np.uint8)
    prob = rng.random((height, width)) if source == "array" else None
    updates = []
    for _ in range(draw(st.integers(1, 4))):
        rows, cols = draw(st.integers(1, height)), draw(st.integers(1, width))
        y, x = draw(st.integers(0, height - rows)), draw(st.integers(0, width - cols))
        patch = (rng.random((rows, cols)) < draw(st.sampled_from([0.0, 0.5, 1.0]))).astype(np.uint8)
        seen = None
        if draw(st.booleans()):
            seen = (rng.random((rows, cols)) < 0.7).astype(np.uint8)
        patch_p = rng.random((rows, cols)) if source == "array" else None
        updates.append((patch, (x, y), seen, patch_p))
    queries = [((int(rng.integers(width)), int(rng.integers(height))),
                (int(rng.integers(width)), int(rng.integers(height)))) for _ in range(3)]
    return occupancy, source, options, visible, prob, updates, queries


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_an_updated_planner_answers_as_a_fresh_one(scenario):
    occupancy, source, options, visible, prob, updates, queries = scenario
    p_source = {"geometric": "geometric", "target": "target", "array": prob, "learned": None}[source]
    truth, mask = occupancy.copy(), None if visible is None else visible.copy()
    planner = vikpath.Planner(occupancy, prob_map=p_source, visible=visible, **options)
    for patch, (x, y), seen, patch_p in updates:
        planner.update(patch, at=(x, y), visible=seen, prob_map=patch_p)
        rows, cols = patch.shape
        truth[y:y + rows, x:x + cols] = patch
        if seen is not None:
            if mask is None:
                mask = np.ones_like(truth)
            mask[y:y + rows, x:x + cols] = seen
        if patch_p is not None:
            prob[y:y + rows, x:x + cols] = patch_p
        fresh = vikpath.Planner(truth, prob_map=prob if source == "array" else p_source, visible=mask, **options)
        _same_answers(planner, fresh, queries)
    # the caller's arrays are never written to
    np.testing.assert_array_equal(occupancy, scenario[0])


def test_metrics_after_an_update_use_the_changed_map():
    """The column distances the metrics start from are made on the first
    query with metrics; an update afterwards refreshes their columns."""
    occupancy = np.zeros((9, 12), dtype=np.uint8)
    planner = vikpath.Planner(occupancy, prob_map="geometric")
    before = planner.plan((0, 4), (11, 4))
    wall = np.ones((9, 1), dtype=np.uint8)
    wall[8] = 0
    planner.update(wall, at=(6, 0))
    after = planner.plan((0, 4), (11, 4))
    fresh = vikpath.Planner(np.hstack([occupancy[:, :6], wall, occupancy[:, 7:]]), prob_map="geometric")
    assert _answer(planner, (0, 4), (11, 4)) == _answer(fresh, (0, 4), (11, 4))
    assert after.length > before.length and after.metrics["min_clearance"] < before.metrics["min_clearance"]


def test_bad_updates_are_refused_in_one_line():
    planner = vikpath.Planner(np.zeros((5, 6), dtype=np.uint8), prob_map="geometric")
    for patch, at, words in ((np.ones((2, 2)), (5, 0), "does not fit the 6x5 map"),
                             (np.full((1, 1), 2), (0, 0), "occupancy must hold only 0"),
                             (np.ones((1, 1)), (0.5, 0), "at must be a pair of integers"),
                             (np.ones((1, 1)), (-1, 0), "does not fit")):
        with pytest.raises(InputError, match=words):
            planner.update(patch, at=at)
    with pytest.raises(InputError, match="visible has shape"):
        planner.update(np.ones((1, 1)), at=(0, 0), visible=np.ones((2, 2)))
    with pytest.raises(InputError, match="prob_map patches are for a planner made with a P array"):
        planner.update(np.ones((1, 1)), at=(0, 0), prob_map=np.ones((1, 1)))
    arrayed = vikpath.Planner(np.zeros((5, 6), dtype=np.uint8), prob_map=np.zeros((5, 6)))
    with pytest.raises(InputError, match="give the patch's P"):
        arrayed.update(np.ones((1, 1)), at=(0, 0))
    assert planner.update(np.zeros((2, 2), dtype=np.uint8), at=(1, 1)) is None  # nothing changed


def test_ten_thousand_random_updates_leave_no_difference():
    """Seeded random walks of updates on maps of every P source: after each
    of 10,000 updates the P, the map the search sees and one query's answer
    equal a fresh Planner's (the issue's exactness figure)."""
    rng = np.random.default_rng(39)
    done = 0
    walks = [("geometric", {}), ("geometric", {"robot_radius": 1.5, "border": "obstacle"}),
             ("target", {"connectivity": 8}), ("target", {"clearance": 3.0, "robot_radius": 1.0}),
             ("geometric", {"clearance": 2.5, "visible": True}), ("array", {"w_s": 0.0}),
             ("array", {"visible": True, "robot_radius": 1.0}),
             ("learned", {}), ("learned", {"visible": True}), ("learned", {"clearance": 8.0}),
             ("learned", {"clearance": 2.0, "visible": True, "border": "obstacle"})]
    while done < 10_000:
        for source, options in walks:
            options = dict(options)
            height, width = (int(v) for v in rng.integers(6, 20, size=2))
            truth = (rng.random((height, width)) < 0.25).astype(np.uint8)
            mask = (rng.random((height, width)) < 0.8).astype(np.uint8) if options.pop("visible", False) else None
            prob = rng.random((height, width)) if source == "array" else None
            p_source = {"geometric": "geometric", "target": "target", "array": prob, "learned": None}[source]
            planner = vikpath.Planner(truth, prob_map=p_source, visible=mask, **options)
            steps = 40 if source == "learned" else 400
            for _ in range(steps):
                rows, cols = int(rng.integers(1, 5)), int(rng.integers(1, 5))
                y, x = int(rng.integers(0, height - rows + 1)), int(rng.integers(0, width - cols + 1))
                patch = (rng.random((rows, cols)) < 0.4).astype(np.uint8)
                seen = (rng.random((rows, cols)) < 0.7).astype(np.uint8) if mask is not None else None
                patch_p = rng.random((rows, cols)) if source == "array" else None
                planner.update(patch, at=(x, y), visible=seen, prob_map=patch_p)
                truth[y:y + rows, x:x + cols] = patch
                if seen is not None:
                    mask[y:y + rows, x:x + cols] = seen
                if patch_p is not None:
                    prob[y:y + rows, x:x + cols] = patch_p
                fresh = vikpath.Planner(truth, prob_map=prob if source == "array" else p_source, visible=mask,
                                        **options)
                assert np.array_equal(planner.prob_map, fresh.prob_map), (source, options, done)
                assert np.array_equal(planner.occupancy, fresh.occupancy), (source, options, done)
                start = (int(rng.integers(width)), int(rng.integers(height)))
                goal = (int(rng.integers(width)), int(rng.integers(height)))
                assert _answer(planner, start, goal) == _answer(fresh, start, goal), (source, options, done)
                done += 1


@pytest.mark.parametrize("border", ["free", "obstacle"])
@pytest.mark.parametrize("masked", [False, True])
@pytest.mark.parametrize("clearance", [None, 3.0, 12.0])
def test_the_learned_p_of_a_map_larger_than_the_window_is_refreshed_in_part(border, masked, clearance):
    """On a map of several windows the learned P is refreshed where the
    change reaches (its windows re-scored, the blend and bounds redone
    there) and equals a new Planner's to the bit after every update."""
    rng = np.random.default_rng(7)
    height, width = 90, 150
    truth = (rng.random((height, width)) < 0.2).astype(np.uint8)
    mask = (rng.random((height, width)) < 0.8).astype(np.uint8) if masked else None
    options = {"border": border, "robot_radius": 1.5, "clearance": clearance}
    planner = vikpath.Planner(truth, visible=mask, **options)
    refreshed_in_part = 0
    for step in range(8):
        rows, cols = int(rng.integers(1, 15)), int(rng.integers(1, 15))
        y, x = int(rng.integers(0, height - rows + 1)), int(rng.integers(0, width - cols + 1))
        patch = (rng.random((rows, cols)) < 0.5).astype(np.uint8)
        seen = (rng.random((rows, cols)) < 0.7).astype(np.uint8) if masked else None
        before = planner.prob_map.copy()
        planner.update(patch, at=(x, y), visible=seen)
        truth[y:y + rows, x:x + cols] = patch
        if masked:
            mask[y:y + rows, x:x + cols] = seen
        fresh = vikpath.Planner(truth, visible=mask, **options)
        _same_answers(planner, fresh, [((0, 0), (width - 1, height - 1)), ((5, 80), (140, 3))])
        if step and (planner.prob_map != before).any() and (planner.prob_map == before).sum() > truth.size // 2:
            refreshed_in_part += 1
    # some updates changed P only in part (the map's score range held); with a
    # clearance of 12 cells the resampled map is one window, re-scored whole
    assert refreshed_in_part > 0 or clearance == 12.0


@pytest.mark.parametrize("source, clearance", [("geometric", None), ("target", None), ("array", None),
                                               ("learned", None), ("learned", 2.0), ("learned", 9.0)])
def test_a_partly_observed_map_is_refreshed_in_part_not_made_again(monkeypatch, source, clearance):
    """Every P source follows a change of a partly observed map in part (a P
    array's inferred obstacles too; a learned P with a clearance on its
    resampled map), never through a whole new Planner."""
    rng = np.random.default_rng(3)
    truth = (rng.random((30, 40)) < 0.2).astype(np.uint8)
    mask = (rng.random((30, 40)) < 0.7).astype(np.uint8)
    prob = rng.random((30, 40))
    p_source = {"geometric": "geometric", "target": "target", "array": prob, "learned": None}[source]
    planner = vikpath.Planner(truth, prob_map=p_source, visible=mask, robot_radius=1.0, clearance=clearance)
    monkeypatch.setattr(vikpath.Planner, "_rebuild", lambda self: pytest.fail("made again whole"))
    for _ in range(20):
        y, x = int(rng.integers(0, 27)), int(rng.integers(0, 37))
        patch, seen = (rng.random((3, 3)) < 0.5).astype(np.uint8), (rng.random((3, 3)) < 0.6).astype(np.uint8)
        seen[0, 0] = 0  # the map stays partly observed
        patch_p = rng.random((3, 3)) if source == "array" else None
        planner.update(patch, at=(x, y), visible=seen, prob_map=patch_p)
        truth[y:y + 3, x:x + 3], mask[y:y + 3, x:x + 3] = patch, seen
        if patch_p is not None:
            prob[y:y + 3, x:x + 3] = patch_p
    monkeypatch.undo()
    fresh = vikpath.Planner(truth, prob_map=prob if source == "array" else p_source, visible=mask, robot_radius=1.0,
                            clearance=clearance)
    _same_answers(planner, fresh, [((0, 0), (39, 29)), ((5, 20), (30, 3))])


@pytest.mark.parametrize("clearance", [None, 4.0])
def test_a_live_planner_keeps_the_learned_parts_from_the_start(monkeypatch, clearance):
    """Planner(live=True): the same P as a plain Planner, and its first
    update re-scores only the touched windows (no whole P made again)."""
    from vikpath.planning import planner as planner_module

    rng = np.random.default_rng(11)
    truth = (rng.random((80, 200)) < 0.2).astype(np.uint8)
    live = vikpath.Planner(truth, live=True, clearance=clearance)
    plain = vikpath.Planner(truth, clearance=clearance)
    np.testing.assert_array_equal(live.prob_map, plain.prob_map)
    assert live.settings == plain.settings
    monkeypatch.setattr(planner_module, "learned_field", lambda *a, **k: pytest.fail("P made again whole"))
    patch = np.ones((3, 3), dtype=np.uint8)
    live.update(patch, at=(100, 40))
    monkeypatch.undo()
    truth[40:43, 100:103] = 1
    _same_answers(live, vikpath.Planner(truth, clearance=clearance), [((0, 0), (199, 79))])


def test_where_windows_depend_on_their_batch_updates_rescore_whole_groups(monkeypatch):
    """On a BLAS whose products round by their batch the numpy engine's
    windows are not re-scored alone (ProbabilityModel.batch_independent
    False): the updates re-score their fixed groups and stay exact. The
    bundled model on this machine's BLAS is independent."""
    from vikpath.model import inference

    assert inference.load_model(None).batch_independent()
    monkeypatch.setattr(inference.ProbabilityModel, "batch_independent", lambda self: False)
    rng = np.random.default_rng(2)
    truth = (rng.random((70, 200)) < 0.2).astype(np.uint8)
    planner = vikpath.Planner(truth, live=True)
    for _ in range(4):
        y, x = int(rng.integers(0, 65)), int(rng.integers(0, 195))
        patch = (rng.random((5, 5)) < 0.5).astype(np.uint8)
        planner.update(patch, at=(x, y))
        truth[y:y + 5, x:x + 5] = patch
    _same_answers(planner, vikpath.Planner(truth), [((0, 0), (199, 69))])


@settings(max_examples=60, deadline=None)
@given(data=st.data(), source=st.sampled_from(["geometric", "target", "array", "learned"]), masked=st.booleans())
def test_changing_single_cells_is_changing_the_map_there(data, source, masked):
    """update_cells: a fresh Planner on the map with those cells changed (a
    cell given twice takes its last values) answers the same."""
    seed = data.draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    height, width = (int(v) for v in rng.integers(4, 16, size=2))
    truth = (rng.random((height, width)) < 0.25).astype(np.uint8)
    mask = (rng.random((height, width)) < 0.8).astype(np.uint8) if masked else None
    prob = rng.random((height, width))
    p_source = {"geometric": "geometric", "target": "target", "array": prob, "learned": None}[source]
    planner = vikpath.Planner(truth, prob_map=p_source, visible=mask, robot_radius=1.0)
    for _ in range(data.draw(st.integers(1, 3))):
        n = data.draw(st.integers(1, 12))
        cells = np.stack([rng.integers(0, width, n), rng.integers(0, height, n)], axis=1)
        values = rng.integers(0, 2, n)
        seen = rng.integers(0, 2, n) if masked and data.draw(st.booleans()) else None
        p_values = rng.random(n) if source == "array" else None
        planner.update_cells(cells, values, visible=seen, prob_map=p_values)
        for i in range(n):  # in order: the last of a cell counts
            x, y = cells[i]
            truth[y, x] = values[i]
            if seen is not None:
                mask[y, x] = seen[i]
            if p_values is not None:
                prob[y, x] = p_values[i]
    fresh = vikpath.Planner(truth, prob_map=prob if source == "array" else p_source, visible=mask, robot_radius=1.0)
    _same_answers(planner, fresh, [((0, 0), (width - 1, height - 1)), ((width // 2, 0), (0, height - 1))])


def test_bad_cell_updates_are_refused_in_one_line():
    planner = vikpath.Planner(np.zeros((5, 6), dtype=np.uint8), prob_map="geometric")
    for cells, values, message in [
            ([[1, 1, 1]], [1], r"cells must be a non-empty \(N, 2\) array of integer"),
            ([], [], r"cells must be a non-empty"),
            ([[1.5, 1]], [1], r"cells must be .* integer"),
            ([[6, 0]], [1], r"cells\[0\] \(6, 0\) is off the 6x5 map"),
            ([[0, 0], [1, -1]], [1, 1], r"cells\[1\] \(1, -1\) is off"),
            ([[0, 0]], [1, 0], r"values must be 1 values of 0 or 1"),
            ([[0, 0]], [2], r"values must hold only 0 and 1"),
            ([[0, 0]], [0.5], r"values must be 1 values of 0 or 1")]:
        with pytest.raises(InputError, match=message):
            planner.update_cells(cells, values)
    with pytest.raises(InputError, match=r"prob_map must be finite numbers in \[0, 1\]"):
        vikpath.Planner(np.zeros((5, 6), dtype=np.uint8), prob_map=np.zeros((5, 6))).update_cells(
            [[0, 0]], [0], prob_map=[1.5])


def test_a_refused_or_failed_update_leaves_the_map_as_it_was(monkeypatch):
    """An update whose rebuild would not fit in max_memory (a live planner
    whose map becomes partly observed keeps more), or whose refresh fails,
    raises and leaves the planner answering as before; the next update works."""
    from vikpath.core import memory

    side = 1100  # above the size whose memory is never checked
    rng = np.random.default_rng(8)
    truth = (rng.random((side, side)) < 0.05).astype(np.uint8)
    args = dict(connectivity=4, directional=True, cost="geometric")
    limit = memory.plan_bytes(side, side, **args) + 1  # a geometric planner fits
    planner = vikpath.Planner(truth, prob_map="geometric", max_memory=limit)
    queries = [((0, 0), (side - 1, side - 1))]
    truth[0, 0] = truth[-1, -1] = 0
    planner.update(truth[:1, :1], at=(0, 0))
    planner.update(truth[-1:, -1:], at=(side - 1, side - 1))
    monkeypatch.setattr(memory, "plan_bytes", lambda *a, **k: limit + 1)  # any new planner: too big
    with pytest.raises(InputError, match="needs about"):
        planner.update(np.ones((2, 2), dtype=np.uint8), at=(5, 5), visible=np.zeros((2, 2), dtype=np.uint8))
    monkeypatch.undo()
    assert planner.visible is None
    _same_answers(planner, vikpath.Planner(truth, prob_map="geometric"), queries)
    calls = []

    def failing(self, *args):
        calls.append(1)
        raise RuntimeError("a refresh cut short")

    monkeypatch.setattr(vikpath.Planner, "_refresh_search", failing)
    with pytest.raises(RuntimeError, match="cut short"):
        planner.update(np.ones((3, 3), dtype=np.uint8), at=(500, 500))
    monkeypatch.undo()
    assert calls == [1]
    _same_answers(planner, vikpath.Planner(truth, prob_map="geometric"), queries)
    planner.update(np.ones((3, 3), dtype=np.uint8), at=(500, 500))
    truth[500:503, 500:503] = 1
    _same_answers(planner, vikpath.Planner(truth, prob_map="geometric"), queries)


def test_update_cells_needs_values():
    with pytest.raises(InputError, match="values must be 1 values of 0 or 1"):
        vikpath.Planner(np.zeros((3, 3), dtype=np.uint8), prob_map="geometric").update_cells([[0, 0]], None)
