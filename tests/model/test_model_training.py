"""Training: masking, loss terms against independent references, steps that
lower the loss, exact resume, stopping on a non-finite loss."""

import math
from dataclasses import replace

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="needs torch (the train extra; .ci/run installs the CPU build)")
from scipy import ndimage
from skimage.metrics import peak_signal_noise_ratio, structural_similarity
from test_model_teachers import SMALL_VGG, SMALL_VIT, random_state, torchvision_vgg16_shapes, torchvision_vit_shapes

from vikpath.core.errors import InputError
from vikpath.costs import costmaps
from vikpath.io.store import write_map_store
from vikpath.model import losses, training
from vikpath.model.checkpoint import read_checkpoint
from vikpath.model.masking import group_mask, group_masks
from vikpath.model.network import ProbabilityMapNetwork
from vikpath.model.presets import ModelConfig, Preset, TrainConfig, get_preset

MICRO = ModelConfig(image_size=16, patch_size=4, dim=16, depth=2, heads=2, head_hidden=32, head_out=16,
                    conv_channels=(8, 4, 3), student_dim=32)
MICRO_TRAIN = TrainConfig(batch_size=8, epochs=2, patience=5, lr=2e-3, min_lr=1e-4, warmup_epochs=0.0)


def random_maps(count, size=16, seed=0):
    rng = np.random.default_rng(seed)
    maps = (rng.random((count, size, size)) < 0.2).astype(np.uint8)
    maps[:, 4:6, 3:12] = 1                      # a wall in every map: some structure to learn
    return maps


@pytest.fixture
def store(tmp_path):
    path = tmp_path / "maps.h5"
    write_map_store(path, {"train": {"maps": random_maps(32)}, "val": {"maps": random_maps(8, seed=1)}})
    return path


def test_masks_cover_15_to_20_percent_in_connected_groups():
    rng = np.random.default_rng(39)
    for size in [(64, 64), (40, 72)]:
        for _ in range(20):
            mask = group_mask(*size, rng)
            fraction = 1 - mask.mean()
            assert 0.15 - 1 / mask.size <= fraction <= 0.20 + 1 / mask.size
            _, groups = ndimage.label(mask == 0)
            assert (mask == 0).sum() / groups >= 12     # groups of cells, not scattered pixels
    stack = group_masks(5, 64, 64, np.random.default_rng(1))
    assert stack.shape == (5, 64, 64) and stack.dtype == np.uint8 and set(np.unique(stack)) == {0, 1}
    assert not np.array_equal(stack[0], stack[1])


def test_masked_bce_counts_only_masked_cells():
    rng = np.random.default_rng(0)
    p = rng.uniform(0.01, 0.99, (3, 8, 8))
    t = rng.uniform(0, 1, (3, 8, 8))
    visible = (rng.random((3, 8, 8)) > 0.3).astype(np.float32)
    cells = visible == 0
    expected = -(t * np.log(p) + (1 - t) * np.log(1 - p))[cells].mean()
    got = losses.masked_bce(torch.tensor(p), torch.tensor(t), torch.tensor(visible))
    assert float(got) == pytest.approx(expected, rel=1e-5)
    # P of exactly 0 or 1 (the min-max normalisation) stays finite
    assert math.isfinite(float(losses.masked_bce(torch.zeros(1, 4, 4), torch.ones(1, 4, 4), torch.zeros(1, 4, 4))))


def test_contrastive_loss_is_the_papers_formula():
    rng = np.random.default_rng(1)
    s, t = rng.normal(size=(5, 7)), rng.normal(size=(5, 7))
    sim = (s / np.linalg.norm(s, axis=1, keepdims=True)) @ (t / np.linalg.norm(t, axis=1, keepdims=True)).T / 0.2
    expected = -np.mean([sim[i, i] - np.log(np.exp(sim[i]).sum()) for i in range(5)])
    assert float(losses.contrastive(torch.tensor(s), torch.tensor(t), 0.2)) == pytest.approx(expected, rel=1e-5)


