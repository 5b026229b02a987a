"""ViT-B/16 teacher and VGG16: torchvision key names, loading, clear errors."""

import pytest

torch = pytest.importorskip("torch", reason="needs torch (the train extra; .ci/run installs the CPU build)")

from vikpath.core.errors import InputError
from vikpath.model import teachers
from vikpath.model.training import prepare_teachers

SMALL_VIT = dict(image_size=32, patch_size=16, layers=2, hidden=32, heads=2, mlp_dim=64, classes=10)
SMALL_VGG = dict(widths=(4, 8, 8, 16, 16), classifier_hidden=8, classes=10)


def torchvision_vit_shapes(layers=12, hidden=768, mlp=3072, tokens=197, patch=16, classes=1000) -> dict:
    """The key names and shapes of torchvision's vit_b_16 state dict, written out by hand."""
    shapes = {"class_token": (1, 1, hidden), "conv_proj.weight": (hidden, 3, patch, patch), "conv_proj.bias": (hidden,),
              "encoder.pos_embedding": (1, tokens, hidden)}
    for i in range(layers):
        prefix = f"encoder.layers.encoder_layer_{i}."
        shapes.update({prefix + "ln_1.weight": (hidden,), prefix + "ln_1.bias": (hidden,),
                       prefix + "self_attention.in_proj_weight": (3 * hidden, hidden),
                       prefix + "self_attention.in_proj_bias": (3 * hidden,),
                       prefix + "self_attention.out_proj.weight": (hidden, hidden),
                       prefix + "self_attention.out_proj.bias": (hidden,),
                       prefix + "ln_2.weight": (hidden,), prefix + "ln_2.bias": (hidden,),
                       prefix + "mlp.0.weight": (mlp, hidden), prefix + "mlp.0.bias": (mlp,),
                       prefix + "mlp.3.weight": (hidden, mlp), prefix + "mlp.3.bias": (hidden,)})
    shapes.update({"encoder.ln.weight": (hidden,), "encoder.ln.bias": (hidden,),
                   "heads.head.weight": (classes, hidden), "heads.head.bias": (classes,)})
    return shapes


def torchvision_vgg16_shapes(widths=(64, 128, 256, 512, 512), hidden=4096, classes=1000) -> dict:
    convs = {0: (widths[0], 3), 2: (widths[0], widths[0]), 5: (widths[1], widths[0]), 7: (widths[1], widths[1]),
             10: (widths[2], widths[1]), 12: (widths[2], widths[2]), 14: (widths[2], widths[2]),
             17: (widths[3], widths[2]), 19: (widths[3], widths[3]), 21: (widths[3], widths[3]),
             24: (widths[4], widths[3]), 26: (widths[4], widths[4]), 28: (widths[4], widths[4])}
    shapes = {}
    for index, (out, inp) in convs.items():
        shapes[f"features.{index}.weight"] = (out, inp, 3, 3)
        shapes[f"features.{index}.bias"] = (out,)
    shapes.update({"classifier.0.weight": (hidden, widths[4] * 49), "classifier.0.bias": (hidden,),
                   "classifier.3.weight": (hidden, hidden), "classifier.3.bias": (hidden,),
                   "classifier.6.weight": (classes, hidden), "classifier.6.bias": (classes,)})
    return shapes


def random_state(shapes: dict, seed: int = 0) -> dict:
    generator = torch.Generator().manual_seed(seed)
    return {key: torch.randn(shape, generator=generator) * 0.05 for key, shape in shapes.items()}


def test_full_size_vit_has_exactly_torchvision_keys_and_shapes():
    with torch.device("meta"):
        model = teachers.ViTTeacher()
    assert {k: tuple(v.shape) for k, v in model.state_dict().items()} == torchvision_vit_shapes()


