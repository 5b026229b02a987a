"""The two frozen ImageNet networks used only during training: the ViT-B/16
teacher of the contrastive loss and the VGG16 feature extractor of the
perceptual loss.

Both are written here (no torchvision dependency) with module names chosen
so that torchvision's published weight files load by their exact keys:
``vit_b_16-c867db91.pth`` and ``vgg16-397923af.pth``. Weights are looked for
in this order: the path given on the command line, the torch hub cache
(``torch.hub.get_dir()/checkpoints/``), then a download from
download.pytorch.org (checked against the hash in the file name). Without
weights these networks are never used with random parameters: the losses
that need them are switched off and the run says so.

How a map becomes an image (our choice, the paper does not say): free cells
white, obstacles black (``1 - occupancy``), copied to three channels,
normalised with the ImageNet mean and standard deviation; for the ViT also
resized bilinearly to 224 x 224.
"""

from __future__ import annotations

import os
import socket
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from ..core.errors import InputError

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@dataclass(frozen=True)
class WeightFile:
    filename: str
    url: str

    @property
    def hash_prefix(self) -> str:
        return self.filename.rsplit("-", 1)[1].split(".")[0]


VIT_B_16_WEIGHTS = WeightFile("vit_b_16-c867db91.pth", "https://download.pytorch.org/models/vit_b_16-c867db91.pth")
VGG16_WEIGHTS = WeightFile("vgg16-397923af.pth", "https://download.pytorch.org/models/vgg16-397923af.pth")


def map_to_imagenet_image(occupancy: torch.Tensor, size: int | None = None) -> torch.Tensor:
    """(B, 1, H, W) occupancy or P (1 = obstacle) -> (B, 3, H', W') ImageNet-normalised."""
    image = (1.0 - occupancy).expand(-1, 3, -1, -1)
    if size is not None and tuple(image.shape[-2:]) != (size, size):
        image = F.interpolate(image, size=(size, size), mode="bilinear", align_corners=False)
    mean = torch.tensor(IMAGENET_MEAN, device=image.device, dtype=image.dtype).view(1, 3, 1, 1)
    std = torch.tensor(IMAGENET_STD, device=image.device, dtype=image.dtype).view(1, 3, 1, 1)
    return (image - mean) / std


# --------------------------------------------------------------------------- ViT-B/16

class _EncoderBlock(nn.Module):
    """torchvision's EncoderBlock layout: ln_1, self_attention, ln_2, mlp.{0,3}."""

    def __init__(self, hidden: int, heads: int, mlp_dim: int):
        super().__init__()
        self.ln_1 = nn.LayerNorm(hidden, eps=1e-6)
        self.self_attention = nn.MultiheadAttention(hidden, heads, batch_first=True)
        self.ln_2 = nn.LayerNorm(hidden, eps=1e-6)
        # indices 1, 2 and 4 (GELU, dropouts) hold no weights, as in torchvision
        self.mlp = nn.Sequential(nn.Linear(hidden, mlp_dim), nn.GELU(), nn.Dropout(0.0),
                                 nn.Linear(mlp_dim, hidden), nn.Dropout(0.0))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.ln_1(x)
        y, _ = self.self_attention(y, y, y, need_weights=False)
        x = x + y
        return x + self.mlp(self.ln_2(x))


class _Encoder(nn.Module):
    def __init__(self, tokens: int, layers: int, hidden: int, heads: int, mlp_dim: int):
        super().__init__()
        self.pos_embedding = nn.Parameter(torch.zeros(1, tokens, hidden))
        self.layers = nn.Sequential(OrderedDict(
            (f"encoder_layer_{i}", _EncoderBlock(hidden, heads, mlp_dim)) for i in range(layers)))
        self.ln = nn.LayerNorm(hidden, eps=1e-6)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.ln(self.layers(x + self.pos_embedding))


