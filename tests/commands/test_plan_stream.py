"""`vikpath plan MAP --queries FILE|-`: a stream of queries on one map.

Streamed answers against one `vikpath plan` call per query, line numbers,
bad lines, exit codes, the co-process use (an answer before stdin closes),
csv/text blocks, --world, and the option errors."""

import io
import json
import os
import select
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from support import OCCUPANCY, assert_bad_input, run
from typer.testing import CliRunner

from vikpath.cli.app import app
from vikpath.commands.plan_stream import parse_query, read_batches
from vikpath.core.errors import InputError
from vikpath.data.synthetic import SYNTHETIC_KINDS, synthetic_map
from vikpath.model.inference import BUNDLED_MODEL_NAME

REPO = Path(__file__).resolve().parents[2]
runner = CliRunner()

#: What differs between two runs of the same query: the clocks.
LATENCY_KEYS = ("latency_ms",)
LATENCY_METRICS = ("search_latency_ms", "prob_map_ms")


def stream(map_path, text, *args, queries="-"):
    """``vikpath plan MAP --queries - ...`` on ``text``, geometric P unless a --cost is named."""
    args = list(map(str, args))
    if "--cost" not in args and "--model" not in args:
        args += ["--cost", "geometric"]
    return runner.invoke(app, ["plan", str(map_path), "--queries", str(queries), *args], input=text)


def json_lines(result):
    return [json.loads(line) for line in result.stdout.splitlines()]


def without_clocks(answer):
    answer = {k: v for k, v in answer.items() if k not in LATENCY_KEYS and k != "line"}
    answer["metrics"] = {k: v for k, v in answer["metrics"].items() if k not in LATENCY_METRICS}
    return answer


def single(map_path, start, goal, *args):
    """One `vikpath plan` call: (exit code, the JSON)."""
    result = run(map_path, "--start", start, "--goal", goal, *args)
    assert result.exit_code in (0, 1), result.output
    return result.exit_code, json.loads(result.stdout)


@pytest.fixture
def small_map(tmp_path):
    """OCCUPANCY (a 6x8 map, wall in column 3 open at the bottom) with cell
    (6, 3) walled in: a goal no path reaches."""
    occupancy = OCCUPANCY.copy()
    occupancy[2:5, 5:8] = 1
    occupancy[3, 6] = 0
    path = tmp_path / "small.npy"
    np.save(path, occupancy)
    return path


def random_maps(tmp_path, count=3, side=24, seed=7):
    rng = np.random.default_rng(seed)
    for index in range(count):
        occupancy = synthetic_map(SYNTHETIC_KINDS[index % len(SYNTHETIC_KINDS)], side, side, rng=rng)
        occupancy[0:3, 0:3] = 1
        occupancy[1, 1] = 0  # a free cell no path reaches
        path = tmp_path / f"random{index}.npy"
        np.save(path, occupancy)
        free = np.argwhere(occupancy == 0)[:, ::-1]  # (x, y)
        pairs = [free[rng.integers(len(free), size=2)] for _ in range(9)] + [(np.array([1, 1]), free[-1])]
        yield path, [(f"{s[0]},{s[1]}", f"{g[0]},{g[1]}") for s, g in pairs]


# --- the answers are those of one plan call per query ------------------------------------

@pytest.mark.parametrize("options", [[], ["--connectivity", "8", "--w-s", "0.5"], ["--cost", "target"]])
def test_streamed_answers_equal_one_plan_per_query(tmp_path, options):
    for map_path, queries in random_maps(tmp_path):
        text = "".join(f"{s},{g}\n" for s, g in queries)
        result = stream(map_path, text, *options)
        answers = json_lines(result)
        assert [a["line"] for a in answers] == list(range(1, len(queries) + 1))
        codes = []
        for answer, (start, goal) in zip(answers, queries):
            code, expected = single(map_path, start, goal, *options)
            codes.append(code)
            assert without_clocks(answer) == without_clocks(expected), (map_path, start, goal)
            assert answer["latency_ms"] >= 0 and answer["metrics"]["search_latency_ms"] >= 0
        assert codes[-1] == 1 and answers[-1]["found"] is False  # from the walled-in cell
        assert result.exit_code == 1