def test_perceptual_loss_is_a_normalised_l2_distance():
    a = [torch.ones(2, 3, 4, 4), torch.zeros(2, 5)]
    b = [torch.zeros(2, 3, 4, 4), torch.full((2, 5), 2.0)]
    assert float(losses.perceptual(a, b)) == pytest.approx(1.0 + 2.0)
    assert float(losses.perceptual(a, a)) == 0.0


def test_psnr_and_ssim_match_scikit_image():
    rng = np.random.default_rng(2)
    a = rng.random((2, 30, 41))
    b = np.clip(a + rng.normal(0, 0.1, a.shape), 0, 1)
    ours_psnr = losses.psnr(torch.tensor(b), torch.tensor(a))
    ours_ssim = losses.ssim(torch.tensor(b), torch.tensor(a))
    for i in range(2):
        assert float(ours_psnr[i]) == pytest.approx(peak_signal_noise_ratio(a[i], b[i], data_range=1.0), rel=1e-4)
        reference = structural_similarity(a[i], b[i], gaussian_weights=True, sigma=1.5, use_sample_covariance=False,
                                          data_range=1.0)
        assert float(ours_ssim[i]) == pytest.approx(reference, abs=1e-5)


def test_cosine_schedules_run_from_start_to_end():
    config = TrainConfig(lr=1e-3, min_lr=1e-5, warmup_epochs=1.0, weight_decay=0.04, weight_decay_end=0.4)
    lr0, wd0 = training.schedule(config, 0, 100, 10)
    lr_peak, _ = training.schedule(config, 10, 100, 10)
    lr_end, wd_end = training.schedule(config, 100, 100, 10)
    assert lr0 == pytest.approx(1e-4) and lr_peak == pytest.approx(1e-3) and lr_end == pytest.approx(1e-5)
    assert wd0 == pytest.approx(0.04) and wd_end == pytest.approx(0.4)


def test_a_batch_holds_the_masked_input_and_the_proximity_target():
    maps = random_maps(4)
    occupancy, visible, target = training.make_batch(maps, np.random.default_rng(0), MICRO_TRAIN, torch.device("cpu"))
    assert occupancy.shape == visible.shape == (4, 1, 16, 16) and target.shape == (4, 16, 16)
    np.testing.assert_array_equal(target[2].numpy(), costmaps.proximity_target(maps[2]))
    assert 0.14 <= 1 - float(visible.mean()) <= 0.21


def test_two_training_steps_lower_the_loss():
    torch.manual_seed(0)
    network = ProbabilityMapNetwork(MICRO)
    optimizer = torch.optim.AdamW(network.parameters(), lr=3e-3)
    occupancy, visible, target = training.make_batch(random_maps(8), np.random.default_rng(0), MICRO_TRAIN,
                                                     torch.device("cpu"))
    kit = training.Teachers()
    from contextlib import nullcontext

    def loss_now():
        with torch.no_grad():
            return float(training.compute_losses(network, occupancy, visible, target, MICRO_TRAIN, kit,
                                                 nullcontext)["total"])

    network.eval()                       # no drop-path noise in the comparison
    before = loss_now()
    network.train()
    for _ in range(2):
        terms = training.compute_losses(network, occupancy, visible, target, MICRO_TRAIN, kit, nullcontext)
        optimizer.zero_grad()
        terms["total"].backward()
        optimizer.step()
    network.eval()
    assert loss_now() < before


