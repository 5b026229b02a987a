"""The torch-free numpy engine: each layer against torch's, the whole network
against the torch network (random models, every bundled model, the MP val
split), and the engine choice."""

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="needs torch (the train extra; .ci/run installs the CPU build)")
from hypothesis import given, settings
from hypothesis import strategies as st

from vikpath.core.errors import InputError
from vikpath.model import inference, numpy_layers
from vikpath.model.checkpoint import save_checkpoint
from vikpath.model.network import ProbabilityMapNetwork
from vikpath.model.presets import ModelConfig

PARITY = 1e-4   # the bound on P, max abs


# -- layers -----------------------------------------------------------------------

def test_gelu_matches_the_exact_erf_form():
    x = np.concatenate([np.linspace(-12, 12, 200001), [0.0, -0.0, 1e-30, -1e-30, 80.0, -80.0]]).astype(np.float32)
    exact = np.array([0.5 * v * (1 + math.erf(v / math.sqrt(2))) for v in x.astype(np.float64)])
    got = numpy_layers.gelu_(x.copy())
    assert np.abs(got - exact).max() < 1.5e-6
    assert np.all(np.isfinite(got))


@settings(max_examples=25, deadline=None)
@given(batch=st.integers(1, 3), c_in=st.integers(1, 5), c_out=st.integers(1, 5),
       height=st.integers(1, 12), width=st.integers(1, 12), activation=st.sampled_from([0, 1, 2]),
       seed=st.integers(0, 2 ** 16))
def test_conv3x3_matches_torch(batch, c_in, c_out, height, width, activation, seed):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((batch, c_in, height, width)).astype(np.float32)
    weight = rng.standard_normal((c_out, c_in, 3, 3)).astype(np.float32)
    bias = rng.standard_normal(c_out).astype(np.float32)
    expected = torch.nn.functional.conv2d(torch.from_numpy(x), torch.from_numpy(weight), torch.from_numpy(bias),
                                          padding=1)
    expected = {0: expected, 1: torch.nn.functional.gelu(expected), 2: torch.relu(expected)}[activation].numpy()
    np.testing.assert_allclose(numpy_layers.conv3x3(x, weight, bias, activation), expected, atol=2e-5, rtol=1e-5)


def test_layer_norm_and_attention_match_torch():
    rng = np.random.default_rng(1)
    x = rng.standard_normal((3, 10, 16)).astype(np.float32)
    gamma, beta = rng.standard_normal(16).astype(np.float32), rng.standard_normal(16).astype(np.float32)
    expected = torch.nn.functional.layer_norm(torch.from_numpy(x), (16,), torch.from_numpy(gamma),
                                              torch.from_numpy(beta)).numpy()
    np.testing.assert_allclose(numpy_layers.layer_norm(x, gamma, beta), expected, atol=2e-6)


@pytest.mark.parametrize("heads, tokens, spread", [(4, 64, 1.0), (2, 7, 1.0), (1, 1, 1.0), (4, 64, 60.0)])
def test_self_attention_matches_torch(heads, tokens, spread):
    """The numpy attention against the torch module on random weights; with
    ``spread`` 60 the logits reach the thousands, where an exp without the
    row-max shift overflows."""
    from vikpath.model.kansformer import SelfAttention

    torch.manual_seed(3)
    module = SelfAttention(32, heads)
    x = torch.randn(3, tokens, 32) * spread
    with torch.no_grad():
        torch_float32 = module(x).numpy()
        exact = module.double()(x.double()).numpy()
        module.float()
    state = {key: value.numpy() for key, value in module.state_dict().items()}
    got = numpy_layers.self_attention(x.numpy(), heads, np.ascontiguousarray(state["qkv.weight"].T),
                                      state["qkv.bias"], np.ascontiguousarray(state["proj.weight"].T),
                                      state["proj.bias"])
    assert np.all(np.isfinite(got))
    # The tolerance is float32's own error on this input: torch's float32
    # output against the same module in float64. With logits in the
    # thousands (spread 60) a logit's rounding alone is ~1e-4, and the
    # softmax passes it on to the output times |v|: torch 2.13 and 2.14 sum
    # in different orders and land 1e-3 apart, so no fixed atol fits both.
    # The numpy engine must be no further from the exact answer than twice
    # torch's float32 error (plus a few ulps of the output's scale).
    torch_error = np.abs(torch_float32 - exact).max()
    assert np.abs(got - exact).max() <= 2 * torch_error + 8 * np.finfo(np.float32).eps * np.abs(exact).max()


