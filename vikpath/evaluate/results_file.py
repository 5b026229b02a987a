"""The per-query CSV (with its settings on the first line), the JSON summary,
and merging shard CSVs back into one result.

CSV layout: line 1 is ``# vikpath-eval {settings as JSON}``, line 2 the
header (:data:`~vikpath.evaluate.queries.ROW_COLUMNS`), then one row per
(query, planner). Missing values (no path found) are empty cells. Readers
that skip ``#`` comment lines (``pandas.read_csv(comment="#")``) read it as
a plain table.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from ..core.errors import InputError
from ..core.numbers import is_integer, parse_int, parse_real
from ..io import strict_json
from ..io.store import atomic_path
from .aggregate import summarize
from .queries import HIDDEN_COLUMNS, ROW_COLUMNS
from .runner import EvaluationResult

CSV_MARKER = "# vikpath-eval "
_INT_COLUMNS = {"task", "map_index", "start_x", "start_y", "goal_x", "goal_y", "expanded",
                "reference_expanded", "scanned"}
_BOOL_COLUMNS = {"found", "fell_back"}


def _cell(value) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def write_csv(result: EvaluationResult, path) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as handle:
            handle.write(CSV_MARKER + json.dumps(result.settings, sort_keys=True) + "\n")
            writer = csv.writer(handle)
            writer.writerow(ROW_COLUMNS)
            for row in result.rows:
                writer.writerow([_cell(row[column]) for column in ROW_COLUMNS])


#: The settings a shard must record for --merge to check it against the others.
_REQUIRED_SETTINGS = ("planners", "n_tasks_in_split", "learned_p")


def read_csv(path) -> EvaluationResult:
    """A CSV written by :func:`write_csv`, or :class:`InputError` naming the
    file and, for a bad row, its line."""
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            first = handle.readline()
            if not first.startswith(CSV_MARKER):
                raise InputError(f"{path} is not a vikpath eval CSV (no settings line)")
            settings = json.loads(first[len(CSV_MARKER):])
            if not isinstance(settings, dict) or any(key not in settings for key in _REQUIRED_SETTINGS) \
                    or not isinstance(settings["planners"], dict) or not isinstance(settings["learned_p"], dict) \
                    or not is_integer(settings["n_tasks_in_split"]):
                raise InputError(f"{path}: the settings line is not a vikpath eval's")
            reader = csv.DictReader(handle)
            columns = tuple(reader.fieldnames or ())
            # a CSV from before some of the optional columns (--hide, --sensor, the replan time): NaN there
            absent = [c for c in ROW_COLUMNS if c not in columns]
            if columns != tuple(c for c in ROW_COLUMNS if c in columns) or not set(absent) <= set(HIDDEN_COLUMNS):
                raise InputError(f"{path}: unexpected columns {reader.fieldnames}")
            missing = dict.fromkeys(absent, math.nan)
            rows = []
            for row in reader:
                try:
                    rows.append({**_parse_row(row), **missing})
                except (ValueError, TypeError):
                    raise InputError(f"{path}:{reader.line_num}: a malformed row") from None
    except FileNotFoundError:
        raise InputError(f"no such file: {path}") from None
    except UnicodeDecodeError as error:
        raise InputError(f"{path} is not a vikpath eval CSV (not UTF-8 text at byte {error.start})") from None
    except json.JSONDecodeError as error:
        raise InputError(f"{path}: unreadable settings line ({error})") from None
    except csv.Error as error:
        raise InputError(f"{path}: not a readable CSV ({error})") from None
    except OSError as error:
        raise InputError(f"cannot read {path}: {error.strerror or error}") from None
    unknown = {row["planner"] for row in rows} - set(settings["planners"])
    if unknown:
        raise InputError(f"{path}: rows of planner {sorted(unknown)[0]!r}, which its settings do not list")
    return EvaluationResult(rows, settings)


def _parse_row(row: dict) -> dict:
    parsed = {}
    for key, text in row.items():
        if text is None or key is None:  # a row with too few or too many cells
            raise ValueError("wrong number of cells")
        if key == "planner":
            parsed[key] = text
        elif key in _BOOL_COLUMNS:
            if text not in ("0", "1"):
                raise ValueError(f"{key} {text!r}")
            parsed[key] = text == "1"
        elif key in _INT_COLUMNS:
            parsed[key] = parse_int(text, key)
        else:
            parsed[key] = parse_real(text, key) if text not in ("", "inf", "-inf") else float(text or "nan")
    return parsed


def summary_document(result: EvaluationResult) -> dict:
    """What ``--json`` writes: the settings and the per-planner averages."""
    summary = summarize(result.rows)
    clean = {name: {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                    for k, v in entry.items()} for name, entry in summary.items()}
    return {"settings": result.settings, "summary": clean, "warnings": result.warnings}


def write_json(result: EvaluationResult, path) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_text(strict_json.dumps(summary_document(result), indent=2, sort_keys=True) + "\n")


#: Settings that legitimately differ between shards of one evaluation.
_PER_SHARD = ("shard", "n_tasks", "first_task", "last_task", "workers", "learned_p")


def merge(results: list[EvaluationResult], names: list[str]) -> EvaluationResult:
    """One result from the shards of one evaluation, checked for completeness.

    The shards must agree on every setting but the shard's own, and together
    hold each task of the split exactly once.
    """
    if not results:
        raise InputError("--merge needs at least one shard CSV")
    base = {k: v for k, v in results[0].settings.items() if k not in _PER_SHARD}
    for result, name in zip(results[1:], names[1:]):
        other = {k: v for k, v in result.settings.items() if k not in _PER_SHARD}
        if other != base:
            differing = sorted(k for k in set(base) | set(other) if base.get(k) != other.get(k))
            raise InputError(f"{name} comes from a different evaluation than {names[0]} "
                             f"(settings differ: {', '.join(differing)})")
    learned_p = [{k: v for k, v in r.settings["learned_p"].items() if k != "p_inference_ms_per_map"}
                 for r in results]
    if any(p != learned_p[0] for p in learned_p):
        raise InputError(f"the shards used different learned P ({names[0]} vs another)")
    rows, seen = [], {}
    for result, name in zip(results, names):
        for task in sorted({row["task"] for row in result.rows}):
            if task in seen:
                raise InputError(f"task {task} is in both {seen[task]} and {name}")
            seen[task] = name
        rows.extend(result.rows)
    expected = base["n_tasks_in_split"]
    if len(seen) != expected:
        missing = sorted(set(range(expected)) - set(seen))
        raise InputError(f"the shards hold {len(seen)} of {expected} tasks "
                         f"(missing task {missing[0]}: is a shard left out?)")
    order = {name: i for i, name in enumerate(base["planners"])}
    rows.sort(key=lambda row: (row["task"], order[row["planner"]]))
    settings = dict(base, shard=f"merged from {len(results)} shards", n_tasks=len(seen),
                    first_task=0, last_task=expected - 1, learned_p=results[0].settings["learned_p"],
                    workers=sorted({r.settings.get("workers") for r in results}))
    return EvaluationResult(rows, settings)
