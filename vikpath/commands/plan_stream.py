"""``vikpath plan MAP --queries FILE|-``: many queries on one map, answered as they come.

The map and P are prepared once (one :class:`~vikpath.planning.planner.Planner`);
then the query lines ``sx,sy,gx,gy`` (cells, or metres with ``--world``)
are read as they come: every line already there is read at once (one read,
never waiting for more) and the batch is planned on both cores
(:meth:`Planner.plan_many <vikpath.planning.planner.Planner.plan_many>`, in chunks),
each answer written and flushed as soon as it and those before it are done.
So a file of queries keeps both cores busy, and the command still works as
a co-process: write a line to its stdin, read the answer from its stdout.

Lines: blank lines and lines whose first non-blank character is ``#`` are
skipped; a ``# comment`` may end a query line; line numbers count every
line, 1-based. Answers, in input order:

- ``json``: one object a line (JSON Lines), what ``vikpath plan --format
  json`` prints for that query plus ``"line": N``; a bad line gets
  ``{"line": N, "error": "..."}`` and the stream goes on;
- ``csv``/``text``: a block per query line, ``# line N`` and then what
  ``vikpath plan --format csv|text`` prints for that query (for csv the
  ``x,y`` header and the path; nothing under it when there is no path or
  the line is bad); the message for a bad line or a missing path goes to
  stderr as ``vikpath: line N: message``.

Update lines change the map between queries (a door closes, a sensor
reveals a room): a JSON object on one line,

- ``{"update": {"at": [x, y], "cells": [[0, 1, ...], ...]}}``: the rows of
  a rectangle of cells (1 = obstacle) whose top-left cell is ``at``;
  ``"visible": [[...]]`` beside it, the same rectangle of the visibility
  mask (1 = observed) of a partly observed map;
- ``{"update": {"at": [x, y], "file": "door.png"}}``: the patch is a map
  file, read as ``vikpath plan`` reads a map (an image, a ``.npy``);
- ``{"update": {"points": [[x, y, value], ...]}}``: single cells (a laser
  scan's hits), each its occupancy (0/1), and with a fourth number its
  visibility (``[x, y, value, seen]``: 1 = observed) on a partly observed
  map; a cell given twice takes its last values;

``at`` (and each point's x, y) is a cell, or with ``--world`` a point in
metres: the cell under it is the patch's top-left cell (rows run down the
map image, as in the map file). They apply in order: the queries after an update plan on the
changed map (:meth:`Planner.update <vikpath.planning.planner.Planner.update>`,
which refreshes P only where the change reaches). Each update line is
answered: ``{"line": N, "update": {"at": [x, y], "size": [w, h], "changed":
[y0, y1, x0, x1] or null}}`` in JSON (``at`` in cells; ``{"points": N,
"changed": ...}`` for points), ``# line N: updated WxH at x,y`` (``updated
N points``) in csv/text; a bad update line gets its error and the stream
goes on, on the map as it was.

Exit status: 2 if any line was bad, else 1 if any query found no path, else 0.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, TextIO

import numpy as np

from ..core.errors import InputError, one_line
from ..core.numbers import parse_int, parse_real
from ..io import strict_json
from ..io.maps import load_map, require_file
from ..planning.planner import Planner
from .plan import PlanMap, PlanReport, check_options, load_plan_map, make_planner

FIELDS = ("sx", "sy", "gx", "gy")
FORMATS = ("json", "csv", "text")
NO_PATH = "no path between start and goal"
EXIT_OK, EXIT_NO_PATH, EXIT_BAD_LINE = 0, 1, 2
#: The most bytes read from the query source at once (~4,000 lines).
READ_BYTES = 1 << 16
#: UTF-8's byte order mark, which some editors write at the start of a text file.
BOM = "\ufeff".encode()

def parse_query(text: str, *, world: bool = False):
    """One query line -> ``((sx, sy), (gx, gy))``: integer cells, or float
    metres with ``world``; ``None`` for a blank or comment line; an
    :class:`InputError` for anything else.

    >>> parse_query("3,4, 10,12  # across the room")
    ((3, 4), (10, 12))
    >>> parse_query("   # a comment") is None, parse_query("") is None
    (True, True)
    >>> parse_query("1.5,2,3,4", world=True)
    ((1.5, 2.0), (3.0, 4.0))
    """
    body = text.split("#", 1)[0].strip()
    if not body:
        return None
    parts = [part.strip() for part in body.split(",")]
    if len(parts) != len(FIELDS):
        raise InputError(f"expected {len(FIELDS)} comma-separated values sx,sy,gx,gy, got {len(parts)}")
    values = []
    for name, part in zip(FIELDS, parts):
        try:
            values.append(parse_real(part, name) if world else parse_int(part, name))
        except InputError as error:
            unit = "in metres (map frame)" if world else "as integers (cells)"
            raise InputError(f"{error}; expected sx,sy,gx,gy {unit}") from None
    return (values[0], values[1]), (values[2], values[3])


def _line_text(raw: bytes) -> str:
    # Bytes that are not UTF-8 become U+FFFD, which no query accepts.
    return raw.decode("utf-8", "replace").rstrip("\r")


def read_batches(binary: BinaryIO) -> Iterator[list[str]]:
    """The lines of ``binary`` as text, in batches: each batch is the complete
    lines of one read of what has arrived (up to :data:`READ_BYTES`; a read
    waits only while nothing has), so a co-process that writes one line gets
    it in a batch of its own at once. A UTF-8 byte order mark before the
    first line (as Windows editors write) is not part of it."""
    # read1: what is there, without waiting to fill the size asked for (a raw
    # stream's read does that too)
    read = binary.read1 if hasattr(binary, "read1") else binary.read
    pending: list[bytes] = []  # a line not yet ended, in pieces (so a long one costs no copying)
    first = True  # the first line is still to come: a BOM may start it
    while data := read(READ_BYTES):
        if b"\n" not in data:
            pending.append(data)
            continue
        *lines, tail = b"".join([*pending, data]).split(b"\n")
        pending = [tail] if tail else []
        if first:
            lines[0], first = lines[0].removeprefix(BOM), False
        yield [_line_text(raw) for raw in lines]
    if pending:
        last = b"".join(pending)
        yield [_line_text(last.removeprefix(BOM) if first else last)]


@dataclass(frozen=True)
class QueryAnswer:
    """One line's outcome: a query's report, an update's record, or the
    message saying why the line is bad."""

    line: int
    report: PlanReport | None = None
    error: str | None = None
    update: dict | None = None


def is_update(text: str) -> bool:
    """Whether a line is an update (a JSON object) rather than a query."""
    return text.lstrip().startswith("{")


@dataclass(frozen=True)
class MapUpdate:
    """An update line, parsed: a rectangle (``patch``, uint8, 1 = obstacle;
    its top-left cell ``at``; its mask ``visible`` or None), or single cells
    (``cells`` (N, 2) of ``(x, y)``, their ``values`` and ``visible`` or None)."""

    patch: np.ndarray | None = None
    at: tuple[int, int] | None = None
    visible: np.ndarray | None = None
    cells: np.ndarray | None = None
    values: np.ndarray | None = None

    def apply(self, planner: Planner) -> dict:
        """Change ``planner``'s map; the line's answer (see the module doc)."""
        if self.cells is not None:
            changed = planner.update_cells(self.cells, self.values, visible=self.visible)
            record = {"points": len(self.cells)}
        else:
            changed = planner.update(self.patch, at=self.at, visible=self.visible)
            record = {"at": list(self.at), "size": [int(self.patch.shape[1]), int(self.patch.shape[0])]}
        return {**record, "changed": None if changed is None else list(changed)}


def parse_update(text: str, plan_map: PlanMap) -> MapUpdate:
    """An update line as a :class:`MapUpdate`, or an :class:`InputError`
    naming what is wrong."""
    try:
        value = json.loads(text, parse_constant=_no_constant)
    except ValueError as error:
        raise InputError(f"an update line must be one JSON object: {error}") from None
    update = value.get("update") if isinstance(value, dict) else None
    if not isinstance(update, dict) or set(value) != {"update"}:
        raise InputError('an update line is {"update": {"at": [x, y], "cells": [[...]]}} '
                         '(or "file": PATH in place of "cells", or {"update": {"points": [[x, y, value], ...]}})')
    unknown = set(update) - {"at", "cells", "file", "visible", "points"}
    if unknown:
        raise InputError(f"update: unknown key {sorted(unknown)[0]!r} (at, cells, file, visible, points)")
    if "points" in update:
        if set(update) != {"points"}:
            raise InputError('update: "points" stands alone (each point [x, y, value] or [x, y, value, seen])')
        return _points(update["points"], plan_map)
    at = update.get("at")
    if not (isinstance(at, list) and len(at) == 2 and all(_number(v) for v in at)):
        raise InputError('update: "at" must be [x, y]' + (" in metres" if plan_map.world else " (cells)"))
    if ("cells" in update) == ("file" in update):
        raise InputError('update: give one of "cells" (rows of 0/1) or "file" (a map file)')
    if "cells" in update:
        patch = _rows(update["cells"], "cells")
    else:
        if not isinstance(update["file"], str) or not update["file"]:
            raise InputError('update: "file" must be the name of a map file')
        patch = load_map(update["file"])
    visible = None
    if "visible" in update:
        visible = _rows(update["visible"], "visible")
        if visible.shape != patch.shape:
            raise InputError(f"update: visible is {visible.shape[1]}x{visible.shape[0]}, "
                             f"the patch {patch.shape[1]}x{patch.shape[0]}")
    return MapUpdate(patch=patch, at=plan_map.top_left_cell(at), visible=visible)


def _points(points, plan_map: PlanMap) -> MapUpdate:
    """``"points"``: a non-empty list of [x, y, value] or [x, y, value, seen],
    all of one length; x, y a cell (or metres with --world), value and seen 0/1."""
    if not (isinstance(points, list) and points and all(isinstance(p, list) for p in points)):
        raise InputError('update: "points" must be a non-empty list of [x, y, value] (or [x, y, value, seen])')
    lengths = {len(point) for point in points}
    if not (lengths == {3} or lengths == {4}):
        raise InputError('update: each point is [x, y, value], or every point [x, y, value, seen]')
    cells, values, seen = [], [], []
    for i, point in enumerate(points):
        if not all(_number(v) for v in point[:2]):
            raise InputError(f"update: point {i}: x, y must be numbers")
        if not all(v in (0, 1) and not isinstance(v, bool | float) for v in point[2:]):
            raise InputError(f"update: point {i}: value{' and seen' if len(point) == 4 else ''} must be 0 or 1")
        try:
            x, y = plan_map.top_left_cell(point[:2])
        except InputError as error:  # "update: at X,Y ..." named as this point
            raise InputError(str(error).replace("update: at ", f"update: point {i} at ", 1)) from None
        height, width = plan_map.occupancy.shape
        if not (0 <= x < width and 0 <= y < height):
            raise InputError(f"update: point {i} at {x},{y} is off the {width}x{height} map")
        cells.append((x, y))
        values.append(point[2])
        seen.extend(point[3:])
    return MapUpdate(cells=np.array(cells, dtype=np.int64), values=np.array(values, dtype=np.uint8),
                     visible=np.array(seen, dtype=np.uint8) if seen else None)


def _no_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


def _number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _rows(rows, name: str) -> np.ndarray:
    """A JSON list of rows of 0/1 as a uint8 array, or an :class:`InputError`."""
    if not (isinstance(rows, list) and rows and all(isinstance(row, list) and row for row in rows)):
        raise InputError(f'update: "{name}" must be a non-empty list of rows of 0/1')
    if len({len(row) for row in rows}) != 1:
        raise InputError(f'update: the rows of "{name}" differ in length')
    if not all(value in (0, 1) and not isinstance(value, float) for row in rows for value in row):
        raise InputError(f'update: "{name}" holds only 0 and 1')
    return np.array(rows, dtype=np.uint8)


def _one_line(message) -> str:
    return one_line(message)


def answer_queries(plan_map: PlanMap, planner: Planner, batches: Iterable[list[str]], *,
                   workers: int | None = None, smooth: bool = False) -> Iterator[list[QueryAnswer]]:
    """Plan each query of ``batches`` (lists of lines, see :func:`read_batches`)
    on ``planner``, lazily, in order, each batch's queries on ``workers``
    threads (default: up to 2 cores); blank and comment lines give nothing,
    bad lines a :class:`QueryAnswer` with ``error``. The answers come in
    groups: all that are ready before the next must be waited for."""
    number = 0
    for lines in batches:
        segment: list[tuple[int, str]] = []  # the query lines before the next update line
        for text in lines:
            number += 1
            if not is_update(text):
                segment.append((number, text))
                continue
            yield from _answer_segment(plan_map, planner, segment, workers, smooth)
            segment = []
            plan_map, answer = _apply_update(plan_map, planner, number, text)
            yield [answer]
        yield from _answer_segment(plan_map, planner, segment, workers, smooth)


def _apply_update(plan_map: PlanMap, planner: Planner, number: int, text: str) -> tuple[PlanMap, QueryAnswer]:
    """Line ``number``, an update: applied to ``planner``, and the map the
    next queries are checked on; or the line's error, the map as it was."""
    try:
        update = parse_update(text, plan_map)
        if plan_map.prob_map is not None:
            raise InputError("--cost FILE: a P read from a file cannot follow a changed map "
                             "(use --cost model, geometric or target)")
        record = update.apply(planner)
    except InputError as error:
        return plan_map, QueryAnswer(number, error=_one_line(error))
    return plan_map.changed_to(planner), QueryAnswer(number, update=record)