def test_streamed_answers_with_the_bundled_model(tmp_path):
    map_path, queries = next(random_maps(tmp_path, count=1, side=32, seed=3))
    queries = queries[:3]
    answers = json_lines(stream(map_path, "".join(f"{s},{g}\n" for s, g in queries), "--cost", "model"))
    assert answers[0]["settings"]["cost"].startswith(f"model {BUNDLED_MODEL_NAME}")
    for answer, (start, goal) in zip(answers, queries):
        _, expected = single(map_path, start, goal, "--cost", "model")
        assert without_clocks(answer) == without_clocks(expected)


def test_a_query_file_equals_stdin(small_map, tmp_path):
    text = "0,0,7,0\n0,5,2,0\n"
    (tmp_path / "q.txt").write_text(text)
    from_file = stream(small_map, None, queries=tmp_path / "q.txt")
    from_stdin = stream(small_map, text)
    assert from_file.exit_code == from_stdin.exit_code == 0
    assert ([without_clocks(a) for a in json_lines(from_file)]
            == [without_clocks(a) for a in json_lines(from_stdin)])


# --- lines ------------------------------------------------------------------------------

class Arrivals:
    """A query source whose data arrives in the given pieces, one a read."""

    def __init__(self, *pieces: bytes):
        self.pieces = list(pieces)

    def read1(self, size: int) -> bytes:
        assert size > 0
        return self.pieces.pop(0) if self.pieces else b""


def test_each_read_is_a_batch_of_its_complete_lines():
    e_acute = "\u00e9".encode()
    arrivals = Arrivals(b"1,2,3,4\n5,6", b",7,8\r\n", b"9,9,9,", b"9", b"\n\n# x", e_acute[:1],
                        e_acute[1:] + b"\nlast")
    assert list(read_batches(arrivals)) == [
        ["1,2,3,4"], ["5,6,7,8"], ["9,9,9,9", ""], ["# x\u00e9"], ["last"]]
    assert list(read_batches(Arrivals())) == []
    assert list(read_batches(Arrivals(b"\xff,1\n"))) == [["\ufffd,1"]]


@given(st.binary(max_size=200).map(lambda b: b.replace(b"\x00", b"\n")), st.lists(st.integers(0, 200)))
def test_batches_hold_the_lines_whatever_the_reads(payload, cuts):
    # reference: the lines as a binary readline loop gives them (the stream's
    # reader before batches); the reads, cut anywhere, change only the batches
    edges = sorted({0, len(payload), *(c for c in cuts if c < len(payload))})
    pieces = [payload[a:b] for a, b in zip(edges, edges[1:])]
    expected = [line.decode("utf-8", "replace").rstrip("\r\n") for line in io.BytesIO(payload).readlines()]
    batches = list(read_batches(Arrivals(*pieces)))
    assert [line for batch in batches for line in batch] == expected
    assert all(batches)  # no empty batch
    assert len(batches) <= len(pieces) + 1  # a last line with no newline comes at the end


def test_many_queries_on_both_threads_equal_one_thread(tmp_path):
    # more queries than one chunk holds, with bad lines among them
    map_path, queries = next(random_maps(tmp_path, count=1, side=32, seed=5))
    rng = np.random.default_rng(5)
    lines = [f"{s},{g}" for s, g in queries] * 30
    # 2**63 + 1 beside a negative number: numpy would hold both only as float64, rounded
    bad = ["0,0,7", "-1,0,3,3", "9223372036854775809,0,3,3", "# note"] * 3
    for index, line in zip(rng.choice(len(lines), len(bad), replace=False), bad):
        lines[index] = line
    text = "\n".join(lines) + "\n"
    (tmp_path / "q.txt").write_text(text)
    two = stream(map_path, None, "--workers", "2", queries=tmp_path / "q.txt")
    one = stream(map_path, text, "--workers", "1")
    assert two.exit_code == one.exit_code == 2
    assert [without_clocks(a) if "error" not in a else a for a in json_lines(two)] == \
           [without_clocks(a) if "error" not in a else a for a in json_lines(one)]
    numbers = [a["line"] for a in json_lines(two)]
    assert numbers == [i + 1 for i, line in enumerate(lines) if line != "# note"]
    errors = {a["error"] for a in json_lines(two) if "error" in a}
    assert errors == {"expected 4 comma-separated values sx,sy,gx,gy, got 3",
                      "start (-1, 0) is outside the 32x32 map (x in 0..31, y in 0..31)",
                      "bad sx '9223372036854775809': more than 18 digits; expected sx,sy,gx,gy as integers (cells)"}