@pytest.mark.filterwarnings("error")  # exp(-x) overflows below -88: no RuntimeWarning for it
def test_silu_matches_torch_over_its_range():
    x = np.concatenate([np.linspace(-100, 100, 20001), [0.0, -0.0, 1e-30, 88.0, -88.0, -104.0, 104.0]]).astype(np.float32)
    expected = torch.nn.functional.silu(torch.from_numpy(x)).numpy()
    got = numpy_layers.silu(x.reshape(4, -1)).reshape(-1)
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, expected, atol=1e-6, rtol=1e-6)


@pytest.mark.parametrize("size_in, size_out", [(8, 4), (8, 13), (4, 4), (8, 1), (2, 7)])
def test_bicubic_resize_matches_torch_interpolate(size_in, size_out):
    table = np.random.default_rng(2).standard_normal((size_in, size_in + 1, 5)).astype(np.float32)
    expected = torch.nn.functional.interpolate(torch.from_numpy(table).permute(2, 0, 1)[None],
                                               size=(size_out, size_out + 2), mode="bicubic",
                                               align_corners=False)[0].permute(1, 2, 0).numpy()
    np.testing.assert_allclose(numpy_layers.resize_table(table, size_out, size_out + 2), expected, atol=1e-5)


# -- whole networks -----------------------------------------------------------------

def _network(config: ModelConfig, seed: int, *, spread_grid: bool = False) -> ProbabilityMapNetwork:
    torch.manual_seed(seed)
    network = ProbabilityMapNetwork(config).eval()
    with torch.no_grad():   # trained-looking weights: larger spline terms than at initialisation
        for layer in network.kan_layers():
            layer.spline_coefficients.mul_(5.0)
        if spread_grid:     # knots from data, so the general Cox-de Boor basis is used
            for layer in network.kan_layers():
                layer.update_grid(torch.randn(256, layer.in_features) * 0.7)
    return network


def _saved(tmp_path, network: ProbabilityMapNetwork, name: str):
    path = tmp_path / name
    save_checkpoint(path, {"model_config": network.config.to_dict(), "model_state": network.state_dict()})
    return path


MICRO = dict(image_size=16, patch_size=4, dim=16, depth=2, heads=2, head_hidden=32, head_out=16,
             conv_channels=(8, 4, 3), student_dim=32)


@pytest.mark.parametrize("backbone, spread_grid", [("kansformer", False), ("kansformer", True), ("vit", False)])
@pytest.mark.parametrize("shape", [(16, 16), (13, 10), (5, 30), (40, 23)])
def test_numpy_engine_equals_torch_on_random_models(tmp_path, backbone, spread_grid, shape):
    network = _network(ModelConfig(backbone=backbone, **MICRO), seed=len(shape) + shape[0], spread_grid=spread_grid)
    path = _saved(tmp_path, network, "m.pt")
    maps = (np.random.default_rng(shape[0]).random((4,) + shape) < 0.3).astype(np.uint8)
    fast = inference.load_model(path)
    reference = inference.load_model(path, engine="torch")
    assert fast.engine == "numpy" and reference.engine == "torch"
    got, expected = inference.predict_prob_maps(fast, maps), inference.predict_prob_maps(reference, maps)
    assert np.abs(got - expected).max() < PARITY
    # and the score maps themselves, before the normalisation can hide an offset
    if max(shape) <= 16:
        np.testing.assert_allclose(fast.scores(maps.astype(np.float32)),
                                   reference.scores(maps.astype(np.float32)), atol=1e-5)


