"""Table 4's scoring (vikpath reconstruction) against numpy and scikit-image."""

from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

from vikpath.cli.app import app
from vikpath.core.errors import InputError
from vikpath.costs.costmaps import proximity_target
from vikpath.evaluate.reconstruction import markdown_table, score_models
from vikpath.io.store import write_map_store


def _micro_model(path, backbone: str, seed: int):
    torch = pytest.importorskip("torch", reason="needs torch (the train extra; .ci/run installs the CPU build)")

    from conftest import micro_config
    from vikpath.model.checkpoint import save_checkpoint
    from vikpath.model.network import ProbabilityMapNetwork

    config = replace(micro_config(), backbone=backbone)
    torch.manual_seed(seed)
    network = ProbabilityMapNetwork(config)
    save_checkpoint(path, {"model_config": config.to_dict(), "model_state": network.state_dict(),
                           "preset": "micro", "epoch": 2, "seed": seed,
                           "data": {"path": "datasets/micro.h5"}, "losses_active": {"reconstruction": True}})
    return path


@pytest.fixture
def store(tmp_path):
    rng = np.random.default_rng(39)
    maps = (rng.random((6, 16, 16)) < 0.3).astype(np.uint8)
    path = tmp_path / "maps.h5"
    write_map_store(path, {"val": {"maps": maps}})
    return path, maps


def test_unmasked_scores_equal_numpy_and_skimage_on_the_predicted_p(store, tmp_path):
    from skimage.metrics import structural_similarity

    from vikpath.model.inference import load_model, predict_prob_maps

    path, maps = store
    model = _micro_model(tmp_path / "k.pt", "kansformer", 0)
    rows, settings = score_models(path, [model], split="val")
    assert settings["n_maps"] == 6 and settings["split"] == "val"
    p = predict_prob_maps(load_model(model), maps).astype(np.float64)
    target = np.stack([proximity_target(m) for m in maps]).astype(np.float64)
    per_map_mse = ((p - target) ** 2).mean(axis=(1, 2))
    ssim = [structural_similarity(t, q, data_range=1.0, gaussian_weights=True, sigma=1.5,
                                  use_sample_covariance=False) for t, q in zip(target, p)]
    unmasked = rows[0].scores["unmasked"]
    assert unmasked["mse"] == pytest.approx(per_map_mse.mean(), rel=1e-4)
    assert unmasked["psnr"] == pytest.approx(np.mean(10 * np.log10(1 / per_map_mse)), rel=1e-4)
    assert unmasked["ssim"] == pytest.approx(np.mean(ssim), abs=1e-4)
    all_cells_mse = ((p - target) ** 2).mean()          # the split as one field of cells
    assert unmasked["split_psnr"] == pytest.approx(10 * np.log10(1 / all_cells_mse), rel=1e-4)
    assert unmasked["split_psnr"] != pytest.approx(unmasked["psnr"], rel=1e-4)   # the two conventions differ
    # The masked protocol hides 15-20% of each map, so P differs.
    assert rows[0].scores["masked"]["mse"] != pytest.approx(unmasked["mse"], rel=1e-6)
    assert rows[0].backbone == "kansformer" and rows[0].epochs == 2 and rows[0].trained_on == "micro.h5"


def test_masks_are_seeded_and_shared(store, tmp_path):
    path, _ = store
    models = [_micro_model(tmp_path / "a.pt", "kansformer", 0), _micro_model(tmp_path / "b.pt", "vit", 1)]
    first, _ = score_models(path, models, seed=39)
    again, _ = score_models(path, models[::-1], seed=39)
    other, _ = score_models(path, models, seed=40)
    assert first[0].scores == again[1].scores and first[1].scores == again[0].scores
    assert first[0].scores["masked"] != other[0].scores["masked"]
    assert first[0].scores["unmasked"] == other[0].scores["unmasked"]


def test_markdown_marks_best_and_second_and_shows_the_paper(store, tmp_path):
    path, _ = store
    models = [_micro_model(tmp_path / f"{i}.pt", backbone, i)
              for i, backbone in enumerate(["kansformer", "vit", "kansformer"])]
    rows, _ = score_models(path, models)
    text = markdown_table(rows, paper="MP")
    lines = text.strip().splitlines()
    assert len(lines) == 2 + 3 and "paper (MP)" in lines[0]
    column = lines[0].strip("|").split("|").index(" unmasked MSE ")
    values = [line.strip("|").split("|")[column].strip() for line in lines[2:]]
    order = np.argsort([r.scores["unmasked"]["mse"] for r in rows])
    assert values[order[0]].startswith("**") and values[order[1]].startswith("<u>")
    assert "0.0325 / 24.90 / 0.7893" in lines[2]  # the paper's Kansformer row on MP
    with pytest.raises(InputError, match="unknown --paper"):
        markdown_table(rows, paper="XX")


def test_bad_input(store, tmp_path):
    pytest.importorskip("torch", reason="scoring needs torch (the train extra; .ci/run installs the CPU build)")
    path, _ = store
    with pytest.raises(InputError, match="at least one MODEL"):
        score_models(path, [])
    with pytest.raises(InputError, match="has no split 'test'"):
        score_models(path, [_micro_model(tmp_path / "k.pt", "vit", 0)], split="test")
    runner = CliRunner()
    result = runner.invoke(app, ["reconstruction", str(path), str(tmp_path / "missing.pt")])
    assert result.exit_code == 2 and "no such model file" in result.output
    result = runner.invoke(app, ["reconstruction", str(path), str(tmp_path / "k.pt"), "--paper", "XX"])
    assert result.exit_code == 2 and "unknown --paper 'XX'" in result.output


def test_the_command_writes_markdown_and_json(store, tmp_path):
    import json

    path, _ = store
    model = _micro_model(tmp_path / "k.pt", "kansformer", 0)
    result = CliRunner().invoke(app, ["reconstruction", str(path), str(model), "--markdown",
                                      str(tmp_path / "t4.md"), "--json", str(tmp_path / "t4.json")])
    assert result.exit_code == 0, result.output
    document = json.loads((tmp_path / "t4.json").read_text())
    assert document["settings"]["n_maps"] == 6 and document["rows"][0]["backbone"] == "kansformer"
    assert "Vision Kansformer" in (tmp_path / "t4.md").read_text()


def test_trained_on_names_every_store_of_a_joined_run():
    from vikpath.evaluate.reconstruction import trained_on

    assert trained_on({"path": "a/b/mp.h5"}) == "mp.h5"
    assert trained_on({"path": "x, y", "paths": ["d/mp.h5", "d/tmp.h5"]}) == "mp.h5 + tmp.h5"
    assert trained_on({}) == "?"
