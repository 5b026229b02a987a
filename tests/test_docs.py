"""Every code block of README.md and docs/*.md, run as a reader of a fresh clone would run it.

How blocks are found: every fenced block (```` ``` ```` or ``~~~``, any info
string) of README.md and of each docs/*.md file. A block is either run, by its
language, or marked not run by an HTML comment on the last non-blank line
before its opening fence, with the reason::

    <!-- not run: needs the MP data set (datasets/README.md) -->

A block of another language, or one with no language, must carry that mark:
a new block cannot slip in untested. ``<!-- run: needs torch -->`` runs the
block where torch is installed and skips it, saying so, where it is not.

How they run, in a copy of the repository's files (what a clone has: ``git
ls-files``) whose example maps are made afresh by ``python
examples/make_examples.py``, with the ``vikpath`` script installed beside
this Python first on PATH and ``TMPDIR`` a fresh folder:

- ``python``: the blocks of one file in order, in one namespace, in one
  process (a traceback names the markdown file and line);
- ``console``: each ``$`` line is a command; it must exit 0, and where the
  block shows lines after it, print exactly those;
- ``bash``/``sh``/``shell``: each line (``\\`` continues it; ``#`` comments
  skipped) is a command that must exit 0, in order, in the copy;
- ``yaml``: a ROS map YAML, read by vikpath's ROS map reader beside a stand-in
  image of the name its ``image:`` gives.

Every command runs in bash as a reader's shell runs it (a pipeline's status is
its last command's: ``| head`` may close the pipe before vikpath is done), and
none may name ``../shared`` (a clone does not have it).
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
FILES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
RUN = {"python", "console", "bash", "sh", "shell", "yaml"}
MARK = re.compile(r"^<!--\s*(not run|run):\s*(.*?)\s*-->$")
FENCE = re.compile(r"^( {0,3})(`{3,}|~{3,})\s*([^\s`]*)")
TORCH = importlib.util.find_spec("torch") is not None


@dataclass(frozen=True)
class Block:
    file: str      # relative to the repository
    line: int      # 1-based line of the opening fence
    lang: str
    body: str
    mark: str      # "", "not run: REASON" or "run: ..."

    @property
    def where(self) -> str:
        return f"{self.file}:{self.line}"


def blocks_of(path: Path) -> list[Block]:
    """The fenced code blocks of one markdown file, with the mark before each."""
    lines = path.read_text(encoding="utf-8").split("\n")
    found, index = [], 0
    while index < len(lines):
        opening = FENCE.match(lines[index])
        if not opening:
            index += 1
            continue
        fence = opening.group(2)
        closing = re.compile(rf"^ {{0,3}}{re.escape(fence[0])}{{{len(fence)},}}\s*$")
        end = index + 1
        while end < len(lines) and not closing.match(lines[end]):
            end += 1
        before = next((line.strip() for line in reversed(lines[:index]) if line.strip()), "")
        mark = MARK.match(before)
        found.append(Block(str(path.relative_to(REPO)), index + 1, opening.group(3).lower(),
                           "\n".join(lines[index + 1:end]), f"{mark.group(1)}: {mark.group(2)}" if mark else ""))
        index = end + 1
    return found


BLOCKS = [block for path in FILES for block in blocks_of(path)]
SHELL = [block for block in BLOCKS if block.lang in RUN - {"python", "yaml"} and not block.mark.startswith("not run")]
PYTHON_FILES = sorted({block.file for block in BLOCKS if block.lang == "python" and not block.mark.startswith("not run")})
YAML = [block for block in BLOCKS if block.lang == "yaml" and not block.mark.startswith("not run")]


def commands_of(block: Block) -> list[tuple[str, list[str]]]:
    """(command, the output lines the block shows) of each command of a shell block."""
    if block.lang == "console":
        examples = []
        for chunk in re.split(r"^\$ ", block.body, flags=re.M)[1:]:
            command, *output = chunk.rstrip("\n").split("\n")
            examples.append((command, output))
        return examples
    commands, pending = [], ""
    for line in block.body.split("\n"):
        if not pending and (not line.strip() or line.lstrip().startswith("#")):
            continue
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        commands.append((pending + line, []))
        pending = ""
    return commands


# --- what every block must be -------------------------------------------------------------------


def test_blocks_are_found_in_the_readme_and_every_doc():
    assert {block.file for block in BLOCKS} >= {"README.md", "docs/robots.md", "docs/observed.md"}
    assert len(BLOCKS) >= 25


@pytest.mark.parametrize("block", BLOCKS, ids=lambda block: block.where)
def test_every_block_is_run_or_marked_with_a_reason(block):
    if block.mark.startswith("not run"):
        assert len(block.mark.split(":", 1)[1].strip()) >= 10, f"{block.where}: say why it is not run"
    else:
        assert block.lang in RUN, (f"{block.where}: a ```{block.lang} block is not run by tests/test_docs.py: "
                                   "mark it <!-- not run: REASON --> or give it a language the test runs")
        assert block.mark in ("", "run: needs torch"), f"{block.where}: unknown mark {block.mark!r}"


def test_every_mark_stands_before_a_block():
    for path in FILES:
        lines = path.read_text(encoding="utf-8").split("\n")
        for index, line in enumerate(lines):
            if MARK.match(line.strip()):
                following = next((later for later in lines[index + 1:] if later.strip()), "")
                assert FENCE.match(following), f"{path.name}:{index + 1}: a mark with no code block after it"


def test_no_block_names_the_workshop_data():
    for block in BLOCKS:
        assert "../shared" not in block.body, f"{block.where}: a clone has no ../shared"


def test_pip_extras_named_in_the_docs_exist():
    tomllib = pytest.importorskip("tomllib")
    extras = set(tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["optional-dependencies"])
    for block in BLOCKS:
        for named in re.findall(r"pip install -e '?\.\[([\w,]+)\]", block.body):
            assert set(named.split(",")) <= extras, f"{block.where}: pip install -e .[{named}]"


# --- running them -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def clone(tmp_path_factory) -> Path:
    """A copy of the repository's files (what a clone has), its examples made afresh."""
    if shutil.which("vikpath", path=os.path.dirname(sys.executable)) is None:
        pytest.skip("the vikpath console script is not installed beside this python (pip install -e .)")
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO, capture_output=True,
                            text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout: cannot tell which files a clone has")
    copy = tmp_path_factory.mktemp("clone")
    for name in listed.stdout.splitlines():
        source = REPO / name
        if source.is_file() and not (name.startswith("examples/") and name != "examples/make_examples.py"):
            (copy / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, copy / name)
    made = subprocess.run([sys.executable, "examples/make_examples.py"], cwd=copy, capture_output=True, text=True)
    assert made.returncode == 0, made.stderr
    return copy