@pytest.mark.parametrize("mask_channel, head_skip", [(True, False), (False, True), (True, True)])
@pytest.mark.parametrize("shape", [(16, 16), (13, 21)])
def test_numpy_engine_equals_torch_with_our_mask_channel_and_head_skip(tmp_path, mask_channel, head_skip, shape):
    config = ModelConfig(mask_channel=mask_channel, head_skip=head_skip, **MICRO)
    network = _network(config, seed=7 + shape[1])
    with torch.no_grad():   # make the options' weights count, so a wrong wiring cannot pass
        network.encoder.patch_embed.weight.mul_(3.0)
        network.head.convs[0].weight.mul_(3.0)
    path = _saved(tmp_path, network, "m.pt")
    maps = (np.random.default_rng(shape[1]).random((3,) + shape) < 0.3).astype(np.uint8)
    fast, reference = inference.load_model(path), inference.load_model(path, engine="torch")
    assert fast.engine == "numpy"
    np.testing.assert_allclose(fast.scores(maps.astype(np.float32)), reference.scores(maps.astype(np.float32)),
                               atol=1e-5)
    assert np.abs(inference.predict_prob_maps(fast, maps) - inference.predict_prob_maps(reference, maps)).max() < PARITY


@pytest.mark.parametrize("head_skip", [False, True])
@pytest.mark.parametrize("shape", [(16, 16), (13, 21), (40, 23)])
def test_numpy_engine_equals_torch_told_a_mask(tmp_path, head_skip, shape):
    """A visibility mask per map (hidden cells in Î and in the mask channel,
    the head skip's second plane), windows included (40 x 23 > 16): both
    engines agree, on the scores and on P, and the mask changes P (so a
    numpy engine that dropped it could not pass)."""
    network = _network(ModelConfig(mask_channel=True, head_skip=head_skip, **MICRO), seed=11 + shape[0])
    with torch.no_grad():
        network.encoder.patch_embed.weight.mul_(3.0)
        network.head.convs[0].weight.mul_(3.0)
    path = _saved(tmp_path, network, "m.pt")
    rng = np.random.default_rng(shape[0])
    maps = (rng.random((3,) + shape) < 0.3).astype(np.uint8)
    visible = (rng.random((3,) + shape) < 0.7).astype(np.uint8)
    visible[1] = 1  # one map of the batch fully observed
    fast, reference = inference.load_model(path), inference.load_model(path, engine="torch")
    if max(shape) <= 16:
        hidden_free = (maps * visible).astype(np.float32)
        np.testing.assert_allclose(fast.scores(hidden_free, visible.astype(np.float32)),
                                   reference.scores(hidden_free, visible.astype(np.float32)), atol=1e-5)
    told = inference.predict_prob_maps(fast, maps, visible=visible)
    assert np.abs(told - inference.predict_prob_maps(reference, maps, visible=visible)).max() < PARITY
    unmasked = inference.predict_prob_maps(fast, maps * visible)
    assert np.abs(told[0] - unmasked[0]).max() > 1e-3
    np.testing.assert_array_equal(told[1], unmasked[1])  # all observed: the P of no mask


def test_the_bundled_model_told_a_mask_agrees_with_torch():
    from vikpath.model.masking import group_mask

    rng = np.random.default_rng(22)
    maps = (rng.random((8, 64, 64)) < 0.2).astype(np.uint8)
    visible = np.stack([group_mask(64, 64, rng, ratio=(0.25, 0.3)) for _ in maps])
    fast, reference = inference.load_model(None), inference.load_model(None, engine="torch")
    assert np.abs(inference.predict_prob_maps(fast, maps, visible=visible)
                  - inference.predict_prob_maps(reference, maps, visible=visible)).max() < PARITY
    big, big_visible = np.tile(maps[0], (2, 2))[:, :100], np.tile(visible[0], (2, 2))[:, :100]  # windowed
    assert np.abs(inference.predict_prob_maps(fast, big, visible=big_visible)
                  - inference.predict_prob_maps(reference, big, visible=big_visible)).max() < PARITY


def test_a_mask_channel_model_sees_the_mask():
    """Masked cells read free in Î, but with the mask channel the network
    can tell them from free ones; without it, it cannot."""
    maps = torch.zeros((1, 1, 16, 16))
    visible = torch.ones_like(maps)
    visible[..., 4:8, 4:8] = 0
    for mask_channel, differs in ((True, True), (False, False)):
        network = _network(ModelConfig(mask_channel=mask_channel, head_skip=True, **MICRO), seed=3)
        with torch.no_grad():
            seen_masked = network(maps, visible=visible)
            seen_whole = network(maps)
        assert bool((seen_masked - seen_whole).abs().max() > 1e-4) is differs


