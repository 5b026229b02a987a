"""Regenerate the example maps in this folder from vikpath's synthetic generator.

    python examples/make_examples.py

Each map is a PNG with free cells white and obstacles black (the default
reading of ``vikpath plan``); the seed is fixed, so the output is the same
every time. ``ros_room.yaml`` + ``ros_room.pgm`` is a ROS occupancy map (the
map_server/Nav2 format) of a 10 m x 6 m room at 5 cm a cell: walls and
furniture occupied, a band of unknown space where the sensor never reached,
and an origin off the image corner, as a SLAM map has them.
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


#: The ROS example: its size in cells, resolution (m) and origin (m, the
#: lower-left corner of the image in the map frame).
ROS_SHAPE, ROS_RESOLUTION, ROS_ORIGIN = (120, 200), 0.05, (-1.5, -0.75)
ROS_YAML = """image: ros_room.pgm
mode: trinary
resolution: {resolution}
origin: [{x}, {y}, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
"""


def ros_room() -> np.ndarray:
    """The room as map_server pixels: 254 free, 0 occupied, 205 unknown."""
    height, width = ROS_SHAPE
    occupancy = synthetic_map("forest", height - 8, width - 8, rng=np.random.default_rng(44))
    pixels = np.full(ROS_SHAPE, 205, dtype=np.uint8)         # unknown beyond the walls
    pixels[2:-2, 2:-2] = 0                                   # the walls, 10 cm thick
    pixels[4:-4, 4:-4] = np.where(occupancy == 1, 0, 254)    # furniture inside
    pixels[4:40, 150:196] = 205                              # a corner the robot never saw
    rows, cols = np.ogrid[:height, :width]
    for x, y in ((1.5, 4.2), (7.0, 0.25)):                   # keep the README's points free
        col, row = (x - ROS_ORIGIN[0]) / ROS_RESOLUTION, height - (y - ROS_ORIGIN[1]) / ROS_RESOLUTION
        pixels[(rows - row) ** 2 + (cols - col) ** 2 <= 16] = 254
    return pixels


def main() -> None:
    for name, (kind, height, width, seed) in EXAMPLES.items():
        occupancy = synthetic_map(kind, height, width, rng=np.random.default_rng(seed))
        Image.fromarray(np.where(occupancy == 1, 0, 255).astype(np.uint8)).save(HERE / f"{name}.png")
        print(f"{name}.png  {kind} {width}x{height}  obstacles {occupancy.mean():.0%}")
    pixels = ros_room()
    Image.fromarray(pixels).save(HERE / "ros_room.pgm")
    (HERE / "ros_room.yaml").write_text(ROS_YAML.format(resolution=ROS_RESOLUTION, x=ROS_ORIGIN[0],
                                                        y=ROS_ORIGIN[1]))
    print(f"ros_room.yaml + ros_room.pgm  {ROS_SHAPE[1]}x{ROS_SHAPE[0]} at {ROS_RESOLUTION} m, "
          f"unknown {np.mean(pixels == 205):.0%}")


if __name__ == "__main__":
    main()