def test_full_size_vgg16_knows_exactly_torchvision_keys_and_shapes():
    with torch.device("meta"):
        model = teachers.VGG16Features()
    assert model.key_shapes == torchvision_vgg16_shapes()
    own = {k: tuple(v.shape) for k, v in model.state_dict().items()}
    assert own == {k: v for k, v in torchvision_vgg16_shapes().items() if k.startswith("features.")
                   and int(k.split(".")[1]) <= max(teachers.PERCEPTUAL_LAYERS)}


def test_vit_loads_a_torchvision_state_dict_and_uses_it(tmp_path):
    state = random_state(torchvision_vit_shapes(layers=2, hidden=32, mlp=64, tokens=5, classes=10))
    torch.save(state, tmp_path / "vit.pth")
    model = teachers.load_vit_teacher(tmp_path / "vit.pth", **SMALL_VIT)
    for key, value in model.state_dict().items():
        assert torch.equal(value, state[key])
    assert not any(p.requires_grad for p in model.parameters()) and not model.training
    # the class token after the last LayerNorm, computed independently for one image
    occupancy = (torch.rand(3, 1, 20, 24) > 0.5).float()
    image = teachers.map_to_imagenet_image(occupancy, 32)
    x = torch.nn.functional.conv2d(image, state["conv_proj.weight"], state["conv_proj.bias"], stride=16)
    x = torch.cat([state["class_token"].expand(3, -1, -1), x.flatten(2).transpose(1, 2)], 1) + state["encoder.pos_embedding"]
    for i in range(2):
        p = f"encoder.layers.encoder_layer_{i}."
        y = torch.nn.functional.layer_norm(x, (32,), state[p + "ln_1.weight"], state[p + "ln_1.bias"], eps=1e-6)
        q, k, v = (y @ state[p + "self_attention.in_proj_weight"].T + state[p + "self_attention.in_proj_bias"]).chunk(3, -1)
        split = lambda t: t.reshape(3, 5, 2, 16).transpose(1, 2)
        attention = torch.softmax(split(q) @ split(k).transpose(-1, -2) / 4.0, -1) @ split(v)
        y = attention.transpose(1, 2).reshape(3, 5, 32) @ state[p + "self_attention.out_proj.weight"].T \
            + state[p + "self_attention.out_proj.bias"]
        x = x + y
        y = torch.nn.functional.layer_norm(x, (32,), state[p + "ln_2.weight"], state[p + "ln_2.bias"], eps=1e-6)
        y = torch.nn.functional.gelu(y @ state[p + "mlp.0.weight"].T + state[p + "mlp.0.bias"])
        x = x + y @ state[p + "mlp.3.weight"].T + state[p + "mlp.3.bias"]
    expected = torch.nn.functional.layer_norm(x, (32,), state["encoder.ln.weight"], state["encoder.ln.bias"], eps=1e-6)[:, 0]
    torch.testing.assert_close(model(occupancy), expected, rtol=1e-4, atol=1e-5)


def test_vgg16_loads_a_torchvision_state_dict_with_its_classifier(tmp_path):
    state = random_state(torchvision_vgg16_shapes(widths=SMALL_VGG["widths"], hidden=8, classes=10))
    torch.save(state, tmp_path / "vgg.pth")
    model = teachers.load_vgg16_features(tmp_path / "vgg.pth", **SMALL_VGG)
    assert torch.equal(model.features[0].weight, state["features.0.weight"])
    assert torch.equal(model.features[21].bias, state["features.21.bias"])
    features = model(torch.zeros(2, 1, 32, 32))
    assert [f.shape[1:] for f in features] == [(4, 32, 32), (8, 16, 16), (8, 8, 8), (16, 4, 4)]
    x = teachers.map_to_imagenet_image(torch.zeros(2, 1, 32, 32))
    first = torch.relu(torch.nn.functional.conv2d(torch.relu(torch.nn.functional.conv2d(
        x, state["features.0.weight"], state["features.0.bias"], padding=1)), state["features.2.weight"],
        state["features.2.bias"], padding=1))
    torch.testing.assert_close(features[0], first)


