"""What a map store or P store holds: ``vikpath inspect FILE.h5``.

For each split: how many maps and of what size, the obstacle density, the
tasks and how far apart their start and goal are (octile distance), and any
per-map arrays (``origin``, ``tiles``). Can render a few maps with their
first task to PNG (obstacles white, free black, start cyan, goal yellow, as
``vikpath plan --render`` draws them).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.errors import InputError
from ..io.store import MAP_FORMAT, PROB_FORMAT, open_store, read_attributes


def _spread(values: np.ndarray) -> dict:
    if values.size == 0:
        return {}
    return {"min": float(values.min()), "median": float(np.median(values)),
            "mean": float(values.mean()), "max": float(values.max())}


def octile(tasks: np.ndarray) -> np.ndarray:
    dx = np.abs(tasks[:, 1] - tasks[:, 3]).astype(float)
    dy = np.abs(tasks[:, 2] - tasks[:, 4]).astype(float)
    return np.maximum(dx, dy) + (np.sqrt(2) - 1) * np.minimum(dx, dy)


def summarise(path: str | Path) -> dict:
    """A dict describing the file (attributes and per-split statistics)."""
    attrs = read_attributes(path)
    summary = {"file": str(path), "bytes": Path(path).stat().st_size, "attributes": attrs, "splits": {}}
    with open_store(path, (MAP_FORMAT, PROB_FORMAT)) as store:
        for split in store.splits():
            info = {}
            names = store.names(split)
            if "maps" in names:
                maps = store.read(split, "maps")
                density = maps.reshape(len(maps), -1).mean(axis=1) if len(maps) else np.zeros(0)
                info.update(maps=len(maps), size=list(maps.shape[1:]), obstacle_density=_spread(density))
            if "P" in names:
                field = store.read(split, "P")
                info.update(fields=len(field), size=list(field.shape[1:]), P=_spread(field.ravel()))
            if "tasks" in names:
                tasks = store.read(split, "tasks")
                info.update(tasks=len(tasks), task_distance=_spread(octile(tasks)))
                if "maps" in info:
                    info["maps_without_task"] = int(info["maps"] - len(np.unique(tasks[:, 0])))
            extras = {name: list(shape) for name, shape in names.items() if name not in ("maps", "tasks", "P")}
            if extras:
                info["per_map_arrays"] = extras
            summary["splits"][split] = info
    return summary


def format_summary(summary: dict) -> str:
    """The summary as lines of text for a terminal."""
    lines = [f"{summary['file']} ({summary['bytes'] / 2**20:.1f} MiB)"]
    for key, value in summary["attributes"].items():
        text = str(value)
        lines.append(f"  {key}: {text if len(text) <= 100 else text[:97] + '...'}")
    for split, info in summary["splits"].items():
        size = "x".join(map(str, info.get("size", [])))
        if "maps" in info:
            density = info["obstacle_density"]
            text = f"  {split}: {info['maps']} maps {size}"
            if density:
                text += (f", obstacle density mean {density['mean']:.3f} "
                         f"(min {density['min']:.3f}, max {density['max']:.3f})")
            lines.append(text)
        if "P" in info:
            spread = info["P"]
            lines.append(f"  {split}: {info['fields']} P fields {size}, P mean {spread.get('mean', 0):.3f} "
                         f"in [{spread.get('min', 0):.3f}, {spread.get('max', 0):.3f}]")
        if "tasks" in info:
            distance = info["task_distance"]
            text = f"    tasks: {info['tasks']}"
            if distance:
                text += (f", start-goal octile distance min {distance['min']:.1f} / median "
                         f"{distance['median']:.1f} / max {distance['max']:.1f}")
            if info.get("maps_without_task"):
                text += f"; {info['maps_without_task']} maps without a task"
            lines.append(text)
        for name, shape in info.get("per_map_arrays", {}).items():
            lines.append(f"    {name}: {tuple(shape)}")
    return "\n".join(lines)


def render_maps(path: str | Path, folder: str | Path, *, split: str = "test", count: int = 4) -> list[Path]:
    """PNGs of the first ``count`` maps of ``split``, each with its first task."""
    from ..io.render import render_path, save_png

    if count < 1:
        raise InputError(f"--count must be >= 1, got {count}")
    with open_store(path) as store:
        maps = store.read(split, "maps")[:count]
        tasks = store.read(split, "tasks") if "tasks" in store.names(split) else np.zeros((0, 5), int)
    written = []
    for index, occupancy in enumerate(maps):
        mine = tasks[tasks[:, 0] == index]
        blank = np.zeros(occupancy.shape)
        if len(mine):
            image = render_path(occupancy, blank, None, tuple(mine[0, 1:3]), tuple(mine[0, 3:5]))
        else:
            factor = max(1, 512 // max(occupancy.shape))
            grey = np.where(occupancy != 0, 255, 0).astype(np.uint8)
            image = np.repeat(np.repeat(np.repeat(grey[:, :, None], 3, 2), factor, 0), factor, 1)
        target = Path(folder) / f"{Path(path).stem}_{split}_{index}.png"
        save_png(image, target)
        written.append(target)
    return written
