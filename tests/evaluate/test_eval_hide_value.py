"""`vikpath eval --hide` refused with the value as typed (vikpath/evaluate/runner.py;
issue 29, item 6): one share is shown as one number, not as a pair."""

import pytest
from support import assert_bad_input, random_store
from typer.testing import CliRunner

from vikpath.cli.app import app

runner = CliRunner()


@pytest.mark.parametrize("hide, shown", [("1.5", "got 1.5"), ("0.2,1.5", "got 0.2,1.5")])
def test_hide_out_of_range_shows_the_value_as_typed(tmp_path, hide, shown):
    random_store(tmp_path / "maps.h5")
    result = runner.invoke(app, ["eval", str(tmp_path / "maps.h5"), "--planners", "astar", "--hide", hide, "--quiet"])
    assert_bad_input(result, f"--hide must be a share of the cells in [0, 1), or LOW,HIGH with LOW <= HIGH, {shown}")
    assert result.stderr.strip().endswith(shown)
