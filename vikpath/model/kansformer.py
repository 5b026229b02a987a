"""The Vision Kansformer encoder (paper Section 3.2.2).

Patches of the (masked) occupancy map are projected to D dimensions, a
positional embedding is added (eq. initial_embedding), and each block is

    Z' = Z + MHSA(LN(Z))           (eq. mhsa)
    Z  = Z' + KAN(LN(Z'))          (eq. kan_block)

The ``vit`` backbone is the same network with the usual two-layer MLP in
place of the KAN layer (the paper's Table 4 comparison). Drop-path rises
linearly over the blocks from 0 to ``drop_path``.

``PatchTokenEncoder`` is what every encoder backbone shares (this one and
the Vision Mamba of ``mamba.py``): the patch embedding, the learned
positional embedding with its bicubic resize, the drop-path schedule and
the outer loop (blocks, then the final LayerNorm).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .kan import KANLinear

BACKBONES = ("kansformer", "vit")   # what VisionKansformer builds; presets.BACKBONES lists all


class DropPath(nn.Module):
    """Stochastic depth: during training, drop a sample's residual branch
    with probability ``rate`` and rescale the survivors."""

    def __init__(self, rate: float):
        super().__init__()
        self.rate = float(rate)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training or self.rate == 0.0:
            return x
        keep = 1.0 - self.rate
        survivors = torch.empty((x.shape[0],) + (1,) * (x.ndim - 1), device=x.device, dtype=x.dtype)
        return x * survivors.bernoulli_(keep) / keep

    def extra_repr(self) -> str:
        return f"rate={self.rate:.3f}"


class SelfAttention(nn.Module):
    """Multi-head self-attention over the patch tokens."""

    def __init__(self, dim: int, heads: int):
        super().__init__()
        if dim % heads:
            raise ValueError(f"embedding dim {dim} is not divisible by {heads} heads")
        self.heads = heads
        self.qkv = nn.Linear(dim, 3 * dim)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        batch, tokens, dim = x.shape
        qkv = self.qkv(x).reshape(batch, tokens, 3, self.heads, dim // self.heads).permute(2, 0, 3, 1, 4)
        out = F.scaled_dot_product_attention(qkv[0], qkv[1], qkv[2])
        return self.proj(out.transpose(1, 2).reshape(batch, tokens, dim))


class MLP(nn.Module):
    """The ViT feed-forward: Linear, GELU, Linear."""

    def __init__(self, dim: int, hidden: int):
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.fc2 = nn.Linear(hidden, dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc2(F.gelu(self.fc1(x)))


class Block(nn.Module):
    """One encoder block; ``feed_forward`` is the KAN layer or the MLP."""

    def __init__(self, dim: int, heads: int, feed_forward: nn.Module, drop_path: float):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim)
        self.attention = SelfAttention(dim, heads)
        self.norm2 = nn.LayerNorm(dim)
        self.feed_forward = feed_forward
        self.drop_path = DropPath(drop_path)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.drop_path(self.attention(self.norm1(x)))
        return x + self.drop_path(self.feed_forward(self.norm2(x)))


def drop_path_rates(depth: int, drop_path: float) -> list[float]:
    """Stochastic-depth rate of each block: linear from 0 to ``drop_path``."""
    return torch.linspace(0.0, drop_path, depth).tolist() if depth > 1 else [0.0]


class PatchTokenEncoder(nn.Module):
    """The part every encoder backbone shares: the input (B, C, H, W) with
    H, W multiples of ``patch_size`` -> patch tokens plus the positional
    embedding (B, H/p * W/p, dim), in row-major patch order; then
    ``self.blocks`` and ``self.norm``, which a subclass sets after calling
    this ``__init__`` (so parameters are created, and drawn from torch's
    random stream, in the order patch embedding, positional embedding,
    blocks, norm)."""

    def __init__(self, *, image_size: int, patch_size: int, dim: int, in_channels: int = 1):
        super().__init__()
        if image_size % patch_size:
            raise ValueError(f"image size {image_size} is not a multiple of patch size {patch_size}")
        self.patch_size = patch_size
        self.grid_shape = (image_size // patch_size, image_size // patch_size)
        self.patch_embed = nn.Conv2d(in_channels, dim, kernel_size=patch_size, stride=patch_size)
        self.pos_embed = nn.Parameter(torch.zeros(1, self.grid_shape[0] * self.grid_shape[1], dim))
        nn.init.trunc_normal_(self.pos_embed, std=0.02)

    def positional_embedding(self, grid_h: int, grid_w: int) -> torch.Tensor:
        """The learned embedding, bicubically resized when the map is not the
        training size (as in ViT fine-tuning at other resolutions)."""
        if (grid_h, grid_w) == self.grid_shape:
            return self.pos_embed
        dim = self.pos_embed.shape[-1]
        table = self.pos_embed.reshape(1, *self.grid_shape, dim).permute(0, 3, 1, 2)
        table = F.interpolate(table, size=(grid_h, grid_w), mode="bicubic", align_corners=False)
        return table.permute(0, 2, 3, 1).reshape(1, grid_h * grid_w, dim)

    def embed_patches(self, occupancy: torch.Tensor) -> torch.Tensor:
        """Z_0 = X + E_pos (eq. initial_embedding), (B, N, dim)."""
        patches = self.patch_embed(occupancy)                     # (B, D, H/p, W/p)
        grid_h, grid_w = patches.shape[-2:]
        return patches.flatten(2).transpose(1, 2) + self.positional_embedding(grid_h, grid_w)

    def forward(self, occupancy: torch.Tensor) -> torch.Tensor:
        tokens = self.embed_patches(occupancy)
        for block in self.blocks:
            tokens = block(tokens)
        return self.norm(tokens)


class VisionKansformer(PatchTokenEncoder):
    """Occupancy (B, 1, H, W) with H, W multiples of ``patch_size`` ->
    tokens (B, H/p * W/p, dim) after the final LayerNorm."""

    def __init__(self, *, image_size: int, patch_size: int, dim: int, depth: int, heads: int,
                 backbone: str = "kansformer", mlp_ratio: float = 4.0, grid_size: int = 5,
                 spline_order: int = 3, drop_path: float = 0.1, in_channels: int = 1):
        if backbone not in BACKBONES:
            raise ValueError(f"backbone must be one of {BACKBONES}, got {backbone!r}")
        super().__init__(image_size=image_size, patch_size=patch_size, dim=dim, in_channels=in_channels)

        def feed_forward() -> nn.Module:
            if backbone == "kansformer":
                return KANLinear(dim, dim, grid_size=grid_size, spline_order=spline_order)
            return MLP(dim, int(dim * mlp_ratio))

        self.blocks = nn.ModuleList(Block(dim, heads, feed_forward(), rate)
                                    for rate in drop_path_rates(depth, drop_path))
        self.norm = nn.LayerNorm(dim)
