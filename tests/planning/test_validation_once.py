"""Each input is validated once per call, at the boundary (issue 28, item 5).

Every name bound to one of the array checks in any loaded vikpath module is
replaced by a counting wrapper, so a check reached through any import counts;
one public call must then run each check at most once on its input."""

import importlib
import pkgutil
import sys
from collections import Counter

import numpy as np
import pytest

import vikpath
from vikpath.core import arrays
from vikpath.model import inference

CHECKS = {
    "validate_occupancy": arrays.validate_occupancy,
    "validate_prob_map": arrays.validate_prob_map,
    "check_visible": arrays.check_visible,
    "prob_array": arrays.prob_array,
    "_checked_maps": inference._checked_maps,
}


def _import_everything() -> None:
    """Every vikpath module loaded first: one imported lazily during a test
    would bind the wrapper of that test, and the next test would not see it."""
    for info in pkgutil.walk_packages(vikpath.__path__, "vikpath."):
        if not info.name.startswith(("vikpath.cli", "vikpath.__main__")):
            importlib.import_module(info.name)


@pytest.fixture
def counted(monkeypatch):
    _import_everything()
    counts = Counter()

    def counting(name, check):
        def wrapper(*args, **kwargs):
            counts[name] += 1
            return check(*args, **kwargs)
        return wrapper

    for module in list(sys.modules.values()):
        if not getattr(module, "__name__", "").startswith("vikpath"):
            continue
        for attribute, value in list(vars(module).items()):
            for name, check in CHECKS.items():
                if value is check:
                    monkeypatch.setattr(module, attribute, counting(name, check))
    return counts


def _map():
    occupancy = np.zeros((24, 24), dtype=np.uint8)
    occupancy[4:20, 11] = 1
    visible = np.ones_like(occupancy)
    visible[8:16, 14:20] = 0
    return occupancy, visible


@pytest.mark.parametrize("prob_map", [None, "geometric", "target"])
def test_plan_checks_the_map_once(counted, prob_map):
    occupancy, _ = _map()
    result = vikpath.plan(occupancy, (2, 2), (21, 21), prob_map=prob_map)
    assert result.found
    assert max(counted.values(), default=0) <= 1, dict(counted)


@pytest.mark.parametrize("prob_map", [None, "geometric"])
def test_planner_with_a_mask_checks_each_input_once(counted, prob_map):
    occupancy, visible = _map()
    planner = vikpath.Planner(occupancy, prob_map=prob_map, visible=visible)
    assert planner.plan((2, 2), (21, 21)).found
    assert counted["check_visible"] == 1, dict(counted)
    assert max(counted.values()) <= 1, dict(counted)


def test_plan_many_on_one_map_checks_each_input_once(counted):
    occupancy, visible = _map()
    results = vikpath.plan_many(occupancy, [(2, 2), (0, 23)], [(21, 21), (23, 0)], visible=visible, workers=1)
    assert all(result.found for result in results)
    assert counted["check_visible"] == 1, dict(counted)
    assert max(counted.values()) <= 1, dict(counted)


def test_plan_many_on_a_stack_checks_each_map_once(counted):
    occupancy, _ = _map()
    stack = np.stack([occupancy, occupancy.T.copy(), occupancy])
    results = vikpath.plan_many(stack, [(2, 2)] * 3, [(21, 21)] * 3, workers=1)
    assert all(result.found for result in results)
    # one check of the stack's maps before the model, none per map afterwards
    assert counted["validate_occupancy"] == 3 and counted["_checked_maps"] == 0, dict(counted)
    assert counted["validate_prob_map"] == 0, dict(counted)


def test_a_bad_input_is_still_refused_where_the_check_moved():
    """The checks the inner layers dropped are made by the boundary: a mask
    of 2s, a map of 2s and a NaN P are refused by every public entry."""
    occupancy, visible = _map()
    bad_mask = visible * 2
    with pytest.raises(vikpath.InputError, match="visible"):
        vikpath.Planner(occupancy, visible=bad_mask)
    with pytest.raises(vikpath.InputError, match="visible"):
        vikpath.plan_many(occupancy, [(2, 2)], [(21, 21)], visible=bad_mask)
    with pytest.raises(vikpath.InputError, match="occupancy"):
        vikpath.plan(occupancy * 2, (2, 2), (21, 21))
    with pytest.raises(vikpath.InputError, match="the visibility mask"):
        inference.predict_prob_maps(inference.load_model(None), occupancy, visible=bad_mask)
    with pytest.raises(vikpath.InputError, match="maps must hold only 0"):
        inference.predict_prob_maps(inference.load_model(None), occupancy * 2)
