"""Update lines in a --queries stream (vikpath/commands/plan_stream.py): the
map changes between queries, in order, and each query after an update
answers as `vikpath plan` on the changed map (issue 30)."""

import json

import numpy as np
import pytest
from support import OCCUPANCY, runner

from conftest import write_ros_map
from vikpath.cli.app import app


def _stream(map_path, lines, *extra):
    result = runner.invoke(app, ["plan", str(map_path), "--queries", "-", "--cost", "geometric", *map(str, extra)],
                           input="\n".join(lines) + "\n")
    return result, [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]


def _plan(map_path, start, goal, *extra):
    result = runner.invoke(app, ["plan", str(map_path), "--start", start, "--goal", goal, "--cost", "geometric",
                                 *map(str, extra)])
    return json.loads(result.stdout)


def _without_timings(answer):
    answer = dict(answer)
    answer.pop("line", None)
    answer.pop("latency_ms", None)
    answer["metrics"] = {k: v for k, v in answer["metrics"].items() if not k.endswith("_ms")}
    return answer


def test_a_door_closing_on_the_path_and_opening_again(tmp_path):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    closed = OCCUPANCY.copy()
    closed[5, 3] = 1
    np.save(tmp_path / "closed.npy", closed)
    wider = OCCUPANCY.copy()
    wider[2, 3] = 0
    np.save(tmp_path / "wider.npy", wider)
    np.save(tmp_path / "gap.npy", np.zeros((1, 1), dtype=np.uint8))
    result, answers = _stream(tmp_path / "map.npy", [
        "0,0,7,0",
        '{"update": {"at": [3, 5], "cells": [[1]]}}',  # the only gap closes
        "0,0,7,0",
        '{"update": {"at": [3, 2], "file": "GAP"}}'.replace("GAP", str(tmp_path / "gap.npy")),  # another opens
        "0,0,7,0",
    ])
    assert result.exit_code == 1, result.output  # a query found no path
    assert answers[1]["update"] == {"at": [3, 5], "size": [1, 1], "changed": [5, 6, 3, 4]}
    assert answers[3]["update"]["changed"] == [2, 3, 3, 4]
    assert _without_timings(answers[0]) == _without_timings(_plan(tmp_path / "map.npy", "0,0", "7,0"))
    assert answers[2]["found"] is False
    closed[2, 3] = 0
    np.save(tmp_path / "now.npy", closed)
    assert _without_timings(answers[4]) == _without_timings(_plan(tmp_path / "now.npy", "0,0", "7,0"))
    assert [3, 2] in answers[4]["path"]


def test_updates_in_metres_and_with_a_mask_on_a_ros_map(tmp_path):
    image = np.full((20, 30), 254, dtype=np.uint8)
    image[0:16, 12] = 0
    image[4:8, 20:26] = 205
    yaml = write_ros_map(tmp_path, image, resolution=0.1)
    # at 1.25,0.35 m: the cell under it is column 12, row 16 (rows run down the image)
    result, answers = _stream(yaml, ["0.05,1.95,2.95,1.95",
                                     '{"update": {"at": [1.25, 0.35], "cells": [[1], [1], [1], [1]]}}',
                                     "0.05,1.95,2.95,1.95"], "--world")
    assert answers[1]["update"]["at"] == [12, 16] and answers[1]["update"]["changed"] == [16, 20, 12, 13]
    assert answers[0]["found"] and not answers[2]["found"]
    result, answers = _stream(yaml, ['{"update": {"at": [20, 4], "cells": [[0, 0], [0, 0]], '
                                     '"visible": [[1, 1], [1, 1]]}}', "0,19,29,19"], "--unknown", "infer",
                              "--cost", "model")
    assert answers[0]["update"]["changed"] == [4, 6, 20, 22], result.output
    assert answers[1]["settings"]["observed"]["unknown_cells"] == 24 - 4


@pytest.mark.parametrize("line, words", [
    ("{not json", "an update line must be one JSON object"),
    ('{"update": {"at": [1, 1], "cells": [[1]]}, "more": 1}', 'an update line is {"update"'),
    ('{"update": {"at": [1, 1], "cells": [[1]], "colour": 3}}', "unknown key 'colour'"),
    ('{"update": {"at": [1], "cells": [[1]]}}', '"at" must be [x, y] (cells)'),
    ('{"update": {"at": [1, 1]}}', 'give one of "cells"'),
    ('{"update": {"at": [1, 1], "cells": [[1], [1, 0]]}}', "differ in length"),
    ('{"update": {"at": [1, 1], "cells": [[2]]}}', "holds only 0 and 1"),
    ('{"update": {"at": [1, 1], "cells": [[NaN]]}}', "NaN is not a JSON number"),
    ('{"update": {"at": [1.5, 1], "cells": [[1]]}}', "must be a cell: two integers"),
    ('{"update": {"at": [7, 1], "cells": [[1, 1]]}}', "does not fit the 8x6 map"),
    ('{"update": {"at": [1, 1], "cells": [[1]], "visible": [[1, 1]]}}', "visible is 2x1, the patch 1x1"),
    ('{"update": {"at": [1, 1], "file": "missing.png"}}', "no such file"),
    ('{"update": {"points": []}}', '"points" must be a non-empty list'),
    ('{"update": {"points": [[1, 1, 1]], "at": [1, 1]}}', '"points" stands alone'),
    ('{"update": {"points": [[1, 1, 1], [2, 2, 1, 1]]}}', "each point is [x, y, value]"),
    ('{"update": {"points": [[1, 1, 2]]}}', "point 0: value must be 0 or 1"),
    ('{"update": {"points": [[1, 1, 1, 0.5]]}}', "point 0: value and seen must be 0 or 1"),
    ('{"update": {"points": [[1, 1, 1], [1.5, 1, 1]]}}', "point 1 at 1.5,1 must be a cell"),
    ('{"update": {"points": [[8, 0, 1]]}}', "point 0 at 8,0 is off the 8x6 map"),
    ('{"update": {"points": [["a", 0, 1]]}}', "point 0: x, y must be numbers"),
])
def test_a_bad_update_line_gets_its_error_and_the_stream_goes_on(tmp_path, line, words):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    result, answers = _stream(tmp_path / "map.npy", [line, "0,0,7,0"])
    assert result.exit_code == 2
    assert answers[0]["line"] == 1 and words in answers[0]["error"], answers[0]
    assert answers[1]["found"] is True and [3, 5] in answers[1]["path"]  # on the map as it was