def _bundled_model_files():
    from vikpath.model.inference import BUNDLED_MODEL_NAME, bundled_model_path

    files = sorted(bundled_model_path().parent.glob("vikpath-*.pt"))
    assert bundled_model_path().parent / BUNDLED_MODEL_NAME in files
    return files


@pytest.mark.parametrize("path", _bundled_model_files(), ids=lambda p: p.name)
def test_numpy_engine_equals_torch_on_every_bundled_model(path):
    rng = np.random.default_rng(39)
    maps = (rng.random((16, 64, 64)) < rng.uniform(0.05, 0.5, (16, 1, 1))).astype(np.uint8)
    fast, reference = inference.load_model(path), inference.load_model(path, engine="torch")
    for stack in (maps, maps[:, :32, :32], maps[:3, :50, :37]):
        assert np.abs(inference.predict_prob_maps(fast, stack) - inference.predict_prob_maps(reference, stack)).max() < PARITY
    big = (rng.random((150, 130)) < 0.25).astype(np.uint8)     # windowed in both engines
    assert np.abs(inference.predict_prob_maps(fast, big) - inference.predict_prob_maps(reference, big)).max() < PARITY


def test_numpy_engine_equals_torch_on_the_mp_val_split(shared_data):
    from vikpath.data.neural_astar import read_neural_astar

    files = sorted((shared_data / "mpd").glob("*_032_moore_c8.npz"))
    maps = np.concatenate([read_neural_astar(f, "val").maps for f in files]).astype(np.uint8)
    fast, reference = inference.load_model(None), inference.load_model(None, engine="torch")
    worst = np.abs(inference.predict_prob_maps(fast, maps) - inference.predict_prob_maps(reference, maps)).max()
    assert len(maps) >= 800 and worst < PARITY


# -- engine choice and errors ---------------------------------------------------------

def test_mamba_runs_on_torch_and_the_numpy_engine_says_why_not(tmp_path):
    config = ModelConfig(backbone="mamba", **{k: v for k, v in MICRO.items() if k != "heads"})
    path = _saved(tmp_path, _network(config, 0), "mamba.pt")
    assert inference.load_model(path).engine == "torch"
    with pytest.raises(InputError, match="mamba backbone runs only with torch"):
        inference.load_model(path, engine="numpy")


def test_unreadable_and_misfitting_files_are_one_line_errors(tmp_path):
    legacy = tmp_path / "legacy.pt"
    network = _network(ModelConfig(**MICRO), 0)
    torch.save({"format": "vikpath-model", "format_version": 1, "model_config": network.config.to_dict(),
                "model_state": network.state_dict()}, legacy, _use_new_zipfile_serialization=False)
    with pytest.raises(InputError, match=r"legacy.*needs torch") as caught:
        inference.load_model(legacy, engine="numpy")
    assert "\n" not in str(caught.value)
    assert inference.load_model(legacy, engine="torch").engine == "torch"   # torch still reads it
    state = network.state_dict()
    state["head.convs.1.weight"] = state["head.convs.1.weight"][:, :2]
    bad = tmp_path / "bad.pt"
    save_checkpoint(bad, {"model_config": network.config.to_dict(), "model_state": state})
    with pytest.raises(InputError, match=r"head.convs.1.weight.*shape"):
        inference.load_model(bad)
    with pytest.raises(InputError, match="unknown inference engine"):
        inference.load_model(legacy, engine="onnx")
    with pytest.raises(InputError, match="CPU only"):
        inference.load_model(legacy, engine="numpy", device="cuda")


def test_a_forked_child_predicts_like_its_parent():
    """eval forks its workers after computing P in the parent; the child has
    none of the parent's pool threads and must not wait on them."""
    import os

    model = inference.load_model(None)
    maps = (np.random.default_rng(5).random((40, 64, 64)) < 0.25).astype(np.uint8)   # several chunks
    expected = inference.predict_prob_maps(model, maps)
    pid = os.fork()
    if pid == 0:    # pragma: no cover - the child's verdict is its exit status
        same = np.array_equal(inference.predict_prob_maps(model, maps), expected)
        os._exit(0 if same else 3)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
