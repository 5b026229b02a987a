"""Group masking (paper Section 3.2.1, after SiT's group-wise masking).

Each map gets a mask M (1 = visible, 0 = masked, eq. mask) covering a
fraction drawn uniformly from ``ratio`` of its cells, made of axis-aligned
rectangles with sides drawn from ``group`` (spatially connected groups).
The rectangles are added one by one until the target count is reached; the
last one is taken only in part (a row-major prefix of it, still connected),
so the masked fraction is exactly the drawn one, up to rounding. The masked
input is Î = I ⊙ M (eq. masked_input): masked cells read as free.
"""

from __future__ import annotations

import numpy as np


def group_mask(height: int, width: int, rng: np.random.Generator, *, ratio=(0.15, 0.20),
               group=(4, 16)) -> np.ndarray:
    """One mask (H, W) uint8, 1 = visible, 0 = masked."""
    low, high = ratio
    target = int(round(rng.uniform(low, high) * height * width))
    masked = np.zeros((height, width), dtype=bool)
    count = 0
    side_low = max(1, min(group[0], height, width))
    while count < target:
        h = int(rng.integers(side_low, max(side_low, min(group[1], height)) + 1))
        w = int(rng.integers(side_low, max(side_low, min(group[1], width)) + 1))
        y = int(rng.integers(0, height - h + 1))
        x = int(rng.integers(0, width - w + 1))
        block = masked[y:y + h, x:x + w]
        fresh = np.flatnonzero(~block.ravel())
        if fresh.size == 0:
            continue
        take = fresh[: target - count]
        flat = block.reshape(-1).copy()
        flat[take] = True
        masked[y:y + h, x:x + w] = flat.reshape(h, w)
        count += take.size
    return (~masked).astype(np.uint8)


def group_masks(count: int, height: int, width: int, rng: np.random.Generator, **kwargs) -> np.ndarray:
    """``count`` independent masks, (count, H, W) uint8."""
    return np.stack([group_mask(height, width, rng, **kwargs) for _ in range(count)]) if count else \
        np.ones((0, height, width), dtype=np.uint8)
