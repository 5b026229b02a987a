"""Every subcommand's --help shows an example, and the examples run: in
order, in a folder with the example maps, each using what the one before
wrote (issue 29 #15)."""

import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from vikpath.cli.app import app

REPO = Path(__file__).resolve().parents[2]
ORDER = ["prepare", "inspect", "train", "probmap", "eval", "plan", "reconstruction", "train-baseline"]
NEEDS_TORCH = {"train", "reconstruction", "train-baseline"}


def _examples() -> dict[str, list[str]]:
    """``{command: [its example lines, without the '$ ']}`` from the help texts."""
    found = {}
    for command in app.registered_commands:
        name = command.name or command.callback.__name__
        lines = [line.strip()[2:] for line in (command.callback.__doc__ or "").splitlines()
                 if line.strip().startswith("$ vikpath ")]
        found[name] = lines
    return found


def test_every_subcommand_shows_an_example():
    examples = _examples()
    assert sorted(examples) == sorted(ORDER)
    for name, lines in examples.items():
        assert lines, f"vikpath {name} --help has no example"
        assert all(shlex.split(line)[:2] == ["vikpath", name] for line in lines), lines
        assert all(len(line) + 3 <= 80 for line in lines), "an example wider than the help wraps"


def test_the_examples_run_one_after_another(tmp_path):
    try:
        import torch  # noqa: F401
        have_torch = True
    except ImportError:
        have_torch = False
    shutil.copytree(REPO / "examples", tmp_path / "examples")
    vikpath = [sys.executable, "-m", "vikpath.cli"]
    examples = _examples()
    for name in ORDER:
        if name in NEEDS_TORCH and not have_torch:
            continue
        for line in examples[name]:
            done = subprocess.run(vikpath + shlex.split(line)[1:], cwd=tmp_path, capture_output=True,
                                  text=True, timeout=600)
            assert done.returncode == 0, f"{line}\n{done.stderr}"
            assert "Traceback" not in done.stderr, done.stderr
    if not have_torch:
        pytest.skip("torch is not installed: the train, reconstruction and train-baseline examples did not run")
