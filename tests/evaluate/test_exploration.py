"""Drives of eval --sensor (vikpath/evaluate/exploration.py): VikPath
follows the map it learns with Planner.update, and every drive is the one a
planner prepared afresh at each replan drives (issue 30)."""

import math

import numpy as np
import pytest

from vikpath.baselines.planners import Follower, make_planner
from vikpath.evaluate.exploration import Knowledge, drive
from vikpath.evaluate.learned_p import model_prob_maps


class _Afresh(Follower):
    """The drive as it was: the planner prepared again at every replan."""


def _knowledge(occupancy, visible, learned):
    def told(mask):
        return model_prob_maps(None, occupancy[None], visible=mask[None])[0][0]

    def blind(observed):
        return model_prob_maps(None, observed[None])[0][0]

    return Knowledge(occupancy, visible, "free", told if learned else None, blind if learned else None)


@pytest.mark.parametrize("name", ["vikpath-geometric", "vikpath-target", "vikpath", "vikpath-blind",
                                  "vikpath-no-proximity"])
def test_a_drive_that_follows_with_update_is_the_drive_prepared_afresh(name):
    rng = np.random.default_rng(39)
    replanned = 0
    for _ in range(6 if name in ("vikpath", "vikpath-blind") else 20):
        occupancy = (rng.random((24, 24)) < 0.25).astype(np.uint8)
        occupancy[0, 0] = occupancy[23, 23] = 0
        visible = (rng.random((24, 24)) < 0.6).astype(np.uint8)
        visible[0, 0] = visible[23, 23] = 1
        planner = make_planner(name)
        learned = planner.needs_learned_p
        followed = drive(planner, _knowledge(occupancy, visible, learned), (0, 0), (23, 23), 2.5)
        planner.follow = lambda context, planner=planner: _Afresh(planner, context)
        afresh = drive(planner, _knowledge(occupancy, visible, learned), (0, 0), (23, 23), 2.5)
        assert (followed.reached, followed.length, followed.replans, followed.cells) == \
               (afresh.reached, afresh.length, afresh.replans, afresh.cells)
        assert math.isnan(followed.replan_ms) == (followed.replans == 0)
        replanned += followed.replans
    assert replanned > 0  # the drives did replan: the update path ran


def test_knowledge_says_where_it_saw_cells_since_it_was_last_asked():
    """take_changes holds every cell newly observed since the last call (the
    sensor's squares: Planner.update finds the changed cells inside)."""
    rng = np.random.default_rng(39)
    occupancy = (rng.random((20, 30)) < 0.3).astype(np.uint8)
    knowledge = Knowledge(occupancy, np.zeros((20, 30), dtype=np.uint8), "free")
    assert knowledge.take_changes() is None
    for _ in range(200):
        before = knowledge.visible.copy()
        for _ in range(int(rng.integers(1, 4))):
            knowledge.see((int(rng.integers(0, 30)), int(rng.integers(0, 20))), float(rng.uniform(1.0, 4.0)))
        y0, y1, x0, x1 = knowledge.take_changes()
        new = knowledge.visible != before
        outside = new.copy()
        outside[y0:y1, x0:x1] = False
        assert not outside.any() and (knowledge.visible >= before).all()
        assert knowledge.take_changes() is None
    knowledge.see((5, 5), 1.5)
    assert knowledge.take_changes() == (4, 7, 4, 7)
    assert knowledge.visible[4:7, 4:7].all()
