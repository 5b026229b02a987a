"""Rotations, mirrors and translations of maps."""

import numpy as np
import pytest

from vikpath.core.errors import InputError
from vikpath.data.augment import Augmentation, apply, augment_all, augmentations, translation_offsets


def test_rotation_and_mirror_match_numpy():
    grid = np.arange(12).reshape(3, 4)
    assert np.array_equal(apply(grid, Augmentation(1, False, 0, 0)), np.rot90(grid))
    assert np.array_equal(apply(grid, Augmentation(2, True, 0, 0)), np.rot90(np.fliplr(grid), 2))


def test_translation_repeats_the_edge_and_keeps_the_size():
    grid = np.array([[1, 0, 0], [0, 0, 0], [0, 0, 1]])
    down = apply(grid, Augmentation(0, False, 1, 0))
    assert down.tolist() == [[1, 0, 0], [1, 0, 0], [0, 0, 0]]
    left = apply(grid, Augmentation(0, False, 0, -1))
    assert left.tolist() == [[0, 0, 0], [0, 0, 0], [0, 1, 1]]
    with pytest.raises(InputError, match="as large as the map"):
        apply(grid, Augmentation(0, False, 3, 0))


def test_paper_counts_give_distinct_copies():
    assert translation_offsets(9, 4) == [(0, 0), (-4, 0), (0, -4), (0, 4), (4, 0),
                                         (-4, -4), (-4, 4), (4, -4), (4, 4)]
    for copies, mirrors in ((36, False), (64, True), (16, True)):
        chosen = augmentations(copies, mirrors=mirrors)
        assert len(chosen) == len(set(chosen)) == copies
        assert chosen[0] == (0, False, 0, 0)
        assert all(a.mirrored is False for a in chosen) or mirrors
    rng = np.random.default_rng(0)
    grid = (rng.random((16, 16)) < 0.3).astype(np.uint8)
    copies = augment_all(grid[None], augmentations(16))
    assert len({c.tobytes() for c in copies}) == 16  # a random map has no symmetry
    assert np.array_equal(copies[0], grid)


def test_bad_augmentation_requests():
    with pytest.raises(InputError, match=">= 1"):
        augmentations(0)
    with pytest.raises(InputError, match="translation step"):
        augmentations(5, rotations=False, mirrors=False, translation_step=0)
