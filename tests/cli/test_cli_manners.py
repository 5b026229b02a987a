"""What a shell user meets first: help, version, exit codes."""

import subprocess
import sys

import pytest
import typer
from typer.testing import CliRunner

import vikpath
from vikpath.baselines.planners import PLANNERS
from vikpath.cli.app import PAPER_TABLES, PLANNER_NAMES, app
from vikpath.evaluate.paper import ALL_TABLES

runner = CliRunner()


@pytest.mark.parametrize("arguments", [[], ["-h"], ["--help"]])
def test_bare_command_and_help_print_the_usage_and_succeed(arguments):
    result = runner.invoke(app, arguments, prog_name="vikpath")
    assert result.exit_code == 0
    assert "Usage: vikpath" in result.output and "plan" in result.output


def test_version():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and result.output.strip() == f"vikpath {vikpath.core.version.__version__}"


def test_version_from_the_installed_script():
    done = subprocess.run([sys.executable, "-m", "vikpath.cli", "--version"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == f"vikpath {vikpath.core.version.__version__}"


@pytest.mark.parametrize("command", ["plan", "eval", "probmap", "prepare", "train", "inspect"])
def test_every_command_takes_short_help(command):
    result = runner.invoke(app, [command, "-h"])
    assert result.exit_code == 0 and "Usage: " in result.output


def _help_texts(command: str) -> str:
    """The command's own help and every option's, unwrapped."""
    click_command = typer.main.get_command(app).commands[command]
    texts = [click_command.help or ""] + [getattr(param, "help", None) or "" for param in click_command.params]
    return " ".join(" ".join(texts).split())


def test_plan_help_states_exit_codes_and_map_conventions():
    text = _help_texts("plan")
    for phrase in ("Exit codes: 0 a path was found; 1 no path", "2 bad input", "dark pixels are obstacles",
                   "1 = obstacle", "maps.npy:INDEX", "x = column", "origin top-left"):
        assert phrase in text
    assert "Exit codes" in runner.invoke(app, ["plan", "-h"]).output


def test_eval_help_lists_every_planner_and_paper_table():
    assert PLANNER_NAMES == tuple(PLANNERS)
    assert PAPER_TABLES == tuple(ALL_TABLES)
    text = _help_texts("eval")
    for name in PLANNERS:
        assert name in text
    assert "beside ours: " + ", ".join(ALL_TABLES) + "." in text  # the whole list, not "..."
