"""The reconstruction head: encoder tokens -> obstacle probability map P
(paper Section 3.2.4).

    H_mlp = GELU(fc2(GELU(fc1(H))))               two MLP layers
    H_r   = H_mlp + KAN(H_mlp)                     (eq. reconstruction_kan)
    F     = conv3(act(conv2(act(conv1(ConvT(H_r))))))   ConvT: kernel = stride = patch
    A     = mean over the C channels of F          (eq. channel_average)
    P     = (A - min A) / (max A - min A + delta)  (eq. probability_normalization)

With ``skip_channels`` > 0 (our option, ``ModelConfig.head_skip``; the
paper's head has none) conv1 also sees the network's input at full
resolution, concatenated to ConvT(H_r): a U-Net-style skip that gives the
convolutions the exact cell pattern a patch token can only summarise.

The min-max normalisation is per map and is applied by the caller after the
map is cropped back to its true size (see ``network.ProbabilityMapNetwork``),
so padding never takes part in it.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .kan import KANLinear


class ReconstructionHead(nn.Module):
    """Tokens (B, h*w, dim) on an h x w patch grid (and, with a skip, the
    input) -> score map A (B, h*p, w*p)."""

    def __init__(self, *, dim: int, patch_size: int, hidden: int, out: int, conv_channels=(64, 32, 3),
                 grid_size: int = 5, spline_order: int = 3, skip_channels: int = 0):
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.fc2 = nn.Linear(hidden, out)
        self.kan = KANLinear(out, out, grid_size=grid_size, spline_order=spline_order)
        self.upsample = nn.ConvTranspose2d(out, 3, kernel_size=patch_size, stride=patch_size)
        channels = (3 + skip_channels,) + tuple(conv_channels)
        self.convs = nn.ModuleList(nn.Conv2d(a, b, kernel_size=3, padding=1) for a, b in zip(channels, channels[1:]))

    def forward(self, tokens: torch.Tensor, grid_h: int, grid_w: int, skip: torch.Tensor | None = None) -> torch.Tensor:
        """``skip``: the network's input (B, skip_channels, h*p, w*p), when the head has a skip."""
        h = F.gelu(self.fc2(F.gelu(self.fc1(tokens))))
        h = h + self.kan(h)
        h = h.transpose(1, 2).reshape(h.shape[0], h.shape[2], grid_h, grid_w)
        features = self.upsample(h)
        if skip is not None:
            features = torch.cat([features, skip.to(features.dtype)], dim=1)
        for index, conv in enumerate(self.convs):
            features = conv(features)
            if index < len(self.convs) - 1:
                features = F.gelu(features)
        return features.mean(dim=1)


def min_max_normalise(scores: torch.Tensor, delta: float) -> torch.Tensor:
    """Per-map (A - min) / (max - min + delta) over the last two axes."""
    flat = scores.flatten(-2)
    low = flat.min(dim=-1).values[..., None, None]
    high = flat.max(dim=-1).values[..., None, None]
    return (scores - low) / (high - low + delta)
