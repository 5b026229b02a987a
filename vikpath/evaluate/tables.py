"""The paper's table layout (metrics down, planners across, best in bold,
second underlined) for the terminal, Markdown and LaTeX.

Markdown and LaTeX tables start with a comment holding the settings, so a
table file says what produced it. With ``paper=`` (a key of
:data:`vikpath.evaluate.paper.ALL_TABLES`) each cell also shows the paper's
printed value in brackets, with the paper's swapped safety/distance rows put
back where their formulas say they belong (see :mod:`vikpath.evaluate.paper`).
"""

from __future__ import annotations

import json
import math

from .aggregate import TABLE_METRICS, rank
from .paper import ALL_TABLES, PAPER_NAMES, PRINTED_SWAP
from .queries import HIDDEN_COLUMNS

_PERCENT_METRICS = {"node_exploration_reduction", "success_rate", "through_hidden", "reached"}
#: Rows shown only where some planner has a value (``--hide`` and ``--sensor`` measure them).
_OPTIONAL_METRICS = set(HIDDEN_COLUMNS)


def _format(metric: str, value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if metric in _PERCENT_METRICS:
        return f"{value:.2f}"
    if metric == "expanded":
        return f"{value:.1f}"
    return f"{value:.4f}"


def _paper_value(paper: str | None, planner: str, metric: str):
    if paper is None or metric not in PRINTED_SWAP:
        return None
    printed = ALL_TABLES[paper].get(planner)
    return None if printed is None else printed[PRINTED_SWAP[metric]]


#: Under ``--hide`` each planner plans on the observed map (hidden cells
#: free) and is scored on the whole map. Two columns then change meaning and
#: are not ranked: a length ratio below 1 is a path through hidden cells
#: (shorter than any the whole map allows), and fewer states than A* on the
#: whole map is what reading hidden walls as free gives.
_UNDER_HIDE = {
    "length_ratio": "Length Ratio to the Whole Map's Shortest (< 1: through hidden cells; not ranked)",
    "node_exploration_reduction": "Node Exploration Reduction vs A* on the Whole Map (%; not ranked)",
}
HIDE_NOTE = ("Under --hide every planner plans on the observed map (hidden cells read free); every row is scored "
             "on the whole map: safety, distance and cost with its obstacles, lengths against its shortest path, "
             "node exploration against A* on it. Bold is the best and underlined the second: higher is better for "
             + ", ".join(label for metric, label, better in TABLE_METRICS
                         if better == "higher" and metric not in _UNDER_HIDE)
             + "; lower for "
             + ", ".join(label for metric, label, better in TABLE_METRICS
                         if better == "lower" and metric not in _UNDER_HIDE)
             + ". The rows marked 'not ranked' have no better direction there.")


def is_hide_summary(summary: dict) -> bool:
    """Whether ``summary`` comes from an ``eval --hide`` run (it measured paths through hidden obstacles)."""
    return any(math.isfinite(entry.get("through_hidden", math.nan)) for entry in summary.values())


def _cells(summary, paper, bold, underline, paper_format):
    """Rows of (label, [cell text per planner]) with rank marks applied."""
    planners = list(summary)
    hide = is_hide_summary(summary)
    rows = []
    for metric, label, better in TABLE_METRICS:
        if metric in _OPTIONAL_METRICS and not any(
                math.isfinite(summary[planner].get(metric, math.nan)) for planner in planners):
            continue
        if hide and metric in _UNDER_HIDE:
            label, better = _UNDER_HIDE[metric], None
        places = rank(summary, metric, better)
        cells = []
        for planner in planners:
            text = _format(metric, summary[planner].get(metric))
            if places.get(planner) == 1:
                text = bold(text)
            elif places.get(planner) == 2:
                text = underline(text)
            printed = _paper_value(paper, planner, metric)
            if printed is not None:
                text += paper_format(printed)
            cells.append(text)
        rows.append((label, cells))
    return planners, rows


def _heading(planner: str, paper: str | None) -> str:
    return PAPER_NAMES.get(planner, planner) if paper else planner


def _settings_comment(settings: dict) -> str:
    short = {k: settings.get(k) for k in ("vikpath_version", "data", "data_sha256", "split",
                                          "n_tasks", "shard", "learned_p", "cost_metric_p",
                                          "planners", "skipped")}
    return json.dumps(short, sort_keys=True)


def terminal_table(summary: dict, title: str = "", paper: str | None = None):
    """A :class:`rich.table.Table` (print it with a rich console)."""
    from rich.table import Table

    planners, rows = _cells(summary, paper, lambda t: f"[bold]{t}[/bold]",
                            lambda t: f"[underline]{t}[/underline]",
                            lambda v: f" [dim]({v})[/dim]")
    table = Table(title=title or None, caption=HIDE_NOTE if is_hide_summary(summary) else None)
    table.add_column("Metric")
    for planner in planners:
        table.add_column(_heading(planner, paper), justify="right")
    for label, cells in rows:
        table.add_row(label, *cells)
    return table


def markdown_table(summary: dict, settings: dict, title: str = "", paper: str | None = None) -> str:
    planners, rows = _cells(summary, paper, lambda t: f"**{t}**", lambda t: f"<u>{t}</u>",
                            lambda v: f" ({v})")
    lines = [f"<!-- vikpath eval: {_settings_comment(settings)} -->"]
    if title:
        lines += [f"**{title}**", ""]
    if paper:
        lines += [f"Ours, with the paper's printed value in brackets ({paper}; the paper's "
                  "safety-score and obstacle-distance rows are swapped back, latency units differ).", ""]
    if is_hide_summary(summary):
        lines += [HIDE_NOTE, ""]
    lines.append("| Metric | " + " | ".join(_heading(p, paper) for p in planners) + " |")
    lines.append("|---|" + "---:|" * len(planners))
    for label, cells in rows:
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _latex_escape(text: str) -> str:
    return text.replace("\\", "\\textbackslash{}").replace("_", "\\_").replace("%", "\\%").replace("&", "\\&")


def latex_table(summary: dict, settings: dict, title: str = "", paper: str | None = None) -> str:
    planners, rows = _cells(summary, paper, lambda t: f"\\textbf{{{t}}}", lambda t: f"\\underline{{{t}}}",
                            lambda v: f" ({v})")
    lines = [f"% vikpath eval: {_settings_comment(settings)}",
             "\\begin{table*}[ht]", "\\centering", "\\footnotesize"]
    caption = " ".join(text for text in (title, HIDE_NOTE if is_hide_summary(summary) else "") if text)
    if caption:
        lines.append(f"\\caption{{{_latex_escape(caption)}}}")
    lines.append("\\begin{tabular}{l|" + "c" * len(planners) + "}")
    lines.append("\\toprule")
    lines.append("Metric & " + " & ".join(_latex_escape(_heading(p, paper)) for p in planners) + " \\\\")
    lines.append("\\midrule")
    for label, cells in rows:
        lines.append(_latex_escape(label) + " & " + " & ".join(cells) + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}", "\\end{table*}"]
    return "\n".join(lines) + "\n"