def test_all_three_loss_terms_train_with_teacher_weights(tmp_path):
    torch.save(random_state(torchvision_vit_shapes(layers=2, hidden=32, mlp=64, tokens=5, classes=10)), tmp_path / "vit.pth")
    torch.save(random_state(torchvision_vgg16_shapes(widths=SMALL_VGG["widths"], hidden=8, classes=10)), tmp_path / "vgg.pth")
    kit = training.prepare_teachers("imagenet", teacher_weights=tmp_path / "vit.pth", vgg_weights=tmp_path / "vgg.pth",
                                    device=torch.device("cpu"), download=False, vit_config=SMALL_VIT, vgg_config=SMALL_VGG)
    assert kit.active == {"reconstruction": True, "contrastive": True, "perceptual": True}
    network = ProbabilityMapNetwork(MICRO)
    occupancy, visible, target = training.make_batch(random_maps(4), np.random.default_rng(0), MICRO_TRAIN,
                                                     torch.device("cpu"))
    from contextlib import nullcontext

    terms = training.compute_losses(network, occupancy, visible, target, MICRO_TRAIN, kit, nullcontext)
    expected = terms["reconstruction"] + 0.1 * terms["contrastive"] + 0.1 * terms["perceptual"]
    assert float(terms["total"].detach()) == pytest.approx(float(expected.detach()))
    terms["total"].backward()
    assert network.student_projection.weight.grad.abs().sum() > 0      # the contrastive term reaches s_i
    assert all(p.grad is None for p in kit.vit.parameters())           # the teacher stays frozen


def run(store, out, epochs, **kwargs):
    preset = Preset(MICRO, replace(MICRO_TRAIN, epochs=epochs))
    return training.train(store, out, preset, preset_name="micro", device="cpu", download=False,
                          log=lambda *_: None, epochs=epochs, **kwargs)


def test_resume_without_epochs_keeps_the_checkpoints_schedule(store, tmp_path):
    run(store, tmp_path / "model.pt", 2)
    preset = Preset(MICRO, replace(MICRO_TRAIN, epochs=7))      # e.g. the preset's default epochs
    result = training.train(store, tmp_path / "model.pt", preset, preset_name="micro", device="cpu",
                            download=False, log=lambda *_: None, resume=True)
    assert result.epochs_done == 2 and read_checkpoint(result.last_path)["train_config"]["epochs"] == 2


