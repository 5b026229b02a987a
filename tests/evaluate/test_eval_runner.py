"""``vikpath eval`` end to end on small stores written here: per-query rows
against breadth-first search, averages against plain numpy, shards + merge
against one run, the recorded settings, and bad input."""

import csv
import hashlib
import json

import numpy as np
import pytest
from reference import bfs_length
from support import random_store
from typer.testing import CliRunner

from vikpath.cli.app import app
from vikpath.core.errors import InputError
from vikpath.core.version import __version__
from vikpath.costs.costmaps import geometric_prob_map
from vikpath.evaluate.aggregate import rank, summarize
from vikpath.evaluate.results_file import read_csv
from vikpath.evaluate.runner import ShardSpec, run_evaluation
from vikpath.evaluate.tables import latex_table, markdown_table
from vikpath.io.store import write_map_store, write_prob_store

NON_LEARNED = ["astar", "wastar", "jps-safe", "fdw-astar", "apf-astar", "improved-astar"]


@pytest.fixture(autouse=True)
def no_bundled_model(monkeypatch):
    """Runs here use the P they are given, whether or not a model is bundled."""
    monkeypatch.setattr("vikpath.evaluate.runner.bundled_model_available", lambda: False)


@pytest.fixture()
def store(tmp_path):
    maps, tasks = random_store(tmp_path / "maps.h5")
    prob = np.stack([geometric_prob_map(m, radius=3.0) for m in maps])
    write_prob_store(tmp_path / "p.h5", {"test": prob}, attrs={"model_sha256": "ab" * 32, "model_path": "m.pt"})
    return tmp_path, maps, tasks


def without_latency(rows):
    """Rows comparable with ``==``: timing dropped, NaN (no path) as None."""
    def plain(value):
        return None if isinstance(value, float) and np.isnan(value) else value
    return [{k: plain(v) for k, v in row.items() if k != "search_latency_ms"} for row in rows]


def test_rows_agree_with_breadth_first_search(store):
    folder, maps, tasks = store
    result = run_evaluation(folder / "maps.h5", planner_names=NON_LEARNED, workers=1, progress=False)
    assert len(result.rows) == len(tasks) * len(NON_LEARNED)
    for row in result.rows:
        m, sx, sy, gx, gy = tasks[row["task"]]
        expected = bfs_length(maps[m], (sx, sy), (gx, gy))
        assert row["found"] == (expected is not None)
        if row["found"]:
            assert row["shortest_path_length"] == expected
            assert row["path_length"] >= expected
            assert row["length_ratio"] == pytest.approx(row["path_length"] / expected if expected else 1.0)
            reduction = 100 * (row["reference_expanded"] - row["expanded"]) / row["reference_expanded"]
            assert row["node_exploration_reduction"] == pytest.approx(max(reduction, 0.0))
        if row["planner"] == "astar" and row["found"]:
            assert row["path_length"] == expected
            assert row["expanded"] == row["reference_expanded"]
    assert any(not row["found"] for row in result.rows), "the store should hold unreachable tasks"


def test_averages_match_a_plain_numpy_computation(store):
    folder, _, _ = store
    result = run_evaluation(folder / "maps.h5", planner_names=NON_LEARNED + ["vikpath"],
                            probmap_path=folder / "p.h5", workers=1, progress=False)
    summary = summarize(result.rows)
    for name in NON_LEARNED + ["vikpath"]:
        rows = [r for r in result.rows if r["planner"] == name]
        found = np.array([r["found"] for r in rows])
        solvable = np.array([np.isfinite(r["shortest_path_length"]) for r in rows])
        for metric in ("path_safety_score", "average_obstacle_distance", "angular_deviation",
                       "average_obstacle_cost", "node_exploration_reduction", "length_ratio"):
            column = np.array([r[metric] for r in rows], dtype=float)
            assert summary[name][metric] == pytest.approx(np.nanmean(column[found]))
        latency = np.array([r["search_latency_ms"] for r in rows])
        assert summary[name]["search_latency_ms"] == pytest.approx(latency.mean())
        assert summary[name]["success_rate"] == pytest.approx(100 * (found & solvable).sum() / solvable.sum())


