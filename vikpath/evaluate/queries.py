"""Running planners on queries and measuring each answer: one row per
(query, planner).

This is the part each worker process runs. The caller has validated the maps,
P and tasks; here we only prepare each map once, answer its queries, and time
the search call alone (``search_latency_ms``; a per-query network, BB-A*'s
CNN, is timed apart in ``model_ms``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..baselines.planners import AStar, MapContext, make_planner
from ..core.threads import blas_held_to_one
from ..costs.costmaps import obstacle_distance
from ..search.path_metrics import PATH_METRICS, exploration_reduction, path_metrics

#: The columns ``--hide`` and ``--sensor`` fill (NaN otherwise), which CSVs
#: written before them lack.
HIDDEN_COLUMNS = ("through_hidden", "reached", "driven_ratio", "replans", "replan_ms")
#: The columns of a per-query row, in CSV order.
ROW_COLUMNS = (
    "task", "map_index", "start_x", "start_y", "goal_x", "goal_y", "planner", "found",
    "path_length", "shortest_path_length", "length_ratio",
    "path_safety_score", "average_obstacle_distance", "angular_deviation", "turns", "average_obstacle_cost",
    *HIDDEN_COLUMNS, "expanded", "reference_expanded", "node_exploration_reduction", "scanned", "fell_back",
    "search_latency_ms", "model_ms",
)


@dataclass(frozen=True)
class Chunk:
    """Work for one worker call: some tasks and the maps (and P) they use.

    ``task_ids``: the tasks' row numbers in the split (kept in every output
    row, so shards merge back in order). ``tasks``: (K, 5) rows of
    map_index, start_x, start_y, goal_x, goal_y, with map_index pointing into
    ``maps``/``prob_maps`` *of this chunk*; ``map_ids`` gives the split's map
    index of each. ``keep_paths``: task ids whose rows also carry the path
    found (``row["path"]``, an (N, 2) array of (x, y) or ``None``), for the
    figures; the runner takes that entry out again.
    """

    task_ids: np.ndarray
    tasks: np.ndarray
    maps: np.ndarray
    map_ids: np.ndarray
    prob_maps: np.ndarray | None
    planners: tuple[tuple[str, dict], ...]  # (name, parameters)
    keep_paths: frozenset = field(default_factory=frozenset)
    border: str = "free"  # what lies outside the maps (costmaps.BORDERS)
    #: ``--hide``: the maps' visibility masks (1 = observed) and the learned P
    #: of the observed maps, not told which cells are hidden; ``prob_maps`` is
    #: then the P told
    visible: np.ndarray | None = None
    blind_prob_maps: np.ndarray | None = None
    #: ``--sensor``: (the sensor's radius in cells, the model file or None
    #: for the bundled one, whether there is a learned P): every answer is
    #: also driven (:mod:`vikpath.evaluate.exploration`)
    explore: tuple | None = None


def evaluate_chunk(chunk: Chunk) -> list[dict]:
    """Rows for every task of ``chunk`` times every planner, in task order.

    With ``chunk.visible`` (``--hide``) the planners see the observed map
    (hidden cells free); the paths are scored on the whole map, against its
    shortest path, and ``through_hidden`` is 1 for a path that enters a
    hidden obstacle. With ``chunk.explore`` (``--sensor``) each answer is
    also driven (:func:`_driven`)."""
    if chunk.explore is None:
        return _chunk_rows(chunk)
    # the drives infer P map by map: one BLAS thread, as the workers already
    # take every core (with a BLAS pool each, two workers ran 20 times slower
    # than one); held for the chunk, not a drive (0.5 ms each time)
    with blas_held_to_one():
        return _chunk_rows(chunk)


def _chunk_rows(chunk: Chunk) -> list[dict]:
    planners = [make_planner(name, **params) for name, params in chunk.planners]
    reference_planner = AStar()
    rows: list[dict] = []
    for local_map in np.unique(chunk.tasks[:, 0]):
        occupancy = chunk.maps[local_map]
        distance = obstacle_distance(occupancy, border=chunk.border)
        learned_p = None if chunk.prob_maps is None else chunk.prob_maps[local_map].astype(np.float64)
        hidden_obstacles = visible = None
        if chunk.visible is None:
            context = MapContext(occupancy, distance, learned_p, chunk.border)
        else:
            visible = chunk.visible[local_map]
            observed = occupancy * visible
            hidden_obstacles = (occupancy != 0) & (visible == 0)
            blind_p = None if chunk.blind_prob_maps is None else chunk.blind_prob_maps[local_map].astype(np.float64)
            context = MapContext(observed, obstacle_distance(observed, border=chunk.border), learned_p,
                                 chunk.border, visible=visible, blind_p=blind_p)
        metric_p = learned_p if learned_p is not None else context.geometric_p
        # the shortest path is the whole map's: the one a robot could drive
        reference = reference_planner.prepare(context if chunk.visible is None else
                                              MapContext(occupancy, distance, border=chunk.border))
        queries = [planner.prepare(context) for planner in planners]
        for k in np.flatnonzero(chunk.tasks[:, 0] == local_map):
            _, sx, sy, gx, gy = (int(v) for v in chunk.tasks[k])
            start, goal = (sx, sy), (gx, gy)
            shortest = reference(start, goal)
            shortest_length = (path_metrics(shortest.path, distance, metric_p)["path_length"]
                               if shortest.found else np.nan)
            for planner, query in zip(planners, queries):
                began = time.perf_counter()
                attempt = query(start, goal)
                latency_ms = (time.perf_counter() - began) * 1e3 - attempt.model_ms
                row = {"task": int(chunk.task_ids[k]), "map_index": int(chunk.map_ids[local_map]),
                       "start_x": sx, "start_y": sy, "goal_x": gx, "goal_y": gy,
                       "planner": planner.name, "found": bool(attempt.found),
                       "shortest_path_length": shortest_length,
                       "expanded": attempt.expanded, "reference_expanded": shortest.expanded,
                       "scanned": attempt.scanned, "fell_back": bool(attempt.fell_back),
                       "search_latency_ms": latency_ms, "model_ms": attempt.model_ms}
                row.update(_path_columns(attempt, distance, metric_p, shortest, shortest_length))
                row["through_hidden"] = _through(attempt, hidden_obstacles)
                row.update(_driven(chunk, planner, occupancy, visible, start, goal, shortest_length))
                if row["task"] in chunk.keep_paths:
                    row["path"] = (np.array(attempt.path, dtype=np.int64)
                                   if attempt.found and attempt.path is not None else None)
                rows.append(row)
    rows.sort(key=lambda row: row["task"])  # stable: planner order kept within a task
    return rows


def _driven(chunk: Chunk, planner, occupancy, visible, start, goal, shortest_length) -> dict:
    """``reached``, ``driven_ratio`` and ``replans`` of a drive with
    ``--sensor`` (:mod:`vikpath.evaluate.exploration`) on ``occupancy``
    observed as ``visible``; NaN without it, and the ratio NaN for a drive
    that did not reach the goal."""
    if chunk.explore is None:
        return {"reached": np.nan, "driven_ratio": np.nan, "replans": np.nan, "replan_ms": np.nan}
    from .exploration import Knowledge, drive
    from .learned_p import model_prob_maps

    radius, model_path, has_model = chunk.explore

    def learned(mask):  # the model is loaded once a process (inference.load_model caches it)
        return model_prob_maps(model_path, occupancy[None], border=chunk.border, visible=mask[None])[0][0]

    def blind(observed):
        return model_prob_maps(model_path, observed[None], border=chunk.border)[0][0]

    knowledge = Knowledge(occupancy, visible, chunk.border, learned if has_model else None,
                          blind if has_model else None)
    done = drive(planner, knowledge, start, goal, radius)
    ratio = done.length / shortest_length if done.reached and shortest_length > 0 else np.nan
    return {"reached": float(done.reached), "driven_ratio": ratio, "replans": float(done.replans),
            "replan_ms": done.replan_ms}


def _through(attempt, hidden_obstacles) -> float:
    """1.0 when the path enters a cell of ``hidden_obstacles``, else 0.0; NaN
    without a path or without hidden cells (no ``--hide``)."""
    if hidden_obstacles is None or not attempt.found:
        return np.nan
    path = np.asarray(attempt.path)
    return float(hidden_obstacles[path[:, 1], path[:, 0]].any())


def _path_columns(attempt, distance, metric_p, shortest, shortest_length) -> dict:
    """The path metrics of one answer; NaN when it found no path."""
    if not attempt.found:
        values = {name: np.nan for name in PATH_METRICS}
        values.update(length_ratio=np.nan, node_exploration_reduction=np.nan)
        return values
    values = path_metrics(attempt.path, distance, metric_p)
    values["length_ratio"] = (values["path_length"] / shortest_length
                              if shortest_length > 0 else 1.0)
    values["node_exploration_reduction"] = exploration_reduction(attempt.expanded, shortest.expanded)
    return values
