"""The Vision Mamba (``mamba``) backbone: the encoder's shape, the selective
scan against a naive loop and by gradcheck, bidirectionality, gradients,
training through the training code and reloading, and bad backbone names."""

import math
from contextlib import nullcontext
from dataclasses import replace

import h5py
import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="needs torch (the train extra; .ci/run installs the CPU build)")
from test_model_training import MICRO, MICRO_TRAIN, random_maps
from typer.testing import CliRunner

from vikpath.cli.app import app
from vikpath.core.errors import InputError
from vikpath.io.store import write_map_store
from vikpath.model import mamba, training
from vikpath.model.checkpoint import read_checkpoint, save_checkpoint
from vikpath.model.inference import load_model, predict_prob_maps
from vikpath.model.mamba import BiMamba, VisionMamba, selective_scan
from vikpath.model.network import ProbabilityMapNetwork
from vikpath.model.presets import Preset, get_preset

MAMBA = replace(MICRO, backbone="mamba")


@pytest.fixture
def store(tmp_path):
    path = tmp_path / "maps.h5"
    write_map_store(path, {"train": {"maps": random_maps(32)}, "val": {"maps": random_maps(8, seed=1)}})
    return path


def micro_encoder(**kwargs):
    torch.manual_seed(0)
    return VisionMamba(image_size=16, patch_size=4, dim=16, depth=2, **kwargs).eval()


def naive_scan(u, delta, A, B, C, D):
    """The S6 recurrence written out: one channel, one state entry, one time
    step at a time, in Python floats (float64 tensors in, nested lists out)."""
    sets, batch, length, inner = u.shape
    state = A.shape[-1]
    out = np.zeros(u.shape)
    for s in range(sets):
        for b in range(batch):
            for e in range(inner):
                h = [0.0] * state
                for t in range(length):
                    d, x = float(delta[s, b, t, e]), float(u[s, b, t, e])
                    y = float(D[s, e]) * x
                    for n in range(state):
                        h[n] = math.exp(d * float(A[s, e, n])) * h[n] + d * float(B[s, b, t, n]) * x
                        y += float(C[s, b, t, n]) * h[n]
                    out[s, b, t, e] = y
    return out


def scan_inputs(sets=2, batch=3, length=6, inner=4, state=5, seed=0, dtype=torch.float64):
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(sets, batch, length, inner, generator=g, dtype=dtype),
            torch.rand(sets, batch, length, inner, generator=g, dtype=dtype) * 0.8 + 0.05,
            -torch.rand(sets, inner, state, generator=g, dtype=dtype) * 3 - 0.1,
            torch.randn(sets, batch, length, state, generator=g, dtype=dtype),
            torch.randn(sets, batch, length, state, generator=g, dtype=dtype),
            torch.randn(sets, inner, generator=g, dtype=dtype)]


def test_tokens_have_the_encoders_shape_and_depend_on_the_input():
    encoder = micro_encoder()
    occupancy = (torch.rand(2, 1, 16, 16, generator=torch.Generator().manual_seed(1)) < 0.3).float()
    with torch.no_grad():
        tokens = encoder(occupancy)
        assert tokens.shape == (2, 16, 16) and torch.isfinite(tokens).all()
        # the final LayerNorm (fresh: weight 1, bias 0): every token has mean 0, variance 1
        torch.testing.assert_close(tokens.mean(-1), torch.zeros(2, 16), atol=1e-5, rtol=0)
        torch.testing.assert_close(tokens.var(-1, unbiased=False), torch.ones(2, 16), atol=1e-3, rtol=0)
        assert not torch.allclose(tokens[0], tokens[1], atol=1e-3)
        changed = occupancy.clone()
        changed[0, 0, 9, 9] = 1 - changed[0, 0, 9, 9]
        assert not torch.allclose(encoder(changed)[0], tokens[0], atol=1e-4)
        # other map sizes: the positional embedding is resized, one token per patch
        assert encoder(torch.zeros(1, 1, 24, 32)).shape == (1, 48, 16)