def test_shards_merged_equal_one_run(store, tmp_path):
    folder, _, _ = store
    runner = CliRunner()
    common = ["--planners", "astar,jps-safe,vikpath", "--probmap", str(folder / "p.h5"),
              "--workers", "1", "--quiet"]
    whole = runner.invoke(app, ["eval", str(folder / "maps.h5"), *common, "--out", str(tmp_path / "all.csv")])
    assert whole.exit_code == 0, whole.output
    shards = []
    for i in range(3):
        out = tmp_path / f"shard{i}.csv"
        shard = runner.invoke(app, ["eval", str(folder / "maps.h5"), *common, "--shard", f"{i}/3",
                                    "--out", str(out)])
        assert shard.exit_code == 0, shard.output
        shards.append(str(out))
    merged = runner.invoke(app, ["eval", "--merge", *reversed(shards), "--out", str(tmp_path / "merged.csv"),
                                 "--json", str(tmp_path / "merged.json")])
    assert merged.exit_code == 0, merged.output
    one, combined = read_csv(tmp_path / "all.csv"), read_csv(tmp_path / "merged.csv")
    assert without_latency(combined.rows) == without_latency(one.rows)
    assert combined.settings["data_sha256"] == one.settings["data_sha256"]
    document = json.loads((tmp_path / "merged.json").read_text())
    assert set(document["summary"]) == {"astar", "jps-safe", "vikpath"}

    subset = runner.invoke(app, ["eval", "--merge", *shards, "--planners", "jps-safe",
                                 "--out", str(tmp_path / "jps.csv")])
    assert subset.exit_code == 0, subset.output
    assert without_latency(read_csv(tmp_path / "jps.csv").rows) == without_latency(
        [row for row in one.rows if row["planner"] == "jps-safe"])

    missing = runner.invoke(app, ["eval", "--merge", *shards[:2]])
    assert missing.exit_code == 2 and "missing task" in missing.output
    twice = runner.invoke(app, ["eval", "--merge", shards[0], shards[0], shards[1], shards[2]])
    assert twice.exit_code == 2 and "is in both" in twice.output


def test_two_worker_processes_give_the_same_rows_as_one(store):
    folder, _, _ = store
    kwargs = dict(planner_names=NON_LEARNED, progress=False)
    serial = run_evaluation(folder / "maps.h5", workers=1, **kwargs)
    parallel = run_evaluation(folder / "maps.h5", workers=2, **kwargs)
    assert without_latency(parallel.rows) == without_latency(serial.rows)


def test_outputs_record_planners_data_hash_and_version(store, tmp_path):
    folder, _, _ = store
    files = {s: tmp_path / f"out.{s}" for s in ("csv", "json", "md", "tex")}
    result = CliRunner().invoke(app, [
        "eval", str(folder / "maps.h5"), "--planners", "wastar,vikpath", "--set", "wastar.w=2.5",
        "--probmap", str(folder / "p.h5"), "--workers", "1", "--quiet", "--out", str(files["csv"]),
        "--json", str(files["json"]), "--markdown", str(files["md"]), "--latex", str(files["tex"])])
    assert result.exit_code == 0, result.output
    digest = hashlib.sha256((folder / "maps.h5").read_bytes()).hexdigest()
    settings = json.loads(files["json"].read_text())["settings"]
    assert settings["data_sha256"] == digest and settings["vikpath_version"] == __version__
    assert settings["planners"]["wastar"] == {"w": 2.5}
    assert settings["learned_p"]["source"] == "probmap"
    assert settings["learned_p"]["model_sha256"] == "ab" * 32  # the model behind the P store
    assert read_csv(files["csv"]).settings == settings
    for suffix in ("md", "tex"):
        text = files[suffix].read_text()
        assert digest in text and '"w": 2.5' in text
    with open(files["csv"]) as handle:
        next(handle)
        assert len(list(csv.DictReader(handle))) == 2 * 24


def test_tables_mark_best_bold_and_second_underlined():
    summary = {"a": {"path_safety_score": 3.0, "search_latency_ms": 0.5},
               "b": {"path_safety_score": 2.0, "search_latency_ms": 0.1},
               "c": {"path_safety_score": 1.0, "search_latency_ms": 0.3}}
    assert rank(summary, "path_safety_score", "higher") == {"a": 1, "b": 2}
    assert rank(summary, "search_latency_ms", "lower") == {"b": 1, "c": 2}
    lines = markdown_table(summary, {}).splitlines()
    safety = next(line for line in lines if line.startswith("| Path Safety Score"))
    assert safety == "| Path Safety Score | **3.0000** | <u>2.0000</u> | 1.0000 |"
    latex = latex_table(summary, {})
    assert "\\textbf{0.1000}" in latex and "\\underline{0.3000}" in latex


def test_paper_numbers_appear_beside_ours_with_the_swapped_rows_put_back():
    summary = {"vikpath": {"path_safety_score": 500.0, "average_obstacle_distance": 5.0}}
    lines = markdown_table(summary, {}, paper="MP").splitlines()
    assert any(line.startswith("| Path Safety Score | **500.0000** (842.2555)") for line in lines)
    assert any(line.startswith("| Average Obstacle Distance | **5.0000** (8.7925)") for line in lines)


def run_cli(*args):
    return CliRunner().invoke(app, ["eval", *map(str, args), "--workers", "1", "--quiet"])