def test_comments_and_blank_lines_are_skipped_with_true_line_numbers(small_map):
    text = ("# sx,sy,gx,gy\n"
            "\n"
            "0,0,7,0\n"
            "   # indented comment\n"
            "   \t\n"
            " 0 , 5 ,2,0   # spaces and a trailing comment\r\n"
            "#0,0,1,1\n"
            "+0,0,-0,5")  # no newline at the end
    result = stream(small_map, text)
    assert result.exit_code == 0, result.output
    answers = json_lines(result)
    assert [a["line"] for a in answers] == [3, 6, 8]
    assert answers[0]["path"][0] == [0, 0] and answers[0]["path"][-1] == [7, 0]
    assert answers[1]["path"][0] == [0, 5] and answers[1]["path"][-1] == [2, 0]
    assert answers[2]["path"][-1] == [0, 5]
    assert list(answers[0])[:2] == ["line", "found"]


def test_each_kind_of_bad_line_is_reported_and_the_rest_answered(small_map):
    lines = ["0,0,7,0",          # 1 good
             "0,0,7",            # 2 three values
             "0,0,7,0,1",        # 3 five values
             "0,,7,0",           # 4 an empty value
             "0,a,7,0",          # 5 not a number
             "0,0,7.0,0",        # 6 not an integer
             "1_0,0,7,0",        # 7 Python's digit separator: not accepted
             "8,0,7,0",          # 8 start outside
             "0,0,7,-1",         # 9 goal outside
             "3,0,7,0",          # 10 start on an obstacle
             "0,0,3,2",          # 11 goal on an obstacle
             "0,5,2,0",          # 12 good
             "0,0,7,\u00e9\u00e9"]  # 13 not ASCII digits
    result = stream(small_map, "\n".join(lines) + "\n")
    assert result.exit_code == 2
    answers = json_lines(result)
    assert [a["line"] for a in answers] == list(range(1, 14))
    errors = {a["line"]: a["error"] for a in answers if "error" in a}
    assert sorted(errors) == list(range(2, 12)) + [13]
    for answer in answers:
        if "error" in answer:
            assert set(answer) == {"line", "error"} and "\n" not in answer["error"]
    assert "expected 4 comma-separated values sx,sy,gx,gy, got 3" in errors[2]
    assert "got 5" in errors[3]
    assert "bad sy ''" in errors[4]
    assert "bad sy 'a'" in errors[5] and "integers" in errors[5]
    assert "bad gx '7.0'" in errors[6]
    assert "bad sx '1_0'" in errors[7]
    assert errors[8] == "start (8, 0) is outside the 8x6 map (x in 0..7, y in 0..5)"
    assert errors[9].startswith("goal (7, -1) is outside the 8x6 map")
    assert errors[10] == "start (3, 0) is on an obstacle"
    assert errors[11] == "goal (3, 2) is on an obstacle"
    assert "bad gy" in errors[13]
    assert answers[0]["found"] and answers[11]["found"]


def test_bytes_that_are_not_utf8_make_a_bad_line(small_map, tmp_path):
    (tmp_path / "q.txt").write_bytes(b"0,0,7,0\n0,0,7,\xff\n0,5,2,0\n")
    result = stream(small_map, None, queries=tmp_path / "q.txt")
    answers = json_lines(result)
    assert result.exit_code == 2 and [a["line"] for a in answers] == [1, 2, 3]
    assert "bad gy" in answers[1]["error"] and answers[2]["found"]


def test_parse_query():
    assert parse_query("1,2,3,4") == ((1, 2), (3, 4))
    assert parse_query("\t#") is None
    assert parse_query("1.5, -2, 3e0, 4 # m", world=True) == ((1.5, -2.0), (3.0, 4.0))
    for text, world in (("1,2,3", False), ("1,2,3,x", False), ("1,2,3,nan", True), ("1,2,3,inf", True)):
        with pytest.raises(InputError):
            parse_query(text, world=world)