@pytest.mark.parametrize("chunk", [1, mamba.CPU_CHUNK_ELEMENTS])
def test_the_selective_scan_equals_a_naive_loop(monkeypatch, chunk):
    monkeypatch.setattr(mamba, "CPU_CHUNK_ELEMENTS", chunk)      # 1: one batch row at a time
    inputs = scan_inputs()
    expected = naive_scan(*inputs)
    np.testing.assert_allclose(selective_scan(*inputs).numpy(), expected, rtol=1e-12, atol=1e-12)
    single = [x.float() for x in inputs]
    np.testing.assert_allclose(selective_scan(*single).numpy(), expected, rtol=1e-4, atol=1e-5)
    # the state is carried: without token 0, the output at token 1 is another
    later = [x[:, :, 1:] if x.ndim == 4 else x for x in inputs]
    assert not np.allclose(selective_scan(*later).numpy()[:, :, 0], expected[:, :, 1], atol=1e-3)


@pytest.mark.parametrize("chunk", [1, mamba.CPU_CHUNK_ELEMENTS])
def test_the_scans_hand_written_backward_is_the_true_gradient(monkeypatch, chunk):
    monkeypatch.setattr(mamba, "CPU_CHUNK_ELEMENTS", chunk)
    inputs = [x.requires_grad_() for x in scan_inputs(batch=2, length=5, inner=3, state=4, seed=3)]
    assert torch.autograd.gradcheck(selective_scan, inputs)


def test_bimamba_sees_both_directions():
    torch.manual_seed(0)
    mixer = BiMamba(8)
    x = torch.randn(2, 10, 8)

    def changed(token):
        y = x.clone()
        y[:, token] += 10.0
        return y

    def change(y):
        """How much each output token moves, (10,)."""
        return (mixer(y) - mixer(x)).abs().amax(dim=(0, 2))

    with torch.no_grad():
        # a fresh model's Delta is small (0.001-0.1), so a far token's effect
        # is small, but far above float32 rounding (the silenced cases below are 0)
        assert change(changed(-1))[0] > 1e-6          # the last token reaches the first output
        assert change(changed(0))[-1] > 1e-6
        # each direction alone is causal in its own order: silence one branch
        # (its convolution then gives SiLU(0) = 0, so it adds exactly nothing)
        forward_only, backward_only = mixer.backward_branch, mixer.forward_branch
        for silenced, token, unmoved, moved in ((forward_only, 5, slice(0, 5), slice(5, 10)),
                                                (backward_only, 4, slice(5, 10), slice(0, 5))):
            kept = {k: v.clone() for k, v in silenced.conv1d.state_dict().items()}
            silenced.conv1d.weight.zero_()
            silenced.conv1d.bias.zero_()
            moves = change(changed(token))
            assert (moves[unmoved] == 0).all() and (moves[moved] > 1e-6).all(), moves
            silenced.conv1d.load_state_dict(kept)
        assert change(changed(-1))[0] > 1e-6          # restored


def test_the_encoders_first_token_sees_the_last_patch():
    encoder = micro_encoder(drop_path=0.0)
    occupancy = torch.zeros(1, 1, 16, 16)
    changed = occupancy.clone()
    changed[0, 0, 12:, 12:] = 1.0                               # the last patch (row-major)
    with torch.no_grad():
        before, after = encoder(occupancy), encoder(changed)
    assert not torch.allclose(before[0, 0], after[0, 0], atol=1e-5)


def test_the_scan_stays_float32_under_mixed_precision(monkeypatch):
    torch.manual_seed(0)
    network = ProbabilityMapNetwork(MAMBA).eval()
    occupancy = torch.tensor(random_maps(2), dtype=torch.float32)[:, None]
    dtypes = []
    real = mamba._SelectiveScan.apply
    monkeypatch.setattr(mamba._SelectiveScan, "apply", lambda *args: (dtypes.append({a.dtype for a in args}),
                                                                      real(*args))[1])
    with torch.no_grad():
        full = network(occupancy)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            mixed = network(occupancy)
    assert dtypes and all(seen == {torch.float32} for seen in dtypes)
    assert mixed.dtype == torch.float32 and float((mixed - full).abs().max()) < 0.05


def test_gradients_reach_every_parameter():
    torch.manual_seed(0)
    network = ProbabilityMapNetwork(MAMBA).eval()              # eval: no drop-path noise
    occupancy = torch.tensor(random_maps(4), dtype=torch.float32)[:, None]
    prob, student = network(occupancy, with_embedding=True)
    weights = torch.rand(prob.shape, generator=torch.Generator().manual_seed(2))
    ((prob * weights).sum() + student.square().sum()).backward()
    names = [name for name, _ in network.named_parameters()]
    assert any(name.endswith("forward_branch.A_log") for name in names)
    assert any(name.endswith("backward_branch.D") for name in names)
    for name, parameter in network.named_parameters():
        assert parameter.grad is not None and torch.isfinite(parameter.grad).all(), name
        assert parameter.grad.abs().sum() > 0, name