def test_resume_continues_exactly(store, tmp_path, monkeypatch):
    straight = run(store, tmp_path / "a" / "model.pt", 2)
    real, calls = training.make_batch, {"n": 0}

    def interrupted(*args):
        calls["n"] += 1
        if calls["n"] == 6:              # epoch 2 (4 steps an epoch), second step: the power goes off
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(training, "make_batch", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(store, tmp_path / "b" / "model.pt", 2)
    monkeypatch.setattr(training, "make_batch", real)
    assert read_checkpoint(tmp_path / "b" / "model.last.pt")["epoch"] == 1
    resumed = run(store, tmp_path / "b" / "model.pt", 2, resume=True)
    first = read_checkpoint(straight.last_path)
    second = read_checkpoint(resumed.last_path)
    assert first["epoch"] == second["epoch"] == 2 and first["step"] == second["step"]
    for key, value in first["model_state"].items():
        assert torch.equal(value, second["model_state"][key]), key
    assert first["history"][-1]["val_bce"] == second["history"][-1]["val_bce"]


def test_checkpoint_records_settings_and_losses(store, tmp_path):
    result = run(store, tmp_path / "model.pt", 2)
    saved = read_checkpoint(result.best_path)
    assert saved["seed"] == 39 and saved["preset"] == "micro"
    assert saved["losses_active"] == {"reconstruction": True, "contrastive": False, "perceptual": False}
    assert any("contrastive loss OFF" in note for note in saved["notes"])
    assert saved["data"]["train_maps"] == 32 and saved["data"]["val_maps"] == 8
    assert set(saved["history"][0]) >= {"val_bce", "val_mse", "val_psnr", "val_ssim", "maps_per_s", "peak_memory_mb"}
    assert saved["best"]["val_bce"] == min(h["val_bce"] for h in saved["history"])


def test_a_nan_loss_stops_and_keeps_the_last_good_checkpoint(store, tmp_path, monkeypatch):
    run(store, tmp_path / "model.pt", 1)
    good = read_checkpoint(tmp_path / "model.last.pt")
    real = losses.masked_bce
    calls = {"n": 0}

    def poisoned(*args):
        calls["n"] += 1
        value = real(*args)
        return value * float("nan") if calls["n"] == 3 else value

    monkeypatch.setattr(losses, "masked_bce", poisoned)
    with pytest.raises(training.TrainingStopped, match=r"loss became nan at epoch 2.*model\.last\.pt \(after epoch 1\)"):
        run(store, tmp_path / "model.pt", 2, resume=True)
    kept = read_checkpoint(tmp_path / "model.last.pt")
    assert kept["epoch"] == 1
    for key, value in good["model_state"].items():
        assert torch.equal(value, kept["model_state"][key])


def test_kan_grid_update_during_training_keeps_things_finite(store, tmp_path):
    preset = Preset(MICRO, replace(MICRO_TRAIN, epochs=1, grid_update_every=2))
    result = training.train(store, tmp_path / "model.pt", preset, preset_name="micro", device="cpu",
                            download=False, log=lambda *_: None)
    assert math.isfinite(result.best["val_bce"])


def test_bad_training_input_is_a_clear_error(tmp_path):
    odd = tmp_path / "odd.h5"
    write_map_store(odd, {"train": {"maps": np.zeros((4, 10, 12))}, "val": {"maps": np.zeros((2, 10, 12))}})
    with pytest.raises(InputError, match="square"):
        run(odd, tmp_path / "m.pt", 1)
    with pytest.raises(InputError, match="no such file"):
        run(tmp_path / "absent.h5", tmp_path / "m.pt", 1)
    with pytest.raises(InputError, match="--resume: no checkpoint"):
        run(odd, tmp_path / "none.pt", 1, resume=True)
    with pytest.raises(InputError, match="unknown preset"):
        get_preset("huge")
    with pytest.raises(InputError, match="no CUDA GPU|cuda"):
        if torch.cuda.is_available():
            raise InputError("cuda present: nothing to check")
        training.resolve_device("cuda")


def test_the_vit_backbone_trains_too(store, tmp_path):
    preset = Preset(replace(MICRO, backbone="vit"), replace(MICRO_TRAIN, epochs=1))
    result = training.train(store, tmp_path / "vit.pt", preset, preset_name="micro", device="cpu",
                            download=False, log=lambda *_: None)
    saved = read_checkpoint(result.best_path)
    assert saved["model_config"]["backbone"] == "vit"
    assert not any("kan" in key for key in saved["model_state"] if key.startswith("encoder."))


def test_export_keeps_what_inference_needs(store, tmp_path):
    from vikpath.model.checkpoint import export_for_inference
    from vikpath.model.inference import load_model, predict_prob_maps

    result = run(store, tmp_path / "model.pt", 1)
    export_for_inference(result.best_path, tmp_path / "small.pt")
    small = read_checkpoint(tmp_path / "small.pt")
    assert "optimizer_state" not in small and small["epoch"] == 1
    assert (tmp_path / "small.pt").stat().st_size < result.best_path.stat().st_size
    maps = random_maps(2)
    np.testing.assert_array_equal(predict_prob_maps(load_model(result.best_path), maps),
                                  predict_prob_maps(load_model(tmp_path / "small.pt"), maps))


@pytest.mark.skipif(not torch.distributed.is_available(), reason="torch built without distributed support")
def test_two_processes_train_through_torchrun(store, tmp_path):
    """DistributedDataParallel on CPU (gloo): two processes share the batch
    and rank 0 writes one checkpoint that records the world size."""
    import subprocess
    import sys

    code = ("import sys; from dataclasses import replace; from vikpath.model import training; "
            "from vikpath.model.presets import Preset; "
            "sys.path.insert(0, 'tests/model'); from test_model_training import MICRO, MICRO_TRAIN; "
            f"training.train({str(store)!r}, {str(tmp_path / 'ddp.pt')!r}, Preset(MICRO, replace(MICRO_TRAIN, epochs=1)), "
            "preset_name='micro', device='cpu', download=False, log=print)")
    script = tmp_path / "ddp_run.py"
    script.write_text(code)
    env = {**__import__("os").environ, "OMP_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_port",
                           "29731", str(script)], capture_output=True, text=True, env=env, timeout=120,
                          cwd=str(__import__("pathlib").Path(__file__).resolve().parents[2]))
    assert done.returncode == 0, done.stderr[-2000:]
    saved = read_checkpoint(tmp_path / "ddp.pt")
    assert saved["world_size"] == 2 and saved["epoch"] == 1
    assert saved["step"] == 4            # 32 maps / (4 per rank x 2 ranks)


