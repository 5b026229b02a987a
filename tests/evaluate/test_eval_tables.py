"""The tables of vikpath eval (vikpath/evaluate/tables.py) under --hide:
every row says what it is measured against and which way is better, and the
two rows whose direction --hide turns around are not ranked (issue 29 #14)."""

import re

from vikpath.evaluate.tables import HIDE_NOTE, latex_table, markdown_table, terminal_table


def _summary(hidden: bool) -> dict:
    through = 10.0 if hidden else float("nan")
    return {
        # A* on the observed map: fewest states and the shortest paths, by reading hidden walls as free
        "astar": {"length_ratio": 0.90, "node_exploration_reduction": 30.0, "path_safety_score": 300.0,
                  "through_hidden": through * 7},
        "vikpath": {"length_ratio": 0.95, "node_exploration_reduction": 5.0, "path_safety_score": 400.0,
                    "through_hidden": through * 4},
    }


def _row(lines, start):
    return next(line for line in lines if line.startswith(start))


def test_under_hide_length_ratio_and_node_reduction_are_not_ranked():
    lines = markdown_table(_summary(hidden=True), {}).splitlines()
    assert HIDE_NOTE in lines
    ratio = _row(lines, "| Length Ratio to the Whole Map's Shortest")
    reduction = _row(lines, "| Node Exploration Reduction vs A* on the Whole Map")
    assert "not ranked" in ratio and "not ranked" in reduction
    assert "**" not in ratio + reduction and "<u>" not in ratio + reduction, (ratio, reduction)
    # the rows whose direction holds are still ranked, on the whole map
    assert _row(lines, "| Path Safety Score") == "| Path Safety Score | <u>300.0000</u> | **400.0000** |"
    assert _row(lines, "| Paths Through a Hidden Obstacle") == \
        "| Paths Through a Hidden Obstacle (%) | <u>70.00</u> | **40.00** |"
    # every ranked row's direction is named
    for label in ("Path Safety Score", "Paths Through a Hidden Obstacle (%)", "Turns (ours)"):
        assert label in HIDE_NOTE
    assert re.search(r"higher is better for .*Path Safety Score.*; lower for .*Paths Through a Hidden", HIDE_NOTE)


def test_without_hide_the_tables_are_the_papers():
    lines = markdown_table(_summary(hidden=False), {}).splitlines()
    assert HIDE_NOTE not in lines
    assert _row(lines, "| Length Ratio to Shortest") == "| Length Ratio to Shortest | **0.9000** | <u>0.9500</u> |"
    assert _row(lines, "| Node Exploration Reduction (%)") == \
        "| Node Exploration Reduction (%) | **30.00** | <u>5.00</u> |"


def test_the_terminal_and_latex_tables_carry_the_note():
    assert terminal_table(_summary(hidden=True)).caption == HIDE_NOTE
    assert terminal_table(_summary(hidden=False)).caption is None
    latex = latex_table(_summary(hidden=True), {}, title="City")
    assert "\\caption{City Under --hide" in latex and "not ranked" in latex
