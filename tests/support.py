"""Helpers several test folders share (the command line's plan runner and
its one-line-refusal check, ROS map files, a random map store)."""

from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from vikpath.cli.app import app
from vikpath.io.store import write_map_store

runner = CliRunner()

# A 6x8 map (x = column, y = row) with a wall in column 3, open at the bottom.
OCCUPANCY = np.zeros((6, 8), dtype=np.uint8)
OCCUPANCY[0:5, 3] = 1


def run(*args):
    """``vikpath plan`` with the geometric P unless the test names a --cost."""
    args = list(map(str, args))
    if "--cost" not in args and "--model" not in args:
        args += ["--cost", "geometric"]
    return runner.invoke(app, ["plan", *args])


def assert_bad_input(result, *fragments):
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vikpath: error:"), result.stderr
    for fragment in fragments:
        assert fragment in lines[0]
    assert "Traceback" not in result.output


# Every 8-bit grey level once: a 16x16 image whose pixel (row r, col c) is 16·r + c.
ALL_LEVELS = np.arange(256, dtype=np.uint8).reshape(16, 16)


def write_pgm(path, pixels, maxval=255):
    pixels = np.asarray(pixels)
    dtype = ">u2" if maxval > 255 else "u1"
    header = f"P5\n# written by the test\n{pixels.shape[1]} {pixels.shape[0]}\n{maxval}\n".encode()
    Path(path).write_bytes(header + pixels.astype(dtype).tobytes())


def write_map_yaml(folder, name="map", *, image=None, pixels=ALL_LEVELS, mode=None, negate=0,
                  occupied_thresh=0.65, free_thresh=0.25, resolution=0.05, origin=(0.0, 0.0, 0.0),
                  maxval=255):
    """A YAML + PGM pair; thresholds are written with repr, so they read back exactly."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if image is None:
        image = f"{name}.pgm"
        write_pgm(folder / image, pixels, maxval)
    lines = [f"image: {image}", f"resolution: {resolution!r}",
             f"origin: [{origin[0]!r}, {origin[1]!r}, {origin[2]!r}]", f"negate: {negate}",
             f"occupied_thresh: {occupied_thresh!r}", f"free_thresh: {free_thresh!r}"]
    if mode is not None:
        lines.insert(1, f"mode: {mode}")
    (folder / f"{name}.yaml").write_text("\n".join(lines) + "\n")
    return folder / f"{name}.yaml"


def random_store(path, n_maps=6, side=16, per_map=4, seed=3):
    """Maps with 25% obstacles and random free start/goal pairs (some unreachable)."""
    rng = np.random.default_rng(seed)
    maps = (rng.random((n_maps, side, side)) < 0.25).astype(np.uint8)
    tasks = []
    for i, occupancy in enumerate(maps):
        free = np.argwhere(occupancy == 0)
        for _ in range(per_map):
            a, b = free[rng.integers(len(free), size=2)]
            tasks.append((i, a[1], a[0], b[1], b[0]))
    write_map_store(path, {"test": {"maps": maps, "tasks": np.array(tasks)},
                           "val": {"maps": maps[:1], "tasks": np.zeros((0, 5))}})
    return maps, np.array(tasks)