def _answer_segment(plan_map: PlanMap, planner: Planner, lines: list[tuple[int, str]], workers: int | None,
                    smooth: bool) -> Iterator[list[QueryAnswer]]:
    """The query lines of ``lines`` (no update among them) planned on both cores, in groups as they are ready."""
    if not lines:
        return
    entries: list[tuple[int, str | None]] = []  # per query line: its number, and what is wrong (None: to plan)
    starts, goals = [], []
    for number, text in lines:
        try:
            query = parse_query(text, world=plan_map.world)
            if query is None:
                continue
            start, goal = plan_map.cell("start", query[0], planner), plan_map.cell("goal", query[1], planner)
        except InputError as error:
            entries.append((number, _one_line(error)))
            continue
        entries.append((number, None))
        starts.append(start)
        goals.append(goal)
    chunks = planner.chunks(starts, goals, workers=workers) if starts else iter(())
    results: Iterator = iter(())  # of the chunk in hand
    group: list[QueryAnswer] = []
    for line, error in entries:
        if error is None:
            result = next(results, None)
            if result is None:  # hand over what is ready, then wait for the next chunk
                if group:
                    yield group
                    group = []
                results = iter(next(chunks))
                result = next(results)
            error = result.error
        if error is not None:
            group.append(QueryAnswer(line, error=error))
        else:
            group.append(QueryAnswer(line, PlanReport.of(result, plan_map, planner, smooth=smooth)))
    if group:
        yield group


