"""The memory a plan needs, known before anything is allocated
(:mod:`vikpath.core.memory`), and what the machine has: read at most once a
second, and not for a plan that could not come near it."""

import pytest

from vikpath.core import memory
from vikpath.core.errors import InputError
from vikpath.core.memory import check_plan_memory, parse_size, plan_bytes


def test_the_estimate_grows_with_the_states():
    four = plan_bytes(100, 100, connectivity=4, directional=True)
    assert plan_bytes(100, 100, connectivity=8, directional=True) > four > plan_bytes(
        100, 100, connectivity=4, directional=False)
    assert plan_bytes(200, 200, connectivity=4, directional=True) > 3.9 * four


def test_a_map_too_large_to_index_is_refused_before_anything_is_made():
    # 3 x 90,000,002 padded cells, 8 states each and the start's: past 2^31 - 1
    with pytest.raises(InputError, match="too large for one search"):
        check_plan_memory(1, 90_000_000, connectivity=8, directional=True, max_memory=1 << 62)
    check_plan_memory(1, 89_000_000, connectivity=8, directional=True, max_memory=1 << 62)  # just fits


@pytest.mark.parametrize("text, size", [("8G", 8 << 30), ("512mb", 512 << 20), ("1.5GiB", 3 << 29), ("1000", 1000)])
def test_sizes_parse(text, size):
    assert parse_size(text) == size


@pytest.mark.parametrize("text", ["", "G", "-1G", "0", "1e9", "8 GB of it", "nan"])
def test_bad_sizes_are_refused(text):
    with pytest.raises(InputError, match="--max-memory"):
        parse_size(text)


def test_the_available_memory_is_read_at_most_once_a_second_and_not_for_small_plans(monkeypatch):
    reads = []
    monkeypatch.setattr(memory, "_read_available", lambda: reads.append(1) or (1 << 40))
    monkeypatch.setattr(memory, "_last_reading", None)
    now = [1000.0]
    monkeypatch.setattr(memory.time, "monotonic", lambda: now[0])
    for _ in range(50):  # a 64x64 plan: far below UNCHECKED_BYTES
        check_plan_memory(64, 64, connectivity=4, directional=True)
    assert reads == []
    for _ in range(50):  # a 4096x4096 one, many times within the second
        check_plan_memory(4096, 4096, connectivity=4, directional=True)
    assert len(reads) == 1
    now[0] += memory.AVAILABLE_TTL + 0.01
    check_plan_memory(4096, 4096, connectivity=4, directional=True)
    assert len(reads) == 2


def test_a_plan_above_what_is_available_is_refused_with_the_estimate(monkeypatch):
    monkeypatch.setattr(memory, "_read_available", lambda: 100 << 20)
    monkeypatch.setattr(memory, "_last_reading", None)
    with pytest.raises(InputError, match=r"needs about 1\.2 GiB .*100\.0 MiB is available"):
        check_plan_memory(4096, 4096, connectivity=4, directional=True)


def test_a_live_learned_planner_counts_what_it_keeps():
    """Planner(live=True) with the learned P keeps its parts: the estimate
    counts them (more with a mask), and only for the learned P; a live
    planner that would not fit is refused where a plain one is not."""
    import numpy as np

    import vikpath
    from vikpath.core.errors import InputError

    args = dict(connectivity=8, directional=True, cost="model")
    plain, live = memory.plan_bytes(500, 400, **args), memory.plan_bytes(500, 400, live=True, **args)
    masked = memory.plan_bytes(500, 400, live=True, masked=True, **args)
    assert plain < live < masked
    geometric = dict(args, cost="geometric")
    assert memory.plan_bytes(500, 400, live=True, **geometric) == memory.plan_bytes(500, 400, **geometric)
    from vikpath.planning.planner import check_planner_options

    side = 1500  # above the size that is never checked
    big = memory.plan_bytes(side, side, **args), memory.plan_bytes(side, side, live=True, **args)
    between = sum(big) // 2
    with pytest.raises(InputError, match="needs about"):  # refused before anything is made
        vikpath.Planner(np.zeros((side, side), dtype=np.uint8), connectivity=8, live=True, max_memory=between)
    check_planner_options((side, side), connectivity=8, max_memory=between)
    check_planner_options((side, side), prob_map="geometric", connectivity=8, live=True, max_memory=between)


def test_a_clearance_below_the_models_reach_counts_its_finer_map():
    """A learned P with a clearance of 1 cell is inferred on a map of 25
    times the cells: the estimate counts that (and more for a live planner,
    or with a mask), and the Planner is refused before it makes anything."""
    import numpy as np

    import vikpath
    from vikpath.core.errors import InputError
    from vikpath.model.prob_maps import resampled_cells

    assert resampled_cells((300, 300), 1.0) == 1500 * 1500
    assert resampled_cells((300, 300), 10.0) == 150 * 150
    assert resampled_cells((300, 300), 10.0, "obstacle") == 160 * 160  # inside a ring of 10 cells, resampled
    args = dict(connectivity=4, directional=True, cost="model")
    plain = memory.plan_bytes(300, 300, **args)
    fine = memory.plan_bytes(300, 300, resampled_cells=1500 * 1500, **args)
    assert fine > 25 * 300 * 300 * memory.RESAMPLED_MODEL_CELL_BYTES > plain
    assert memory.plan_bytes(300, 300, resampled_cells=1500 * 1500, live=True, **args) > fine
    assert memory.plan_bytes(300, 300, resampled_cells=1500 * 1500, masked=True, **args) > fine
    with pytest.raises(InputError, match="needs about"):
        vikpath.Planner(np.zeros((300, 300), dtype=np.uint8), clearance=1.0, max_memory=(plain + fine) // 2)
