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


def test_knowledge_says_which_cells_it_saw_since_it_was_last_asked():
    occupancy = np.zeros((10, 10), dtype=np.uint8)
    visible = np.zeros((10, 10), dtype=np.uint8)
    knowledge = Knowledge(occupancy, visible, "free")
    knowledge.see((5, 5), 1.5)
    assert knowledge.take_changes() == (4, 7, 4, 7) and knowledge.take_changes() is None
    knowledge.see((5, 5), 1.5)  # nothing new
    assert knowledge.take_changes() is None
    knowledge.see((9, 0), 1.0)
    knowledge.see((0, 9), 1.0)
    assert knowledge.take_changes() == (0, 10, 0, 10)
