"""Planning, probmap and eval on the CPU never import torch; the commands
that need it say so in one line when it is absent.

Each check runs in a fresh interpreter (this test process has torch loaded
already) and calls the command line's entry point in-process there, so
``sys.modules`` afterwards shows everything the command imported."""

import json
import subprocess
import sys
import textwrap

import pytest
from support import random_store

from vikpath.io.store import write_map_store
from vikpath.model.inference import BUNDLED_MODEL_NAME

REPO_EXAMPLE = "examples/forest_64.png"


def run_cli_in_child(args: list[str], *, block_torch: bool = False, cwd=None) -> dict:
    """Run ``vikpath ARGS`` in a new interpreter; its exit code, stderr, and
    whether torch was imported."""
    script = textwrap.dedent(f"""
        import json, sys
        if {block_torch!r}:
            sys.modules["torch"] = None          # as if torch were not installed
        from vikpath.cli.app import main
        sys.argv = ["vikpath"] + {args!r}
        code = 0
        try:
            main()
        except SystemExit as stop:
            code = stop.code or 0
        loaded = sorted(m for m in sys.modules if m == "torch" or m.startswith("torch."))
        print(json.dumps({{"code": code, "torch_modules": loaded}}), file=sys.stderr)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=cwd, timeout=300)
    report = json.loads(done.stderr.strip().splitlines()[-1])
    report["stderr"] = "\n".join(done.stderr.strip().splitlines()[:-1])
    report["stdout"] = done.stdout
    return report


def test_plan_with_the_bundled_model_does_not_import_torch():
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    report = run_cli_in_child(["plan", REPO_EXAMPLE, "--start", "2,2", "--goal", "61,61"], cwd=repo)
    assert report["code"] == 0, report["stderr"]
    assert report["torch_modules"] == []
    result = json.loads(report["stdout"])
    assert result["found"] and result["settings"]["cost"].startswith(f"model {BUNDLED_MODEL_NAME}")


def test_probmap_and_eval_do_not_import_torch(tmp_path):
    random_store(tmp_path / "maps.h5")
    report = run_cli_in_child(["probmap", str(tmp_path / "maps.h5"), "--out", str(tmp_path / "P.h5")])
    assert report["code"] == 0, report["stderr"]
    assert report["torch_modules"] == []
    report = run_cli_in_child(["eval", str(tmp_path / "maps.h5"), "--planners", "all", "--quiet",
                               "--json", str(tmp_path / "eval.json")])
    assert report["code"] == 0, report["stderr"]
    assert report["torch_modules"] == []
    planners = json.loads((tmp_path / "eval.json").read_text())
    assert {"sail", "bbastar", "vikpath"} <= set(json.dumps(planners).replace('"', " ").split())


@pytest.mark.parametrize("args, what", [
    (["train", "maps.h5", "--out", "m.pt"], "vikpath train"),
    (["train-baseline", "sail", "maps.h5", "--out", "s.pt"], "vikpath train-baseline"),
    (["reconstruction", "maps.h5", "m.pt"], "vikpath reconstruction"),
    (["probmap", "maps.h5", "--out", "P.h5", "--device", "cuda"], "--device cuda"),
])
def test_without_torch_the_torch_commands_say_so_in_one_line(tmp_path, args, what):
    write_map_store(tmp_path / "maps.h5", {"test": {"maps": __import__("numpy").zeros((1, 8, 8), "uint8")}})
    report = run_cli_in_child(args, block_torch=True, cwd=tmp_path)
    assert report["code"] == 2
    assert report["stderr"].count("\n") == 0
    assert what in report["stderr"] and "pip install 'vikpath[train]'" in report["stderr"]