def test_bad_input_is_one_line_and_exit_2(store, tmp_path):
    folder, maps, _ = store
    write_prob_store(tmp_path / "small.h5", {"test": np.zeros((len(maps), 8, 8))})
    cases = [
        (["--probmap", tmp_path / "small.h5", "--planners", "vikpath"], "P has shape"),
        (["--planners", "astar,dijkstra"], "unknown planner 'dijkstra'"),
        (["--split", "val"], "holds no tasks"),
        (["--split", "train"], "has no split 'train'"),
        (["--planners", "vikpath"], "needs a learned P"),
        (["--shard", "3/3"], "bad --shard"),
        (["--set", "wastar.x=1", "--planners", "wastar"], "no parameter 'x'"),
        (["--paper", "XYZ"], "unknown --paper"),
    ]
    for extra, message in cases:
        result = run_cli(folder / "maps.h5", *extra)
        assert result.exit_code == 2, (extra, result.output)
        assert message in result.output, (extra, result.output)
        assert len(result.output.strip().splitlines()) == 1, result.output
    missing = run_cli(tmp_path / "nope.h5")
    assert missing.exit_code == 2 and "no such file" in missing.output


def test_bad_tasks_are_named(tmp_path):
    maps = np.zeros((1, 4, 4), dtype=np.uint8)
    maps[0, 2, 2] = 1
    write_map_store(tmp_path / "bad.h5", {"test": {"maps": maps, "tasks": np.array([[0, 0, 0, 2, 2]])}})
    with pytest.raises(InputError, match=r"task 0 goal \(2, 2\) is on an obstacle"):
        run_evaluation(tmp_path / "bad.h5", planner_names=["astar"], workers=1, progress=False)


def test_all_without_a_learned_p_skips_the_planners_that_need_it(store):
    folder, _, _ = store
    result = run_cli(folder / "maps.h5", "--planners", "all", "--limit", "2")
    assert result.exit_code == 0, result.output
    assert "skipped vikpath, vikpath-no-smoothing" in result.output
    assert "obstacle cost measured on the geometric" in result.output


def test_shard_spec_splits_tasks_into_contiguous_blocks():
    blocks = [ShardSpec.parse(f"{i}/3").select(10).tolist() for i in range(3)]
    assert blocks == [[0, 1, 2, 3], [4, 5, 6], [7, 8, 9]]
    with pytest.raises(InputError):
        ShardSpec.parse("1-3")


def test_model_p_is_computed_once_timed_and_recorded(store, monkeypatch):
    """--model goes through vikpath.model.inference (faked here: P = geometric)."""
    folder, maps, _ = store
    calls = []

    def fake_predict(model, batch, visible=None):
        calls.append(len(batch))
        return np.stack([geometric_prob_map(m) for m in batch]).astype(np.float32)

    monkeypatch.setattr("vikpath.model.inference.load_model", lambda path: "a model")
    monkeypatch.setattr("vikpath.model.inference.model_attributes", lambda model: {"name": model})
    monkeypatch.setattr("vikpath.model.inference.infer_prob_maps", fake_predict)
    (folder / "m.pt").write_bytes(b"weights")
    result = run_evaluation(folder / "maps.h5", planner_names=["vikpath"], model_path=str(folder / "m.pt"),
                            use_model=True, workers=1, progress=False)
    assert calls == [len(maps)]
    p = result.settings["learned_p"]
    assert p["source"] == "model" and p["model"] == {"name": "a model"}
    assert p["p_inference_ms_per_map"] > 0
    assert p["sha256"] == hashlib.sha256(b"weights").hexdigest()
    assert result.settings["cost_metric_p"] == "learned"

    monkeypatch.setattr("vikpath.model.inference.infer_prob_maps",
                        lambda model, batch, visible=None: batch[:, :4])
    with pytest.raises(InputError, match="the model returned P of shape"):
        run_evaluation(folder / "maps.h5", planner_names=["vikpath"], model_path=str(folder / "m.pt"),
                       use_model=True, workers=1, progress=False)


def test_a_learned_baseline_without_weights_is_skipped_from_a_group_and_refused_by_name(store, tmp_path):
    folder, _, _ = store
    missing = f"sail.weights={tmp_path / 'none.pt'}"
    grouped = run_cli(folder / "maps.h5", "--planners", "table1", "--probmap", folder / "p.h5",
                      "--set", missing, "--limit", "2")
    assert grouped.exit_code == 0, grouped.output
    assert "skipped sail: no trained weights" in grouped.output
    named = run_cli(folder / "maps.h5", "--planners", "sail", "--set", missing)
    assert named.exit_code == 2 and "planner 'sail' cannot run" in named.output