def test_a_mamba_network_trains_and_reloads_with_identical_predictions(store, tmp_path):
    preset = Preset(MAMBA, replace(MICRO_TRAIN, epochs=1))
    result = training.train(store, tmp_path / "trained.pt", preset, preset_name="micro", device="cpu",
                            download=False, log=lambda *_: None)
    saved = read_checkpoint(result.best_path)
    assert saved["model_config"]["backbone"] == "mamba" and math.isfinite(result.best["val_bce"])
    torch.manual_seed(MICRO_TRAIN.seed)
    initial = ProbabilityMapNetwork(MAMBA).state_dict()
    assert not torch.equal(saved["model_state"]["encoder.blocks.0.mixer.in_proj.weight"],
                           initial["encoder.blocks.0.mixer.in_proj.weight"])           # it did train
    assert load_model(result.best_path).config.backbone == "mamba"

    # one step of the training code path by hand, then save, reload, compare
    torch.manual_seed(0)
    network = ProbabilityMapNetwork(MAMBA)
    optimizer = torch.optim.AdamW(network.parameters(), lr=3e-3)
    occupancy, visible, target = training.make_batch(random_maps(8), np.random.default_rng(0), MICRO_TRAIN,
                                                     torch.device("cpu"))
    before = {k: v.clone() for k, v in network.state_dict().items()}
    terms = training.compute_losses(network, occupancy, visible, target, MICRO_TRAIN, training.Teachers(),
                                    nullcontext)
    optimizer.zero_grad()
    terms["total"].backward()
    optimizer.step()
    assert not torch.equal(before["encoder.blocks.1.mixer.backward_branch.A_log"],
                           network.state_dict()["encoder.blocks.1.mixer.backward_branch.A_log"])
    path = tmp_path / "one-step.pt"
    save_checkpoint(path, {"model_config": MAMBA.to_dict(), "model_state": network.state_dict()})
    reloaded = load_model(path)
    assert reloaded.engine == "torch" and isinstance(reloaded.network.encoder, VisionMamba)
    network.eval()
    for maps in (random_maps(3, seed=5), random_maps(2, size=16, seed=6)[:, :13, :10]):
        np.testing.assert_array_equal(predict_prob_maps(reloaded, maps), predict_prob_maps(network, maps))


def test_probmap_command_runs_a_mamba_model(tmp_path):
    torch.manual_seed(0)
    network = ProbabilityMapNetwork(MAMBA)
    save_checkpoint(tmp_path / "m.pt", {"model_config": MAMBA.to_dict(), "model_state": network.state_dict()})
    maps = random_maps(3, size=20, seed=4)
    write_map_store(tmp_path / "maps.h5", {"test": {"maps": maps}})
    result = CliRunner().invoke(app, ["probmap", str(tmp_path / "maps.h5"), "--model", str(tmp_path / "m.pt"),
                                      "--out", str(tmp_path / "P.h5"), "--device", "cpu"])
    assert result.exit_code == 0, result.output
    with h5py.File(tmp_path / "P.h5") as handle:
        P = handle["test/P"][...]
    np.testing.assert_allclose(P, predict_prob_maps(load_model(tmp_path / "m.pt"), maps), atol=1e-6)


def test_the_tiny_presets_three_encoders_are_alike_in_size():
    counts = {}
    for backbone in ("kansformer", "vit", "mamba"):
        model = get_preset("tiny", backbone=backbone).model
        assert replace(model, backbone="kansformer") == get_preset("tiny").model    # same preset otherwise
        counts[backbone] = sum(p.numel() for p in ProbabilityMapNetwork(model).encoder.parameters())
    assert counts == {"kansformer": 239_808, "vit": 208_320, "mamba": 171_712}    # docs/model.md


def test_unknown_backbones_are_clear_errors(store, tmp_path):
    with pytest.raises(InputError, match=r"unknown backbone 'nope'; use kansformer, vit or mamba"):
        get_preset("tiny", backbone="nope")
    result = CliRunner().invoke(app, ["train", str(store), "--out", str(tmp_path / "m.pt"), "--backbone", "nope"])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vikpath: error:") and "'nope'" in lines[0], result.stderr
    assert not (tmp_path / "m.pt").exists()