@pytest.mark.parametrize("damage", ["missing", "unexpected", "shape"])
def test_a_wrong_state_dict_is_a_clear_error(tmp_path, damage):
    state = random_state(torchvision_vit_shapes(layers=2, hidden=32, mlp=64, tokens=5, classes=10))
    if damage == "missing":
        del state["encoder.ln.weight"]
    elif damage == "unexpected":
        state["encoder.extra"] = torch.zeros(1)
    else:
        state["conv_proj.weight"] = torch.zeros(32, 3, 8, 8)
    torch.save(state, tmp_path / "vit.pth")
    with pytest.raises(InputError, match="vit.pth") as error:
        teachers.load_vit_teacher(tmp_path / "vit.pth", **SMALL_VIT)
    assert "\n" not in str(error.value)
    word = {"missing": "encoder.ln.weight", "unexpected": "encoder.extra", "shape": "conv_proj.weight"}[damage]
    assert word in str(error.value)


def test_vgg_weights_given_to_the_vit_are_refused(tmp_path):
    torch.save(random_state(torchvision_vgg16_shapes(widths=SMALL_VGG["widths"], hidden=8, classes=10)), tmp_path / "v.pth")
    with pytest.raises(InputError, match="not ViT-B/16 weights"):
        teachers.load_vit_teacher(tmp_path / "v.pth", **SMALL_VIT)


def test_missing_and_corrupt_files_are_clear_errors(tmp_path):
    with pytest.raises(InputError, match="no such weight file"):
        teachers.find_weights(tmp_path / "absent.pth", teachers.VIT_B_16_WEIGHTS)
    (tmp_path / "junk.pth").write_bytes(b"not a torch file")
    with pytest.raises(InputError, match="junk.pth is not a readable torch weight file"):
        teachers.load_vgg16_features(tmp_path / "junk.pth", **SMALL_VGG)
    torch.save([1, 2, 3], tmp_path / "list.pth")
    with pytest.raises(InputError, match="does not hold a state dict"):
        teachers.load_vgg16_features(tmp_path / "list.pth", **SMALL_VGG)


def test_weights_are_found_in_the_torch_hub_cache(tmp_path, monkeypatch):
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path))
    assert teachers.find_weights(None, teachers.VGG16_WEIGHTS, download=False) is None
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "vgg16-397923af.pth").write_bytes(b"x")
    assert teachers.find_weights(None, teachers.VGG16_WEIGHTS, download=False) == \
        tmp_path / "checkpoints" / "vgg16-397923af.pth"
    assert teachers.VGG16_WEIGHTS.hash_prefix == "397923af"


def test_without_weights_auto_turns_the_terms_off_and_imagenet_stops(tmp_path, monkeypatch):
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path))
    kit = prepare_teachers("auto", device=torch.device("cpu"), download=False)
    assert kit.active == {"reconstruction": True, "contrastive": False, "perceptual": False}
    assert any("contrastive loss OFF" in note for note in kit.notes)
    assert any("perceptual loss OFF" in note for note in kit.notes)
    with pytest.raises(InputError, match="--teacher imagenet: ImageNet weights not found"):
        prepare_teachers("imagenet", device=torch.device("cpu"), download=False)
    with pytest.raises(InputError, match="unknown --teacher"):
        prepare_teachers("random", device=torch.device("cpu"), download=False)


def test_a_failed_download_means_no_weights(tmp_path, monkeypatch):
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path))

    def offline(url, dst, **kwargs):
        raise OSError("network is unreachable")

    monkeypatch.setattr(torch.hub, "download_url_to_file", offline)
    assert teachers.find_weights(None, teachers.VIT_B_16_WEIGHTS, download=True) is None
    assert not (tmp_path / "checkpoints" / "vit_b_16-c867db91.pth").exists()