# --- exit codes ---------------------------------------------------------------------------

@pytest.mark.parametrize("text, code", [
    ("0,0,7,0\n0,5,2,0\n", 0),
    ("", 0),
    ("# nothing to do\n\n", 0),
    ("0,0,7,0\n0,0,6,3\n0,5,2,0\n", 1),          # (6, 3) is walled in
    ("0,0,7,0\n3,0,7,0\n", 2),                   # a bad line
    ("0,0,6,3\n3,0,7,0\n0,0,7,0\n", 2),          # a bad line wins over no path
])
def test_exit_codes(small_map, text, code):
    result = stream(small_map, text)
    assert result.exit_code == code, result.output
    assert result.stderr == ""


def test_no_path_answer_is_the_json_of_a_single_plan(small_map):
    result = stream(small_map, "0,0,6,3\n")
    (answer,) = json_lines(result)
    _, expected = single(small_map, "0,0", "6,3")
    assert answer["found"] is False and answer["path"] is None
    assert without_clocks(answer) == without_clocks(expected)


# --- a co-process -------------------------------------------------------------------------

def read_line_within(stream_, seconds):
    """One line from a pipe, or fail after ``seconds`` (never hangs the suite)."""
    ready, _, _ = select.select([stream_], [], [], seconds)
    assert ready, f"no answer within {seconds} s"
    return stream_.readline()