class ViTTeacher(nn.Module):
    """ViT-B/16 (defaults) returning the final class token, t_i (B, hidden).
    Smaller settings exist only so tests can build small state dicts."""

    def __init__(self, *, image_size: int = 224, patch_size: int = 16, layers: int = 12, hidden: int = 768,
                 heads: int = 12, mlp_dim: int = 3072, classes: int = 1000):
        super().__init__()
        self.image_size = image_size
        self.hidden = hidden
        self.class_token = nn.Parameter(torch.zeros(1, 1, hidden))
        self.conv_proj = nn.Conv2d(3, hidden, kernel_size=patch_size, stride=patch_size)
        self.encoder = _Encoder((image_size // patch_size) ** 2 + 1, layers, hidden, heads, mlp_dim)
        self.heads = nn.Sequential(OrderedDict(head=nn.Linear(hidden, classes)))   # loaded, never used

    def forward(self, occupancy: torch.Tensor) -> torch.Tensor:
        image = map_to_imagenet_image(occupancy, self.image_size)
        tokens = self.conv_proj(image).flatten(2).transpose(1, 2)
        tokens = torch.cat([self.class_token.expand(len(tokens), -1, -1), tokens], dim=1)
        return self.encoder(tokens)[:, 0]


# --------------------------------------------------------------------------- VGG16

VGG16_LAYOUT = (64, 64, "M", 128, 128, "M", 256, 256, 256, "M", 512, 512, 512, "M", 512, 512, 512, "M")
#: Indices in ``features`` after which the perceptual loss reads activations:
#: relu1_2, relu2_2, relu3_3 and relu4_3 (the usual choice; the paper names none).
PERCEPTUAL_LAYERS = (3, 8, 15, 22)


def _vgg_key_shapes(widths, classifier_hidden: int, classes: int) -> dict[str, tuple]:
    """Every key of torchvision's vgg16 state dict with its shape."""
    scale = dict(zip((64, 128, 256, 512), widths[:4]))
    shapes, index, channels = {}, 0, 3
    for item in VGG16_LAYOUT:
        if item == "M":
            index += 1
            continue
        out = scale[item] if item != 512 or index < 24 else widths[4]
        shapes[f"features.{index}.weight"] = (out, channels, 3, 3)
        shapes[f"features.{index}.bias"] = (out,)
        channels, index = out, index + 2
    shapes.update({"classifier.0.weight": (classifier_hidden, channels * 49), "classifier.0.bias": (classifier_hidden,),
                   "classifier.3.weight": (classifier_hidden, classifier_hidden), "classifier.3.bias": (classifier_hidden,),
                   "classifier.6.weight": (classes, classifier_hidden), "classifier.6.bias": (classes,)})
    return shapes


class VGG16Features(nn.Module):
    """``features`` of VGG16 up to relu4_3, returning the activations at
    :data:`PERCEPTUAL_LAYERS`. ``widths`` shrink the network for tests only."""

    def __init__(self, *, widths=(64, 128, 256, 512, 512), classifier_hidden: int = 4096, classes: int = 1000):
        super().__init__()
        self.key_shapes = _vgg_key_shapes(tuple(widths), classifier_hidden, classes)
        layers, channels = [], 3
        for index in range(max(PERCEPTUAL_LAYERS) + 1):
            shape = self.key_shapes.get(f"features.{index}.weight")
            if shape is not None:
                layers.append(nn.Conv2d(channels, shape[0], kernel_size=3, padding=1))
                channels = shape[0]
            elif f"features.{index - 1}.weight" in self.key_shapes:
                layers.append(nn.ReLU(inplace=False))
            else:
                layers.append(nn.MaxPool2d(2, 2))
        self.features = nn.Sequential(*layers)

    def forward(self, occupancy: torch.Tensor) -> list[torch.Tensor]:
        x = map_to_imagenet_image(occupancy)
        picked = []
        for index, layer in enumerate(self.features):
            x = layer(x)
            if index in PERCEPTUAL_LAYERS:
                picked.append(x)
        return picked


# --------------------------------------------------------------------------- loading

def find_weights(explicit: str | os.PathLike | None, weights: WeightFile, *, download: bool = True) -> Path | None:
    """The weight file to use, or None when there is none to be had.

    ``explicit`` must exist if given. Otherwise the torch hub cache, then (if
    ``download``) a download into that cache, which fails quietly offline.
    """
    if explicit is not None:
        path = Path(explicit)
        if not path.is_file():
            raise InputError(f"no such weight file: {path}")
        return path
    cached = Path(torch.hub.get_dir()) / "checkpoints" / weights.filename
    if cached.is_file():
        return cached
    if not download:
        return None
    cached.parent.mkdir(parents=True, exist_ok=True)
    previous = socket.getdefaulttimeout()
    socket.setdefaulttimeout(15)
    try:
        torch.hub.download_url_to_file(weights.url, str(cached), hash_prefix=weights.hash_prefix, progress=True)
    except Exception:   # offline, blocked, or a bad download: no weights
        cached.unlink(missing_ok=True)
        return None
    finally:
        socket.setdefaulttimeout(previous)
    return cached


def load_state_dict_file(module: nn.Module, path: str | os.PathLike, *, what: str,
                         expected_shapes: dict[str, tuple] | None = None, unused_prefixes=()) -> None:
    """Load a torchvision-style state dict into ``module`` by exact key names.

    Every key of ``module`` must be in the file with its shape; keys in
    ``expected_shapes`` that the module does not hold (parts we never run)
    are checked for shape and dropped; anything else is an error.
    """
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise InputError(f"no such weight file: {path}") from None
    except Exception as error:
        raise InputError(f"{path} is not a readable torch weight file for {what}: "
                         f"{str(error).splitlines()[0] if str(error) else type(error).__name__}") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise InputError(f"{path} does not hold a state dict (name -> tensor) for {what}")
    own = module.state_dict()
    expected = {key: tuple(value.shape) for key, value in own.items()}
    for key, shape in (expected_shapes or {}).items():
        expected.setdefault(key, shape)
    missing = [key for key in expected if key not in state and key in own]
    if missing:
        raise InputError(f"{path} is not {what} weights: missing {len(missing)} keys, e.g. {missing[0]!r}")
    unexpected = [key for key in state if key not in expected]
    if unexpected:
        raise InputError(f"{path} is not {what} weights: unexpected key {unexpected[0]!r}"
                         f" ({len(unexpected)} unexpected in all)")
    for key, tensor in state.items():
        if tuple(tensor.shape) != expected[key]:
            raise InputError(f"{path}: {key!r} has shape {tuple(tensor.shape)}, {what} needs {expected[key]}")
    module.load_state_dict({key: state[key] for key in own}, strict=True)


def frozen(module: nn.Module) -> nn.Module:
    module.eval()
    for parameter in module.parameters():
        parameter.requires_grad_(False)
    return module


def load_vit_teacher(path: str | os.PathLike, **config) -> ViTTeacher:
    teacher = ViTTeacher(**config)
    load_state_dict_file(teacher, path, what="ViT-B/16")
    return frozen(teacher)


def load_vgg16_features(path: str | os.PathLike, **config) -> VGG16Features:
    network = VGG16Features(**config)
    load_state_dict_file(network, path, what="VGG16", expected_shapes=network.key_shapes)
    return frozen(network)
