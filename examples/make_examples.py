"""Regenerate the example maps in this folder from vikpath's synthetic generator.

    python examples/make_examples.py

Each map is a PNG with free cells white and obstacles black (the default
reading of ``vikpath plan``); the seed is fixed, so the output is the same
every time.
"""

from pathlib import Path

import numpy as np
from PIL import Image

from vikpath.data.synthetic import synthetic_map

HERE = Path(__file__).resolve().parent
EXAMPLES = {  # name: (kind, height, width, seed)
    "forest_64": ("forest", 64, 64, 39),
    "bugtraps_64": ("bugtraps", 64, 64, 40),
    "gaps_64": ("gaps", 64, 64, 41),
    "maze_64": ("maze", 64, 64, 42),
    "forest_160x96": ("forest", 96, 160, 43),  # width x height
}


def main() -> None:
    for name, (kind, height, width, seed) in EXAMPLES.items():
        occupancy = synthetic_map(kind, height, width, rng=np.random.default_rng(seed))
        Image.fromarray(np.where(occupancy == 1, 0, 255).astype(np.uint8)).save(HERE / f"{name}.png")
        print(f"{name}.png  {kind} {width}x{height}  obstacles {occupancy.mean():.0%}")


if __name__ == "__main__":
    main()