def test_each_answer_comes_before_stdin_is_closed(small_map):
    """Each answer is flushed: with stdout a pipe, Python buffers it by
    blocks unless told otherwise (PYTHONUNBUFFERED is taken out for that)."""
    env = {key: value for key, value in os.environ.items() if key != "PYTHONUNBUFFERED"}
    process = subprocess.Popen(
        [sys.executable, "-m", "vikpath.cli", "plan", str(small_map), "--queries", "-", "--cost", "geometric"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO,
        env={**env, "PYTHONPATH": str(REPO)})
    try:
        process.stdin.write(b"0,0,7,0\n")
        process.stdin.flush()
        first = json.loads(read_line_within(process.stdout, 120))
        assert first["line"] == 1 and first["path"][-1] == [7, 0]
        assert process.poll() is None  # still waiting for more
        process.stdin.write(b"# a comment, then a bad line and a good one\n3,0,7,0\n")
        process.stdin.flush()
        assert json.loads(read_line_within(process.stdout, 30)) == {
            "line": 3, "error": "start (3, 0) is on an obstacle"}
        time.sleep(0.05)
        process.stdin.write(b"0,5,2,0\n")
        process.stdin.flush()
        third = json.loads(read_line_within(process.stdout, 30))
        assert third["line"] == 4 and third["found"]
        process.stdin.close()
        assert process.wait(timeout=30) == 2
        assert process.stdout.read() == b""
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()


# --- csv and text -------------------------------------------------------------------------

@pytest.mark.parametrize("output_format", ["csv", "text"])
def test_csv_and_text_blocks(small_map, output_format):
    text = "0,0,7,0\n# comment\n3,0,7,0\n0,0,6,3\n0,5,2,0\n"
    result = stream(small_map, text, "--format", output_format)
    assert result.exit_code == 2
    assert result.stderr.splitlines() == ["vikpath: line 3: start (3, 0) is on an obstacle",
                                          "vikpath: line 4: no path between start and goal"]
    blocks, current = {}, None
    for line in result.stdout.splitlines():
        if line.startswith("# line "):
            current = int(line.split()[-1])
            blocks[current] = []
        else:
            blocks[current].append(line)
    assert list(blocks) == [1, 3, 4, 5]
    assert blocks[3] == blocks[4] == []
    for number, (start, goal) in ((1, ("0,0", "7,0")), (5, ("0,5", "2,0"))):
        single_run = run(small_map, "--start", start, "--goal", goal, "--format", output_format)
        assert blocks[number] == single_run.stdout.splitlines()
        assert (blocks[number][0] == "x,y") == (output_format == "csv")


# --- metres on a ROS map ------------------------------------------------------------------

def test_world_queries_on_a_ros_map(tmp_path):
    from support import write_map_yaml as write_ros_map

    pixels = np.full((5, 8), 254, dtype=np.uint8)
    pixels[0:4, 3] = 0                       # a wall open at the bottom row
    pixels[4, 6] = 205                       # unknown
    yaml_path = write_ros_map(tmp_path, pixels=pixels, free_thresh=0.196, origin=(-1.0, 2.0, 0.0))
    queries = [("-0.975,2.225", "-0.625,2.225"), ("-0.975,2.025", "-0.925,2.225")]
    text = ("# metres\n" + "\n".join(f"{s},{g}" for s, g in queries)
            + "\n-0.975,2.225,-0.675,2.025\n5,2.1,-0.625,2.225\n0,0,1\n")
    result = stream(yaml_path, text, "--world")
    answers = json_lines(result)
    assert result.exit_code == 2
    assert [a["line"] for a in answers] == [2, 3, 4, 5, 6]
    for answer, (start, goal) in zip(answers, queries):
        _, expected = single(yaml_path, start, goal, "--world")
        assert without_clocks(answer) == without_clocks(expected)
        assert answer["path_world"] and answer["settings"]["unknown"] == "obstacle"
    assert answers[2]["error"].startswith("goal -0.675,2.025 m (cell 6,4) is on a cell not known to be free")
    assert answers[3]["error"].startswith("start 5,2.1 m is outside the map")
    assert "expected 4 comma-separated values" in answers[4]["error"]
    csv = stream(yaml_path, "-0.975,2.225,-0.625,2.225\n", "--world", "--format", "csv")
    lines = csv.stdout.splitlines()
    assert lines[:3] == ["# line 1", "x,y", "-0.975,2.225"]
    cells = stream(yaml_path, "0,0,7,0\n")  # without --world: cells, no path_world
    assert json_lines(cells)[0]["found"] and "path_world" not in json_lines(cells)[0]


def test_world_errors_before_any_query(tmp_path, small_map):
    from support import write_map_yaml as write_ros_map

    turned = write_ros_map(tmp_path, "turned", origin=(0.0, 0.0, 0.5))
    assert_bad_input(stream(turned, "0.7,0.1,0.75,0.1\n", "--world"), "origin yaw 0.5 rad is not supported")
    assert_bad_input(stream(small_map, "0,0,1,1\n", "--world"), "--world needs a ROS map")


# --- option errors ------------------------------------------------------------------------

@pytest.mark.parametrize("args, fragments", [
    (["--start", "0,0"], ["--queries", "--start/--goal"]),
    (["--goal", "7,0"], ["--queries", "--start/--goal"]),
    (["--start", "0,0", "--goal", "7,0"], ["--queries", "--start/--goal"]),
    (["--render", "out.png"], ["--render", "--queries"]),
    (["--model", "m.pt", "--cost", "geometric"], ["--model needs --cost model"]),
    (["--workers", "0"], ["--workers 0", ">= 1"]),
])
def test_option_errors(small_map, args, fragments):
    result = stream(small_map, "0,0,7,0\n", *args)
    assert_bad_input(result, *fragments)
    assert result.stdout == ""


def test_file_errors(small_map, tmp_path):
    assert_bad_input(stream(small_map, None, queries=tmp_path / "none.txt"),
                     "--queries: no such file", "none.txt")
    assert_bad_input(stream(tmp_path / "none.npy", "0,0,7,0\n"), "no such file", "none.npy")
    assert_bad_input(runner.invoke(app, ["plan", "-", "--queries", "-", "--cost", "geometric"], input=""),
                     "MAP and --queries cannot both be -")


def test_workers_need_queries(small_map):
    result = runner.invoke(app, ["plan", str(small_map), "--start", "0,0", "--goal", "7,0", "--workers", "2"])
    assert_bad_input(result, "--workers", "needs --queries")


def test_start_and_goal_are_still_required_without_queries(small_map):
    for args, missing in ((["--goal", "7,0"], "--start"), (["--start", "0,0"], "--goal"), ([], "--start")):
        result = runner.invoke(app, ["plan", str(small_map), "--cost", "geometric", *args])
        assert result.exit_code == 2
        assert f"Missing option '{missing}'" in result.output
