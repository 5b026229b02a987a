"""Per-planner averages of the per-query rows: the numbers in the tables.

Path metrics (safety, clearance, angular deviation, obstacle cost, length,
length ratio, exploration reduction) are averaged over the queries the
planner solved; the reduction is clipped at 0 per query first, as the paper's
formula. Success rate is over the *solvable* queries (those standard A*
solves), so maps with unreachable goals do not count against any planner.
Latency is averaged over all queries, failed ones included (a failed search
still costs time).
"""

from __future__ import annotations

import numpy as np

#: (key, label, better): the rows of the tables, in the paper's order first.
#: ``better`` is "higher", "lower" or None (not ranked).
TABLE_METRICS = (
    ("path_safety_score", "Path Safety Score", "higher"),
    ("average_obstacle_distance", "Average Obstacle Distance", "higher"),
    ("angular_deviation", "Angular Deviation Score", "lower"),
    ("turns", "Turns (ours)", "lower"),
    ("average_obstacle_cost", "Average Obstacle-Related Cost", "lower"),
    ("through_hidden", "Paths Through a Hidden Obstacle (%)", "lower"),
    ("reached", "Goal Reached Driving (%)", "higher"),
    ("driven_ratio", "Driven Length Ratio to Shortest", "lower"),
    ("replans", "Replans Driving", "lower"),
    ("replan_ms", "Time per Replan (ms)", "lower"),
    ("node_exploration_reduction", "Node Exploration Reduction (%)", "higher"),
    ("search_latency_ms", "Search Latency (ms)", "lower"),
    ("success_rate", "Success Rate (%)", "higher"),
    ("path_length", "Path Length", None),
    ("length_ratio", "Length Ratio to Shortest", "lower"),
    ("expanded", "Expanded States", None),
)

_SOLVED_MEANS = ("path_safety_score", "average_obstacle_distance", "angular_deviation", "turns",
                 "average_obstacle_cost", "node_exploration_reduction", "path_length",
                 "length_ratio", "expanded")


def planner_order(rows: list[dict]) -> list[str]:
    """Planner names in the order they first appear."""
    seen: dict[str, None] = {}
    for row in rows:
        seen.setdefault(row["planner"], None)
    return list(seen)


def summarize(rows: list[dict]) -> dict[str, dict[str, float]]:
    """``{planner: {metric: mean}}`` for every metric of :data:`TABLE_METRICS`,
    plus ``queries``, ``solvable``, ``scanned`` (JPS cells scanned) and
    ``model_ms`` (BB-A*'s per-query CNN time, not in the latency)."""
    summary = {}
    for name in planner_order(rows):
        mine = [row for row in rows if row["planner"] == name]
        found = np.array([bool(row["found"]) for row in mine])
        solvable = np.array([np.isfinite(float(row["shortest_path_length"])) for row in mine])
        entry = {"queries": len(mine), "solvable": int(solvable.sum())}
        for key in _SOLVED_MEANS:
            values = np.array([float(row[key]) for row, ok in zip(mine, found) if ok])
            entry[key] = float(values.mean()) if values.size else float("nan")
        # --hide only: the share of the paths found that enter a hidden obstacle
        through = np.array([float(row["through_hidden"]) for row, ok in zip(mine, found) if ok])
        through = through[np.isfinite(through)]
        entry["through_hidden"] = 100.0 * float(through.mean()) if through.size else float("nan")
        # --sensor only: the drives (every query's, reached or not; the ratio of those that reached the goal)
        for key, scale in (("reached", 100.0), ("driven_ratio", 1.0), ("replans", 1.0), ("replan_ms", 1.0)):
            values = np.array([float(row[key]) for row in mine])
            values = values[np.isfinite(values)]
            entry[key] = scale * float(values.mean()) if values.size else float("nan")
        entry["scanned"] = float(np.mean([float(row["scanned"]) for row in mine]))
        for key in ("search_latency_ms", "model_ms"):
            entry[key] = float(np.mean([float(row[key]) for row in mine]))
        entry["success_rate"] = (100.0 * float((found & solvable).sum()) / solvable.sum()
                                 if solvable.any() else float("nan"))
        summary[name] = entry
    return summary


def rank(summary: dict[str, dict[str, float]], metric: str, better: str | None) -> dict[str, int]:
    """``{planner: 1 or 2}`` for the best and second-best values (ties share a
    rank; NaN is never ranked); planners not listed are neither."""
    if better is None:
        return {}
    # Rank what the tables show (4 decimals), so equal-looking cells tie.
    values = {name: round(entry[metric], 4) for name, entry in summary.items()
              if metric in entry and np.isfinite(entry[metric])}
    distinct = sorted(set(values.values()), reverse=(better == "higher"))
    places = {}
    for place, value in enumerate(distinct[:2], start=1):
        for name, v in values.items():
            if v == value:
                places[name] = place
    return places