# -- our options: the visible cells' loss, unmasked maps, the selection figure, several stores ------

def test_visible_bce_counts_only_visible_cells_and_adds_to_the_loss_by_its_weight():
    rng = np.random.default_rng(1)
    p = rng.uniform(0.01, 0.99, (2, 8, 8))
    t = rng.uniform(0, 1, (2, 8, 8))
    visible = (rng.random((2, 8, 8)) > 0.3).astype(np.float32)
    expected = -(t * np.log(p) + (1 - t) * np.log(1 - p))[visible == 1].mean()
    assert float(losses.visible_bce(torch.tensor(p), torch.tensor(t), torch.tensor(visible))) == \
        pytest.approx(expected, rel=1e-5)

    from contextlib import nullcontext
    torch.manual_seed(0)
    network = ProbabilityMapNetwork(replace(MICRO, mask_channel=True)).eval()
    batch = training.make_batch(random_maps(4), np.random.default_rng(0), MICRO_TRAIN, torch.device("cpu"))
    with torch.no_grad():
        paper = training.compute_losses(network, *batch, MICRO_TRAIN, training.Teachers(), nullcontext)
        ours = training.compute_losses(network, *batch, replace(MICRO_TRAIN, visible_weight=0.5),
                                       training.Teachers(), nullcontext)
    assert "visible" not in paper
    assert float(ours["total"]) == pytest.approx(float(paper["total"]) + 0.5 * float(ours["visible"]), rel=1e-6)


def test_unmasked_fraction_feeds_that_share_of_maps_whole():
    maps = random_maps(400)
    _, visible, _ = training.make_batch(maps, np.random.default_rng(0), replace(MICRO_TRAIN, unmasked_fraction=0.5),
                                        torch.device("cpu"))
    whole = visible.flatten(1).min(dim=1).values == 1
    assert 0.4 < float(whole.float().mean()) < 0.6
    masked_share = 1 - visible[~whole].mean()
    assert 0.14 <= float(masked_share) <= 0.21


def test_training_on_two_stores_with_selection_by_the_unmasked_mse(tmp_path):
    first, second = tmp_path / "a.h5", tmp_path / "b.h5"
    write_map_store(first, {"train": {"maps": random_maps(16)}, "val": {"maps": random_maps(4, seed=1)}})
    write_map_store(second, {"train": {"maps": random_maps(8, seed=2)}, "val": {"maps": random_maps(4, seed=3)}})
    preset = Preset(replace(MICRO, mask_channel=True, head_skip=True),
                    replace(MICRO_TRAIN, epochs=2, visible_weight=1.0, unmasked_fraction=0.25,
                            select_by="val_unmasked_mse"))
    result = training.train([first, second], tmp_path / "m.pt", preset, preset_name="micro", device="cpu",
                            download=False, log=lambda *_: None)
    saved = read_checkpoint(result.best_path)
    assert saved["data"]["train_maps"] == 24 and saved["data"]["val_maps"] == 8
    assert saved["data"]["paths"] == [str(first), str(second)]
    assert saved["best"]["val_unmasked_mse"] == min(h["val_unmasked_mse"] for h in saved["history"])
    assert saved["model_config"]["mask_channel"] and saved["train_config"]["select_by"] == "val_unmasked_mse"
    odd = tmp_path / "odd.h5"
    write_map_store(odd, {"train": {"maps": np.zeros((4, 8, 8))}, "val": {"maps": np.zeros((2, 8, 8))}})
    with pytest.raises(InputError, match="one map size"):
        training.train([first, odd], tmp_path / "n.pt", preset, preset_name="micro", device="cpu",
                       download=False, log=lambda *_: None)
    with pytest.raises(InputError, match="--select-by psnr: use val_bce or val_unmasked_mse"):
        training.train(first, tmp_path / "n.pt", Preset(MICRO, replace(MICRO_TRAIN, select_by="psnr")),
                       preset_name="micro", device="cpu", download=False, log=lambda *_: None)


