"""README.md's commands, run as a reader of a fresh clone would run them.

Each ``console`` block's ``$`` commands run in a copy of the repository and
must print what the block shows; the quick pipeline's commands run there in
turn. No command may read ``../shared`` (a clone does not have it).
"""

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text(encoding="utf-8")
BLOCKS = re.findall(r"^```(\w+)\n(.*?)^```", README, flags=re.S | re.M)
QUICK_PIPELINE = "A quick run on synthetic maps"


def console_examples() -> list[tuple[str, list[str]]]:
    """(command, expected output lines) of every ``$`` line of the console blocks."""
    examples = []
    for kind, body in BLOCKS:
        if kind != "console":
            continue
        for chunk in re.split(r"^\$ ", body, flags=re.M)[1:]:
            command, *output = chunk.rstrip("\n").split("\n")
            examples.append((command, output))
    return examples


def quick_pipeline() -> list[str]:
    """The ``vikpath`` commands of the bash block after the quick pipeline's paragraph."""
    after = README[README.index(QUICK_PIPELINE):]
    body = re.search(r"^```bash\n(.*?)^```", after, flags=re.S | re.M).group(1)
    return [re.sub(r"\s+#.*$", "", line) for line in body.splitlines() if line.startswith("vikpath ")]


@pytest.fixture(scope="module")
def clone(tmp_path_factory) -> Path:
    """A copy of the repository's files (what a clone has), with the installed
    ``vikpath`` script first on PATH."""
    if shutil.which("vikpath", path=os.path.dirname(sys.executable)) is None:
        pytest.skip("the vikpath console script is not installed beside this python (pip install -e .)")
    copy = tmp_path_factory.mktemp("clone")
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO, capture_output=True,
                            text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout: cannot tell which files a clone has")
    for name in listed.stdout.splitlines():
        source = REPO / name
        if source.is_file():
            (copy / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, copy / name)
    return copy


def _run(command: str, cwd: Path) -> subprocess.CompletedProcess:
    """``command`` in bash as a reader's shell runs it: a pipeline's status is
    its last command's (``| head`` may close the pipe before vikpath is done)."""
    env = {**os.environ, "PATH": os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", "")}
    return subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)


def test_no_readme_command_reads_the_workshop_data():
    for _, body in BLOCKS:
        for line in body.splitlines():
            assert "../shared" not in line, line


def test_the_readme_has_console_examples_and_the_quick_pipeline():
    assert len(console_examples()) >= 3
    assert len(quick_pipeline()) == 5


@pytest.mark.parametrize("command, expected", console_examples(), ids=lambda value: str(value)[:40])
def test_console_example_prints_what_the_readme_shows(clone, command, expected):
    done = _run(command, clone)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    assert done.stdout.splitlines() == expected


@pytest.mark.skipif(importlib.util.find_spec("torch") is None, reason="the quick pipeline trains: needs torch")
def test_quick_pipeline_runs_from_a_clone(clone):
    for command in quick_pipeline():
        done = _run(command, clone)
        assert done.returncode == 0, f"{command}\n{done.stderr[-2000:]}"
    for made in ("datasets/quick.h5", "out/quick.pt", "datasets/quick-P.h5", "out/quick.md", "out/quick.png"):
        assert (clone / made).is_file(), made
