"""Option values refused where the command line parses them (vikpath/cli/options.py):
the option as typed, the value as typed, no Python names (issue 29, items 6 and 8)."""

import numpy as np
import pytest
from support import OCCUPANCY, assert_bad_input, run
from typer.testing import CliRunner

from vikpath.cli.app import app

runner = CliRunner()


@pytest.fixture
def npy(tmp_path):
    path = tmp_path / "map.npy"
    np.save(path, OCCUPANCY)
    return path


@pytest.mark.parametrize("option, value, message", [
    ("--w-o", "200000", "Invalid value for '--w-o': '200000' is not a weight in [0, 100000]"),
    ("--w-h", "-1", "Invalid value for '--w-h': '-1' is not a weight in [0, 100000]"),
    ("--w-s", "1e6", "Invalid value for '--w-s': '1e6' is not a weight in [0, 100000]"),
    ("--threshold", "300", "Invalid value for '--threshold': '300' is not a grey level in 0..255"),
    ("--render", "", "Invalid value for '--render': an empty path"),
])
def test_a_plan_option_out_of_range_is_named_as_typed(npy, option, value, message):
    result = run(npy, "--start", "0,0", "--goal", "7,0", option, value)
    assert_bad_input(result, message)
    assert "w_o" not in result.stderr and "threshold must" not in result.stderr


def test_probmap_threshold_is_named_as_typed(npy, tmp_path):
    result = runner.invoke(app, ["probmap", str(npy), "--out", str(tmp_path / "P.h5"), "--threshold", "256"])
    assert_bad_input(result, "Invalid value for '--threshold': '256' is not a grey level in 0..255")


def test_train_init_empty_is_an_empty_path(tmp_path):
    result = runner.invoke(app, ["train", str(tmp_path / "maps.h5"), "--out", str(tmp_path / "m.pt"), "--init", ""])
    assert_bad_input(result, "Invalid value for '--init': an empty path")
    assert "no such model file" not in result.stderr


def test_plan_planner_points_to_cost(npy):
    result = run(npy, "--start", "0,0", "--goal", "7,0", "--planner", "geometric")
    assert_bad_input(result, "No such option: --planner (vikpath plan picks its P with --cost, "
                             "e.g. --cost geometric")
    assert "--clearance" not in result.stderr