def write_answers(groups: Iterable[list[QueryAnswer]], output_format: str = "json", *,
                  out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Write the groups of answers as they come (see the module doc), each
    group in one write and flushed (what is on stdout before a message on
    stderr is flushed before it); the exit status."""
    out = out or sys.stdout
    err = err or sys.stderr
    bad = no_path = False
    pending: list[str] = []

    def emit() -> None:  # the answers gathered so far, in one write
        out.write("".join(pending))
        out.flush()
        pending.clear()

    def say(message: str) -> None:  # on stderr, after the answers before it
        emit()
        err.write(f"vikpath: {message}\n")
        err.flush()

    try:
        for group in groups:
            for answer in group:
                if answer.update is not None:
                    if output_format == "json":
                        pending.append(strict_json.dumps({"line": answer.line, "update": answer.update}) + "\n")
                    else:
                        if "points" in answer.update:
                            pending.append(f"# line {answer.line}: updated {answer.update['points']} points\n")
                        else:
                            (x, y), (w, h) = answer.update["at"], answer.update["size"]
                            pending.append(f"# line {answer.line}: updated {w}x{h} at {x},{y}\n")
                    continue
                if answer.error is not None:
                    bad = True
                    if output_format == "json":
                        pending.append(strict_json.dumps({"line": answer.line, "error": answer.error}) + "\n")
                    else:
                        say(f"line {answer.line}: {answer.error}")
                        pending.append(f"# line {answer.line}\n")
                    continue
                report = answer.report
                found = report.result.found
                no_path = no_path or not found
                if output_format == "json":
                    pending.append(strict_json.dumps({"line": answer.line, **report.to_dict()}) + "\n")
                    continue
                if not found:
                    say(f"line {answer.line}: {NO_PATH}")
                block = [f"# line {answer.line}"]
                if found and output_format == "csv":
                    block.append(report.csv_header())
                block.extend(report.path_lines())
                pending.append("\n".join(block) + "\n")
            emit()
    except BrokenPipeError:
        # the reader went away (``| head``): stop quietly, and keep Python's
        # final flush of stdout from failing again
        with contextlib.suppress(AttributeError, OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), out.fileno())
    return EXIT_BAD_LINE if bad else EXIT_NO_PATH if no_path else EXIT_OK


@contextlib.contextmanager
def open_queries(spec: str) -> Iterator[BinaryIO]:
    """The query source: ``-`` for stdin (left open), else a file."""
    if spec == "-":
        yield sys.stdin.buffer
        return
    require_file(spec, "--queries")
    with Path(spec).open("rb") as handle:
        yield handle


def stream_queries(map_spec: str, queries: str, *, output_format: str = "json", cost: str = "model",
                   model: Path | None = None, w_h: float, w_o: float, w_s: float, connectivity: int,
                   invert: bool = False, threshold: int = 128, unknown: str | None = None,
                   world: bool = False, border: str = "free", workers: int | None = None,
                   max_memory: int | None = None, robot_radius: float | None = None, smooth: bool = False,
                   clearance: float | None = None, visible: str | None = None, live: bool = False,
                   out: TextIO | None = None, err: TextIO | None = None) -> int:
    """``vikpath plan MAP --queries FILE|-``: prepare the map and P once, answer
    every query line of ``queries`` on ``workers`` threads (default: up to 2
    cores); the exit status (see the module doc). ``live``: the learned P's
    parts kept from the start, for the update lines (Planner's ``live``).
    Errors before the first query (options, files, the map, P) are
    :class:`InputError` as for one query."""
    if output_format not in FORMATS:
        raise InputError(f"bad format {output_format!r}: expected json, csv or text")
    if map_spec == "-" and queries == "-":
        raise InputError("MAP and --queries cannot both be - (stdin): give one of them as a file")
    check_options(cost=cost, model=model, unknown=unknown, border=border)
    if workers is not None and workers < 1:
        raise InputError(f"bad --workers {workers}: expected a number of threads >= 1")
    with open_queries(queries) as source:
        plan_map = load_plan_map(map_spec, invert=invert, threshold=threshold, unknown=unknown, world=world,
                                 robot_radius=robot_radius, reach=clearance, visible=visible, cost=cost)
        planner = make_planner(plan_map, map_spec, cost=cost, model=model, w_h=w_h, w_o=w_o, w_s=w_s,
                               connectivity=connectivity, border=border, max_memory=max_memory, live=live)
        answers = answer_queries(plan_map, planner, read_batches(source), workers=workers, smooth=smooth)
        with contextlib.closing(answers):
            return write_answers(answers, output_format, out=out, err=err)