def test_init_fine_tunes_a_model_with_a_fresh_schedule(store, tmp_path):
    """--init: the network and its weights from the file (a run with lr
    as good as 0 leaves them as they were), the preset's training settings,
    the epochs counted afresh; with --resume it is refused."""
    first = run(store, tmp_path / "a.pt", 1)
    preset = Preset(MICRO, replace(MICRO_TRAIN, epochs=1, lr=1e-12, min_lr=1e-12, mask_ratio=(0.3, 0.4)))
    tuned = training.train(store, tmp_path / "b.pt", preset, preset_name="micro", device="cpu", download=False,
                           log=lambda *_: None, init=first.best_path)
    saved = read_checkpoint(tuned.last_path)
    assert saved["epoch"] == 1 and saved["initialised_from"] == str(first.best_path)
    assert saved["train_config"]["mask_ratio"] == [0.3, 0.4]
    for key, value in read_checkpoint(first.best_path)["model_state"].items():
        assert torch.allclose(value, saved["model_state"][key], atol=1e-6), key
    with pytest.raises(InputError, match="--init and --resume"):
        training.train(store, tmp_path / "b.pt", preset, preset_name="micro", device="cpu", download=False,
                       log=lambda *_: None, init=first.best_path, resume=True)


def test_mask_ratio_and_lr_out_of_range_are_refused(store, tmp_path):
    for change, words in (({"mask_ratio": (0.5, 0.2)}, "--mask-ratio must be LOW,HIGH .* got 0.5,0.2"),
                          ({"mask_ratio": (0.2, 1.0)}, "--mask-ratio"), ({"lr": 0.0}, "--lr must be")):
        preset = Preset(MICRO, replace(MICRO_TRAIN, epochs=1, **change))
        with pytest.raises(InputError, match=words):
            training.train(store, tmp_path / "m.pt", preset, preset_name="micro", device="cpu", download=False,
                           log=lambda *_: None)


@pytest.mark.parametrize("change, words", [
    ({"mask_ratio": (0.0, 0.0)}, r"--mask-ratio 0,0 hides no cell.*nothing would be learned"),
    ({"mask_ratio": (0.0, 0.001)}, r"--mask-ratio 0,0.001 hides no cell of a map of 256 cells"),
    ({"unmasked_fraction": 1.0}, r"--unmasked-fraction 1 feeds every map with no cell hidden"),
    ({"mask_ratio": (0.0, 0.0), "visible_weight": 1.0}, r"--select-by val_bce .* hides none"),
])
def test_settings_that_train_on_nothing_are_refused_before_training(store, tmp_path, change, words):
    """Training scores the hidden cells (and the visible ones only with a
    visible weight): a setting that hides none trained 'loss 0.0000' epochs
    and saved a 'best model'; it is refused, also when fine-tuning."""
    preset = Preset(MICRO, replace(MICRO_TRAIN, epochs=1, **change))
    with pytest.raises(InputError, match=words):
        training.train(store, tmp_path / "m.pt", preset, preset_name="micro", device="cpu", download=False,
                       log=lambda *_: None)
    assert not (tmp_path / "m.pt").exists()


def test_a_mask_ratio_of_zero_trains_when_the_visible_cells_are_scored(store, tmp_path):
    """With --visible-weight > 0 and --select-by val_unmasked_mse a run that
    hides nothing still learns (R(I) of the visible cells): allowed."""
    preset = Preset(MICRO, replace(MICRO_TRAIN, epochs=1, mask_ratio=(0.0, 0.0), visible_weight=1.0,
                                   select_by="val_unmasked_mse"))
    result = training.train(store, tmp_path / "m.pt", preset, preset_name="micro", device="cpu", download=False,
                            log=lambda *_: None)
    assert read_checkpoint(result.best_path)["history"][0]["train_loss"] > 0