def _environment(tmp: Path) -> dict[str, str]:
    tmp.mkdir(exist_ok=True)
    return {**os.environ, "PATH": os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""),
            "TMPDIR": str(tmp)}


def _run(command: str, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def _needs(block: Block) -> None:
    if block.mark == "run: needs torch" and not TORCH:
        pytest.skip(f"{block.where} needs torch (the train extra)")


@pytest.mark.parametrize("block", SHELL, ids=lambda block: block.where)
def test_shell_block_runs(clone, tmp_path, block):
    _needs(block)
    env = _environment(tmp_path / "tmp")
    for command, expected in commands_of(block):
        done = _run(command, clone, env)
        assert done.returncode == 0 and "Traceback" not in done.stderr, (
            f"{block.where}: {command}\nexit {done.returncode}\n{done.stderr[-2000:]}")
        if expected:
            assert done.stdout.splitlines() == expected, f"{block.where}: {command}"


#: runs the blocks of one file; the copy's folder is left off sys.path, so ``import vikpath`` is the
#: installed package under test (with its numba cache), as for the ``vikpath`` script
DRIVER = """
import json, os, sys
sys.path[:] = [entry for entry in sys.path if entry not in ("", os.getcwd())]
namespace = {"__name__": "__main__"}
for file, line, source in json.load(sys.stdin):
    exec(compile("\\n" * line + source, file, "exec"), namespace)
"""


@pytest.mark.parametrize("file", PYTHON_FILES)
def test_python_blocks_run(clone, tmp_path, file):
    blocks = [block for block in BLOCKS if block.file == file and block.lang == "python"
              and not block.mark.startswith("not run")]
    for block in blocks:
        _needs(block)
    payload = json.dumps([[block.file, block.line, block.body] for block in blocks])
    done = subprocess.run([sys.executable, "-c", DRIVER], input=payload, cwd=clone,
                          env=_environment(tmp_path / "tmp"), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{file}\n{done.stderr[-3000:]}"


@pytest.mark.parametrize("block", YAML, ids=lambda block: block.where)
def test_yaml_block_is_a_ros_map_vikpath_reads(tmp_path, block):
    from PIL import Image

    from vikpath.io.rosmap import read_ros_map

    image = re.search(r"^image:\s*(\S+)", block.body, flags=re.M).group(1)
    Image.fromarray(np.full((20, 30), 254, dtype=np.uint8)).save(tmp_path / image)
    (tmp_path / "map.yaml").write_text(block.body + "\n", encoding="utf-8")
    read_ros_map(tmp_path / "map.yaml")


def test_the_first_readme_command_leaves_nothing_in_the_clone(clone, tmp_path):
    first = next(block for block in SHELL if block.file == "README.md")
    before = sorted(path for path in clone.rglob("*") if "__pycache__" not in path.parts)
    env = _environment(tmp_path / "tmp")
    for command, _ in commands_of(first):
        assert _run(command, clone, env).returncode == 0, command
    assert sorted(path for path in clone.rglob("*") if "__pycache__" not in path.parts) == before
    assert list((tmp_path / "tmp").glob("*.png")), "the picture goes to $TMPDIR"