def test_a_p_from_a_file_cannot_follow_a_changed_map(tmp_path):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    np.save(tmp_path / "P.npy", np.zeros(OCCUPANCY.shape))
    result = runner.invoke(app, ["plan", str(tmp_path / "map.npy"), "--queries", "-", "--cost", str(tmp_path / "P.npy")],
                           input='{"update": {"at": [1, 1], "cells": [[1]]}}\n')
    assert "a P read from a file cannot follow a changed map" in json.loads(result.stdout)["error"]


def test_csv_and_text_streams_say_the_update(tmp_path):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    result = runner.invoke(app, ["plan", str(tmp_path / "map.npy"), "--queries", "-", "--cost", "geometric",
                                 "--format", "text"], input='{"update": {"at": [3, 5], "cells": [[1]]}}\n')
    assert result.stdout == "# line 1: updated 1x1 at 3,5\n"


def test_live_streams_answer_as_plain_ones_with_the_learned_p(tmp_path, monkeypatch):
    """--live: the learned P's parts from the start (the first update makes
    no P again), the same answers as a stream without it; refused without
    --queries."""
    from vikpath.planning import planner as planner_module

    rng = np.random.default_rng(4)
    occupancy = (rng.random((40, 120)) < 0.15).astype(np.uint8)
    occupancy[0, 0] = occupancy[39, 119] = 0
    np.save(tmp_path / "map.npy", occupancy)
    lines = ["0,0,119,39", '{"update": {"at": [60, 10], "cells": [[1, 1], [1, 1]]}}', "0,0,119,39"]

    def stream(*extra):
        result = runner.invoke(app, ["plan", str(tmp_path / "map.npy"), "--queries", "-", *extra],
                               input="\n".join(lines) + "\n")
        return result, [_without_timings(json.loads(line)) if "update" not in line else json.loads(line)
                        for line in result.stdout.splitlines() if line.startswith("{")]

    plain_result, plain = stream()
    made = []
    real = planner_module.learned_field
    monkeypatch.setattr(planner_module, "learned_field", lambda *a, **k: made.append(1) or real(*a, **k))
    monkeypatch.setattr(planner_module, "learned_prob_map", lambda *a, **k: pytest.fail("P made without its parts"))
    live_result, live = stream("--live")
    assert plain_result.exit_code == live_result.exit_code and live == plain
    assert made == [1]  # once, making the planner: the update refreshed it in part
    refused = runner.invoke(app, ["plan", str(tmp_path / "map.npy"), "--start", "0,0", "--goal", "3,3", "--live"])
    assert refused.exit_code == 2 and "--live" in refused.output and "needs --queries" in refused.output


def test_points_change_single_cells_as_a_rectangle_would(tmp_path):
    """{"update": {"points": ...}}: the same answers as the rectangle that
    holds them (a cell given twice takes its last value), in cells and in
    metres with a mask on a ROS map; text streams say how many."""
    np.save(tmp_path / "map.npy", OCCUPANCY)
    _, by_points = _stream(tmp_path / "map.npy", [
        '{"update": {"points": [[3, 5, 0], [3, 5, 1], [4, 0, 1]]}}', "0,0,7,0"])
    rect = OCCUPANCY[0:6, 3:5].copy()
    rect[5, 0], rect[0, 1] = 1, 1
    _, by_rect = _stream(tmp_path / "map.npy", [
        '{"update": {"at": [3, 0], "cells": ROWS}}'.replace("ROWS", json.dumps(rect.tolist())), "0,0,7,0"])
    assert by_points[0]["update"] == {"points": 3, "changed": by_rect[0]["update"]["changed"]}
    assert _without_timings(by_points[1]) == _without_timings(by_rect[1])
    text = runner.invoke(app, ["plan", str(tmp_path / "map.npy"), "--queries", "-", "--cost", "geometric",
                               "--format", "text"], input='{"update": {"points": [[3, 5, 1], [4, 0, 1]]}}\n')
    assert text.stdout == "# line 1: updated 2 points\n"
    image = np.full((20, 30), 254, dtype=np.uint8)
    image[4:8, 20:26] = 205
    yaml = write_ros_map(tmp_path, image, resolution=0.1)
    # 2.05,1.55 m is column 20, row 4: an unknown cell seen free
    _, answers = _stream(yaml, ['{"update": {"points": [[2.05, 1.55, 0, 1]]}}', "0.05,0.05,2.95,0.05"], "--world",
                         "--unknown", "infer", "--cost", "model")
    assert answers[0]["update"]["changed"] == [4, 5, 20, 21]
    assert answers[1]["settings"]["observed"]["unknown_cells"] == 24 - 1
