"""``vikpath probmap``: P for every map of a map store (or for one map),
written as a P store (see ``vikpath.io.store``) with the model's hash and
settings in its attributes."""

from __future__ import annotations

import sys

from ..core.errors import InputError
from ..core.memory import check_prob_map_memory
from ..core.version import __version__
from ..io.maps import is_ros_map
from ..io.store import check_writable, read_maps, store_splits, write_prob_store
from ..model.inference import load_model, model_attributes, predict_prob_maps
from .startup import announce_first_compile, announce_large_prob_map


def _is_whole_store(source: str) -> bool:
    return source.lower().endswith((".h5", ".hdf5"))


def compute_prob_store(source: str, out, *, model_path=None, device: str = "cpu", batch_size: int = 64,
                       threads: int | None = None, splits=None, invert: bool = False, threshold: int = 128,
                       compress: bool = False, progress=None, unknown: str | None = None,
                       visible: str | None = None) -> dict:
    """Compute P for ``source`` and write the P store ``out``.

    ``source``: a map store (every split, or those in ``splits``) or any one
    map spec that ``vikpath plan`` reads (stored under split ``test``, index 0).
    A partly observed map (one map only): ``unknown="infer"`` for a ROS map,
    ``visible`` (a mask file) for any other; P is inferred told which
    cells are unknown, as ``vikpath plan`` infers it; the store's attributes
    count the unknown cells and name the mask (``unknown_cells``,
    ``visible_source``).
    ``compress``: gzip the store (``store.write_prob_store``).
    ``progress``: a rich Progress or None. Returns {split: number of maps}.
    """
    check_writable(out)  # before any map is read or P computed
    masks = None
    if (unknown is not None or visible is not None) and _is_whole_store(source):
        raise InputError(f"{source}: --unknown and --visible describe one map, not a map store")
    model = load_model(model_path, device=device)
    if unknown is not None or visible is not None:
        from .plan import load_plan_map

        plan_map = load_plan_map(source, invert=invert, threshold=threshold, unknown=unknown, visible=visible)
        stacks = {"test": plan_map.occupancy[None]}
        if plan_map.visible is not None:
            masks = {"test": plan_map.visible[None]}
    elif _is_whole_store(source):
        present = store_splits(source)
        if not present:
            raise InputError(f"{source} has no split (train, val or test) to compute P for")
        chosen = list(splits) if splits else present
        missing = [s for s in chosen if s not in present]
        if missing:
            raise InputError(f"{source} has no split {missing[0]!r} (it has: {', '.join(present) or 'none'})")
        stacks = {split: read_maps(source, split) for split in chosen}
    else:
        from ..io.maps import load_map

        stacks = {"test": load_map(source, invert=invert, threshold=threshold)[None]}
    check_prob_map_memory(sum(stack.size for stack in stacks.values()))
    # the notices after every check, so that a refusal is one line
    if model.engine == "numpy":
        announce_first_compile(planner=False, model=True)
    if len(stacks) == 1 and len(next(iter(stacks.values()))) == 1:
        announce_large_prob_map(*next(iter(stacks.values())).shape[1:])
    total = sum(len(stack) for stack in stacks.values())
    task = progress.add_task("probability maps", total=total) if progress else None
    fields, done = {}, 0
    for split, stack in stacks.items():
        def advance(count, offset=done):
            if progress:
                progress.update(task, completed=offset + count)
        fields[split] = predict_prob_maps(model, stack, batch_size=batch_size, device=device, threads=threads,
                                          progress=advance, visible=None if masks is None else masks[split])
        done += len(stack)
    attrs = {**model_attributes(model), "source": str(source), "command": " ".join(sys.argv),
             "vikpath_version": __version__, "batch_size": int(batch_size), "device": str(device)}
    if is_ros_map(str(source)):  # how its unknown cells were read: a plan with --cost checks it reads them so
        attrs["unknown"] = unknown or "obstacle"
    if masks is not None:
        attrs.update(unknown_cells=int(masks["test"].size - masks["test"].sum()),
                     visible_source=str(visible) if visible is not None else f"--unknown {unknown}")
    write_prob_store(out, fields, attrs={**attrs, "compressed": bool(compress)}, compress=compress)
    return {split: len(field) for split, field in fields.items()}
