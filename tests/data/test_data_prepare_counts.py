"""`vikpath prepare --maps` that no count of originals divides (vikpath/data/builders.py
copies_per_original; issue 29, item 8): the refusal names --originals where it applies."""

from support import assert_bad_input
from typer.testing import CliRunner

from vikpath.cli.app import app

runner = CliRunner()


def prepare(tmp_path, *args):
    return runner.invoke(app, ["prepare", "synthetic", "--out", str(tmp_path / "s.h5"), "--quiet", *args])


def test_maps_not_a_multiple_of_the_default_originals_names_originals(tmp_path):
    assert_bad_input(prepare(tmp_path, "--maps", "200"),
                     "--maps 200 is not a multiple of the 1000 originals (the default of --originals); every "
                     "original gets the same number of copies: give --originals too, e.g. --originals 200")


def test_maps_not_a_multiple_of_the_originals_given(tmp_path):
    assert_bad_input(prepare(tmp_path, "--maps", "30", "--originals", "20"),
                     "--maps 30 is not a multiple of --originals 20; every original gets the same number of "
                     "copies: e.g. --originals 10")
