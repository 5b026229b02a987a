"""The query source of `vikpath plan --queries` (vikpath/commands/plan_stream.py;
issue 29, item 8): a folder is not a file of queries, and a UTF-8 byte order
mark before line 1 is not part of the line."""

import io
import json

import numpy as np
from support import OCCUPANCY, assert_bad_input, run

from vikpath.commands.plan_stream import read_batches


def test_a_folder_of_queries_is_a_folder(tmp_path):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    (tmp_path / "queries").mkdir()
    result = run(tmp_path / "map.npy", "--queries", tmp_path / "queries")
    assert_bad_input(result, f"vikpath: error: --queries: {tmp_path / 'queries'} is a folder, not a file")


def test_a_bom_before_line_1_is_not_part_of_it(tmp_path):
    np.save(tmp_path / "map.npy", OCCUPANCY)
    queries = tmp_path / "queries.txt"
    queries.write_bytes("\ufeff0,0,7,0\n0,5,7,5\n".encode())
    result = run(tmp_path / "map.npy", "--queries", queries)
    assert result.exit_code == 0, result.output
    answers = [json.loads(line) for line in result.stdout.splitlines()]
    assert [(answer["line"], answer["found"]) for answer in answers] == [(1, True), (2, True)]


def test_a_bom_alone_on_an_unended_line_and_later_boms():
    assert list(read_batches(io.BytesIO("\ufeff0,0,7,0".encode()))) == [["0,0,7,0"]]
    # only the first line's: a BOM later in the stream is not a mark but a bad character
    assert list(read_batches(io.BytesIO("\ufeff1,1\n\ufeff2,2\n".encode()))) == [["1,1", "\ufeff2,2"]]
