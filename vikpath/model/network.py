"""The whole P network: Vision Kansformer encoder + reconstruction head.
The encoder is the ``backbone`` of the settings: ``kansformer`` (the
paper's), ``vit`` (MLP instead of KAN) or ``mamba`` (Vision Mamba,
``mamba.py``); the head and everything else are the same for all three.

``forward`` takes occupancy (B, 1, H, W) of any size: it pads to a multiple
of the patch size with free cells (outside the map counts as free
everywhere in vikpath), runs encoder and head, crops back to H x W and
min-max normalises each map, so P has exactly the map's shape and lies in
[0, 1]. ``embed`` is the per-map student representation s_i used by the
contrastive loss (mean of the encoder tokens, linearly projected to the
teacher's width: our choice, the paper does not say).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .head import ReconstructionHead, min_max_normalise
from .kansformer import VisionKansformer
from .mamba import VisionMamba
from .presets import ModelConfig


def build_encoder(config: ModelConfig) -> nn.Module:
    """The encoder named by ``config.backbone``."""
    if config.backbone == "mamba":
        return VisionMamba(image_size=config.image_size, patch_size=config.patch_size, dim=config.dim,
                           depth=config.depth, drop_path=config.drop_path)
    return VisionKansformer(
        image_size=config.image_size, patch_size=config.patch_size, dim=config.dim,
        depth=config.depth, heads=config.heads, backbone=config.backbone,
        mlp_ratio=config.mlp_ratio, grid_size=config.grid_size,
        spline_order=config.spline_order, drop_path=config.drop_path)


class ProbabilityMapNetwork(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.encoder = build_encoder(config)
        self.head = ReconstructionHead(
            dim=config.dim, patch_size=config.patch_size, hidden=config.head_hidden,
            out=config.head_out, conv_channels=config.conv_channels,
            grid_size=config.grid_size, spline_order=config.spline_order)
        self.student_projection = nn.Linear(config.dim, config.student_dim)

    def _padded(self, occupancy: torch.Tensor) -> torch.Tensor:
        if occupancy.ndim != 4 or occupancy.shape[1] != 1:
            raise ValueError(f"occupancy must be (B, 1, H, W), got {tuple(occupancy.shape)}")
        p = self.config.patch_size
        height, width = occupancy.shape[-2:]
        return F.pad(occupancy, (0, -width % p, 0, -height % p), value=0.0)

    def encode_and_score(self, occupancy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(tokens, score map A cropped to H x W) for occupancy (B, 1, H, W)."""
        height, width = occupancy.shape[-2:]
        padded = self._padded(occupancy)
        p = self.config.patch_size
        tokens = self.encoder(padded)
        scores = self.head(tokens, padded.shape[-2] // p, padded.shape[-1] // p)
        return tokens, scores[:, :height, :width]

    def embed(self, tokens: torch.Tensor) -> torch.Tensor:
        """Student representation s_i from the encoder tokens."""
        return self.student_projection(tokens.mean(dim=1))

    def forward(self, occupancy: torch.Tensor, *, with_embedding: bool = False):
        """P (B, H, W) in [0, 1] for occupancy (B, 1, H, W) (1 = obstacle);
        with ``with_embedding`` also s_i (B, student_dim). Training goes
        through here (not the helpers) so DistributedDataParallel sees it."""
        tokens, scores = self.encode_and_score(occupancy)
        prob = min_max_normalise(scores.float(), self.config.delta)
        return (prob, self.embed(tokens)) if with_embedding else prob

    def kan_layers(self):
        from .kan import KANLinear

        return [module for module in self.modules() if isinstance(module, KANLinear)]
