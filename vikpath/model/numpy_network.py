"""``ProbabilityMapNetwork`` for CPU inference, without torch.

The same forward pass as ``network.ProbabilityMapNetwork.encode_and_score``
(the ``kansformer`` and ``vit`` backbones), built from the layers of
``numpy_layers`` and the weights of a model file read by ``torch_file``:

    pad to a multiple of the patch size (free cells)
    tokens = patch embedding + positional embedding (bicubically resized
             when the patch grid is not the training one)
    blocks: x + MHSA(LN x), then x + FF(LN x), FF = KAN layer or MLP
    final LayerNorm
    head: GELU(fc2(GELU(fc1))) + KAN residual, transposed convolution,
          (with ``head_skip``, the input beside it), 3x3 convolutions
          (GELU between), mean over the channels
    crop to the map

and returns the score map A; min-max normalisation is the caller's (see
``inference``), as with the torch network. The Vision Mamba backbone has
no torch-free form: ``torch_only_reason`` says so and inference uses torch.

A ``mask_channel`` model's second input is the visibility mask M (1 =
observed): all ones unless ``scores`` is given one, then hidden cells
(and their share of each token) are what the model fills in.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import InputError
from ..core.threads import CorePool, blas_held_to_one, usable_cores
from .numpy_layers import (
    GELU,
    NO_ACTIVATION,
    KANWeights,
    conv3x3,
    gelu_,
    layer_norm,
    linear,
    resize_table,
    self_attention,
)
from .presets import ModelConfig

#: Maps per pass through the network (see ``NumpyNetwork.scores``).
CHUNK_MAPS = 16

#: The threads that run the chunks of a batch, one per core.
_CHUNK_POOL = CorePool("vikpath-p")

#: The backbones this module runs.
NUMPY_BACKBONES = ("kansformer", "vit")


def torch_only_reason(config: ModelConfig) -> str | None:
    """Why a model needs torch to run, or None when it runs here."""
    if config.backbone not in NUMPY_BACKBONES:
        return f"the {config.backbone} backbone runs only with torch"
    return None


class _Weights:
    """The state dict, taken key by key so that missing and unused weights
    are both found (as ``load_state_dict(strict=True)`` does)."""

    def __init__(self, state: dict):
        self._state = {key: np.asarray(value) for key, value in state.items()}
        self._used: set[str] = set()

    def get(self, key: str, shape: tuple) -> np.ndarray:
        """The weight ``key``, which must have ``shape`` (what the settings say)."""
        if key not in self._state:
            raise InputError(f"the weights lack {key!r}")
        value = self._state[key]
        if value.shape != tuple(shape):
            raise InputError(f"{key!r} has shape {value.shape}, the settings make it {tuple(shape)}")
        self._used.add(key)
        return value.astype(np.float32, copy=False)

    def transposed(self, key: str, shape: tuple) -> np.ndarray:
        return np.ascontiguousarray(self.get(key, shape).T)

    def linear(self, prefix: str, n_in: int, n_out: int) -> tuple[np.ndarray, np.ndarray]:
        """(W.T, b) of an ``nn.Linear(n_in, n_out)``."""
        return self.transposed(f"{prefix}.weight", (n_out, n_in)), self.get(f"{prefix}.bias", (n_out,))

    def kan(self, prefix: str, n_in: int, n_out: int, config: ModelConfig) -> KANWeights:
        n_basis = config.grid_size + config.spline_order
        return KANWeights({
            "grid": self.get(f"{prefix}.grid", (n_in, n_basis + config.spline_order + 1)),
            "base_weight": self.get(f"{prefix}.base_weight", (n_out, n_in)),
            "spline_scale": self.get(f"{prefix}.spline_scale", (n_out, n_in)),
            "spline_coefficients": self.get(f"{prefix}.spline_coefficients", (n_out, n_in, n_basis)),
        }, config.spline_order)

    def check_all_used(self, ignored_prefix: str) -> None:
        unused = sorted(key for key in self._state if key not in self._used and not key.startswith(ignored_prefix))
        if unused:
            raise InputError(f"the weights hold {len(unused)} tensors this network has no place for, "
                             f"e.g. {unused[0]!r}")


class _Block:
    def __init__(self, weights: _Weights, prefix: str, config: ModelConfig):
        dim = config.dim
        if dim % config.heads:
            raise InputError(f"embedding dim {dim} is not divisible by {config.heads} heads")
        self.heads = config.heads
        self.norm1 = weights.get(f"{prefix}.norm1.weight", (dim,)), weights.get(f"{prefix}.norm1.bias", (dim,))
        self.norm2 = weights.get(f"{prefix}.norm2.weight", (dim,)), weights.get(f"{prefix}.norm2.bias", (dim,))
        self.qkv = weights.linear(f"{prefix}.attention.qkv", dim, 3 * dim)
        self.proj = weights.linear(f"{prefix}.attention.proj", dim, dim)
        if config.backbone == "kansformer":
            self.kan = weights.kan(f"{prefix}.feed_forward", dim, dim, config)
        else:
            self.kan = None
            hidden = int(dim * config.mlp_ratio)
            self.fc1 = weights.linear(f"{prefix}.feed_forward.fc1", dim, hidden)
            self.fc2 = weights.linear(f"{prefix}.feed_forward.fc2", hidden, dim)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = x + self_attention(layer_norm(x, *self.norm1), self.heads, *self.qkv, *self.proj)
        normed = layer_norm(x, *self.norm2)
        if self.kan is not None:
            return x + self.kan(normed)
        return x + linear(gelu_(linear(normed, *self.fc1)), *self.fc2)


class NumpyNetwork:
    """Score maps A of a trained P network, on the CPU, in numpy.

    ``NumpyNetwork(config, state)``: ``state`` is the model file's
    ``model_state`` (arrays by torch's key names). Raises InputError when
    the backbone has no numpy form or the weights do not fit the settings.
    """

    def __init__(self, config: ModelConfig, state: dict):
        reason = torch_only_reason(config)
        if reason:
            raise InputError(reason)
        self.config = config
        p = config.patch_size
        self.grid_shape = (config.image_size // p, config.image_size // p)
        dim, out = config.dim, config.head_out
        if config.image_size % p:
            raise InputError(f"image size {config.image_size} is not a multiple of patch size {p}")
        weights = _Weights(state)
        embed = weights.get("encoder.patch_embed.weight", (dim, config.input_channels, p, p))
        self.patch_t = np.ascontiguousarray(embed[:, 0].reshape(dim, -1).T)
        self.patch_bias = weights.get("encoder.patch_embed.bias", (dim,))
        self.mask_patch_t = None
        if config.mask_channel:
            # An all-visible mask's share of each token is a constant, one
            # more bias; a hidden cell takes its weight back out of it.
            self.patch_bias = self.patch_bias + embed[:, 1].sum(axis=(1, 2), dtype=np.float64).astype(np.float32)
            self.mask_patch_t = np.ascontiguousarray(embed[:, 1].reshape(dim, -1).T)
        tokens = self.grid_shape[0] * self.grid_shape[1]
        self.pos_table = weights.get("encoder.pos_embed", (1, tokens, dim)).reshape(*self.grid_shape, dim)
        self._pos_cache: dict[tuple[int, int], np.ndarray] = {}
        self.blocks = [_Block(weights, f"encoder.blocks.{i}", config) for i in range(config.depth)]
        self.norm = weights.get("encoder.norm.weight", (dim,)), weights.get("encoder.norm.bias", (dim,))
        self.fc1 = weights.linear("head.fc1", dim, config.head_hidden)
        self.fc2 = weights.linear("head.fc2", config.head_hidden, out)
        self.head_kan = weights.kan("head.kan", out, out, config)
        upsample = weights.get("head.upsample.weight", (out, 3, p, p))
        self.upsample = np.ascontiguousarray(upsample.reshape(out, -1))          # already (in, out * p * p)
        self.upsample_bias = np.repeat(weights.get("head.upsample.bias", (3,)), p * p)
        self.convs = []
        self.skip_channels = config.input_channels if config.head_skip else 0
        channels = (3 + self.skip_channels,) + tuple(config.conv_channels)
        for index, (c_in, c_out) in enumerate(zip(channels, channels[1:])):
            self.convs.append((np.ascontiguousarray(weights.get(f"head.convs.{index}.weight", (c_out, c_in, 3, 3))),
                               np.ascontiguousarray(weights.get(f"head.convs.{index}.bias", (c_out,)))))
        # A is the channel mean of the last convolution, which is linear:
        # one convolution with the mean kernel computes it directly.
        last_w, last_b = self.convs[-1]
        self.convs[-1] = (np.ascontiguousarray(last_w.mean(axis=0, keepdims=True)),
                          np.ascontiguousarray(last_b.mean(keepdims=True)))
        weights.check_all_used(ignored_prefix="student_projection.")

    def positional_embedding(self, grid_h: int, grid_w: int) -> np.ndarray:
        """(grid_h * grid_w, D): the learned table, resized as torch resizes it."""
        if (grid_h, grid_w) == self.grid_shape:
            return self.pos_table.reshape(grid_h * grid_w, -1)
        if (grid_h, grid_w) not in self._pos_cache:
            self._pos_cache[grid_h, grid_w] = resize_table(self.pos_table, grid_h, grid_w).reshape(grid_h * grid_w, -1)
        return self._pos_cache[grid_h, grid_w]

    def scores(self, occupancy: np.ndarray, visible: np.ndarray | None = None) -> np.ndarray:
        """A (B, H, W) float32 for occupancy (B, H, W) of 0/1 (1 = obstacle)
        and, for a ``mask_channel`` model, its visibility mask (B, H, W) of
        0/1 (1 = observed; None: all observed). The caller gives hidden
        cells as free (Î = I ⊙ M, as in training).

        A few maps at a time (:data:`CHUNK_MAPS`): the head's full-resolution
        features then stay in a core's caches. Several chunks run on a thread
        per core, with numpy's BLAS held to one thread meanwhile: its own
        pool would fight the chunks for the cores (a third of the throughput
        here). One chunk (``vikpath plan``'s one map) runs as it is: holding
        BLAS needs ``threadpoolctl``, whose import alone takes ~50 ms (it
        asks ``ldconfig`` for libc), more than it saves there (with both
        cores busy elsewhere, one map took 6.3 ms median and 82 ms at worst
        in 30 calls unheld, 6.9 and 14.5 ms held; 2.1 against 3.0 ms idle)."""
        if self.mask_patch_t is None or (visible is not None and visible.all()):
            visible = None  # the model has no mask input, or the mask says nothing
        chunks = [(occupancy[begin:begin + CHUNK_MAPS], None if visible is None else visible[begin:begin + CHUNK_MAPS])
                  for begin in range(0, len(occupancy), CHUNK_MAPS)]
        if len(chunks) == 1:
            return self._chunk_scores(chunks[0])
        with blas_held_to_one():
            if usable_cores() == 1:
                return np.concatenate([self._chunk_scores(chunk) for chunk in chunks])
            return np.concatenate(list(_CHUNK_POOL.get().map(self._chunk_scores, chunks)))

    def _patches(self, planes: np.ndarray, height: int, width: int) -> np.ndarray:
        """(B, T, p * p): each map's cells, patch by patch (row-major patches)."""
        batch, p = len(planes), self.config.patch_size
        grid_h, grid_w = -(-height // p), -(-width // p)
        return planes.reshape(batch, grid_h, p, grid_w, p).transpose(0, 1, 3, 2, 4).reshape(batch, grid_h * grid_w, p * p)

    def _chunk_scores(self, chunk: tuple) -> np.ndarray:
        occupancy, visible = chunk
        batch, height, width = occupancy.shape
        p = self.config.patch_size
        grid_h, grid_w = -(-height // p), -(-width // p)
        padded = np.zeros((batch, grid_h * p, grid_w * p), dtype=np.float32)
        padded[:, :height, :width] = occupancy
        tokens = linear(self._patches(padded, height, width), self.patch_t, self.patch_bias)
        # the padding is observed free space, as the torch network pads it
        padded_visible = np.ones_like(padded)
        if visible is not None:
            padded_visible[:, :height, :width] = visible
            tokens -= self._patches(1.0 - padded_visible, height, width) @ self.mask_patch_t
        tokens += self.positional_embedding(grid_h, grid_w)
        for block in self.blocks:
            tokens = block(tokens)
        tokens = layer_norm(tokens, *self.norm)

        h = gelu_(linear(gelu_(linear(tokens, *self.fc1)), *self.fc2))
        h = h + self.head_kan(h)
        features = linear(h, self.upsample, self.upsample_bias)              # (B, T, 3 p p)
        features = features.reshape(batch, grid_h, grid_w, -1, p, p).transpose(0, 3, 1, 4, 2, 5)
        features = np.ascontiguousarray(features).reshape(batch, -1, grid_h * p, grid_w * p)
        if self.skip_channels:
            skip = [padded[:, None]] + ([padded_visible[:, None]] if self.skip_channels == 2 else [])
            features = np.concatenate([features] + skip, axis=1)
        # The convolutions map by map: one map's feature planes stay in the
        # core's L2 cache from one convolution to the next (a chunk's do not:
        # 13 against 25 ms for the four convolutions of 16 64x64 maps).
        scores = np.empty((batch, height, width), dtype=np.float32)
        last = len(self.convs) - 1
        for b in range(batch):
            planes = features[b:b + 1]
            for index, (weight, bias) in enumerate(self.convs):
                planes = conv3x3(planes, weight, bias, GELU if index < last else NO_ACTIVATION)
            scores[b] = planes[0, 0, :height, :width]
        return scores
