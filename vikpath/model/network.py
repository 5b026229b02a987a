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

Two options of ours (``ModelConfig``; both off in the paper's form):
``mask_channel`` gives the network the mask M as a second input channel
beside Î = I ⊙ M, so a masked cell no longer looks exactly like a free one
(as MAE's mask tokens tell its decoder which patches are hidden); at
inference M is all ones, or on a partly observed map its visibility mask
(``vikpath.costs.observed``). ``head_skip`` feeds the input to the head's first
convolution (``head.ReconstructionHead``).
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
                           depth=config.depth, drop_path=config.drop_path, in_channels=config.input_channels)
    return VisionKansformer(
        image_size=config.image_size, patch_size=config.patch_size, dim=config.dim,
        depth=config.depth, heads=config.heads, backbone=config.backbone,
        mlp_ratio=config.mlp_ratio, grid_size=config.grid_size,
        spline_order=config.spline_order, drop_path=config.drop_path, in_channels=config.input_channels)


class ProbabilityMapNetwork(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.encoder = build_encoder(config)
        self.head = ReconstructionHead(
            dim=config.dim, patch_size=config.patch_size, hidden=config.head_hidden,
            out=config.head_out, conv_channels=config.conv_channels,
            grid_size=config.grid_size, spline_order=config.spline_order,
            skip_channels=config.input_channels if config.head_skip else 0)
        self.student_projection = nn.Linear(config.dim, config.student_dim)

    def _padded_input(self, occupancy: torch.Tensor, visible: torch.Tensor | None) -> torch.Tensor:
        """The input (B, C, H', W'), padded to a multiple of the patch size
        with free, visible cells."""
        if occupancy.ndim != 4 or occupancy.shape[1] != 1:
            raise ValueError(f"occupancy must be (B, 1, H, W), got {tuple(occupancy.shape)}")
        p = self.config.patch_size
        height, width = occupancy.shape[-2:]
        padding = (0, -width % p, 0, -height % p)
        padded = F.pad(occupancy, padding, value=0.0)
        if not self.config.mask_channel:
            return padded
        if visible is None:
            visible = torch.ones_like(padded)
        else:
            visible = F.pad(visible.to(occupancy.dtype), padding, value=1.0)
        return torch.cat([padded, visible], dim=1)

    def encode_and_score(self, occupancy: torch.Tensor, visible: torch.Tensor | None = None
                         ) -> tuple[torch.Tensor, torch.Tensor]:
        """(tokens, score map A cropped to H x W) for the masked input Î
        (B, 1, H, W) and its mask M (B, 1, H, W; None: all visible)."""
        height, width = occupancy.shape[-2:]
        padded = self._padded_input(occupancy, visible)
        p = self.config.patch_size
        tokens = self.encoder(padded)
        scores = self.head(tokens, padded.shape[-2] // p, padded.shape[-1] // p,
                           skip=padded if self.config.head_skip else None)
        return tokens, scores[:, :height, :width]

    def embed(self, tokens: torch.Tensor) -> torch.Tensor:
        """Student representation s_i from the encoder tokens."""
        return self.student_projection(tokens.mean(dim=1))

    def forward(self, occupancy: torch.Tensor, *, visible: torch.Tensor | None = None,
                with_embedding: bool = False):
        """P (B, H, W) in [0, 1] for occupancy (B, 1, H, W) (1 = obstacle;
        in training the masked Î, with its mask ``visible``, 1 = visible);
        with ``with_embedding`` also s_i (B, student_dim). Training goes
        through here (not the helpers) so DistributedDataParallel sees it."""
        tokens, scores = self.encode_and_score(occupancy, visible)
        prob = min_max_normalise(scores.float(), self.config.delta)
        return (prob, self.embed(tokens)) if with_embedding else prob

    def kan_layers(self):
        from .kan import KANLinear

        return [module for module in self.modules() if isinstance(module, KANLinear)]
