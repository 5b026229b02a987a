"""The training objectives (paper eq. total_loss)

    L = beta * L_contrastive + lambda * L_reconstruction + alpha * L_perceptual

and the validation figures (MSE, PSNR, SSIM). Losses are computed in float32
outside autocast: BCE in half precision is not safe.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

#: P is clamped this far from 0 and 1 inside the BCE so the min-max
#: normalisation's exact 0 does not give log(0).
BCE_CLAMP = 1e-4


def _mean_bce(prediction: torch.Tensor, target: torch.Tensor, cells: torch.Tensor) -> torch.Tensor:
    """Mean BCE(P, R(I)) over the chosen ``cells`` (0/1) of the whole batch."""
    p = prediction.float().clamp(BCE_CLAMP, 1.0 - BCE_CLAMP)
    t = target.float()
    per_cell = -(t * torch.log(p) + (1.0 - t) * torch.log1p(-p))
    return (per_cell * cells).sum() / cells.sum().clamp(min=1.0)


def masked_bce(prediction: torch.Tensor, target: torch.Tensor, visible: torch.Tensor) -> torch.Tensor:
    """eq. reconstruction_loss: mean BCE(P, R(I)) over the masked cells
    (``visible == 0``), over the whole batch. All (B, H, W)."""
    return _mean_bce(prediction, target, (visible == 0).float())


def visible_bce(prediction: torch.Tensor, target: torch.Tensor, visible: torch.Tensor) -> torch.Tensor:
    """The same over the visible cells (ours: ``TrainConfig.visible_weight``).
    The paper's loss never looks at them, yet ``plan`` reads P on every
    cell of a map it sees whole."""
    return _mean_bce(prediction, target, (visible != 0).float())


def contrastive(student: torch.Tensor, teacher: torch.Tensor, temperature: float) -> torch.Tensor:
    """eq. contrastive_loss: InfoNCE with cosine similarity; s_i and t_i are
    the positive pair, the other teacher vectors of the batch the negatives."""
    s = F.normalize(student.float(), dim=-1)
    t = F.normalize(teacher.float(), dim=-1)
    logits = s @ t.T / temperature
    return F.cross_entropy(logits, torch.arange(len(s), device=s.device))


def perceptual(features_target: list[torch.Tensor], features_prediction: list[torch.Tensor]) -> torch.Tensor:
    """eq. perceptual_loss: sum over the chosen VGG layers of ||phi_l(I) -
    phi_l(Ĩ)||_2, per map, averaged over the batch. Each layer's norm is
    divided by the square root of its feature count (our choice) so that
    layers of different sizes weigh alike and the term does not grow with
    the map size."""
    total = 0.0
    for a, b in zip(features_target, features_prediction):
        difference = (a.float() - b.float()).flatten(1)
        total = total + (difference.norm(dim=1) / difference.shape[1] ** 0.5).mean()
    return total


def mse(prediction: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Per-map mean squared error, (B,)."""
    return ((prediction.float() - target.float()) ** 2).flatten(1).mean(dim=1)


def psnr(prediction: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Per-map PSNR in dB for data in [0, 1], (B,); 100 dB for a perfect
    match (the error is floored at 1e-10)."""
    error = mse(prediction, target).clamp(min=1e-10)
    return 10.0 * torch.log10(1.0 / error)


def _gaussian_window(size: int, sigma: float, device, dtype) -> torch.Tensor:
    coords = torch.arange(size, device=device, dtype=dtype) - (size - 1) / 2
    g = torch.exp(-(coords ** 2) / (2 * sigma ** 2))
    g = g / g.sum()
    return (g[:, None] * g[None, :])[None, None]


def ssim(prediction: torch.Tensor, target: torch.Tensor, *, window: int = 11, sigma: float = 1.5,
         data_range: float = 1.0) -> torch.Tensor:
    """Per-map SSIM (Wang et al. 2004), (B,): Gaussian window 11 x 11 with
    sigma 1.5, K1 = 0.01, K2 = 0.03, averaged over the positions where the
    window fits inside the map (no padding). Maps need at least 11 x 11."""
    x = prediction.float()[:, None]
    y = target.float()[:, None]
    kernel = _gaussian_window(window, sigma, x.device, x.dtype)
    c1, c2 = (0.01 * data_range) ** 2, (0.03 * data_range) ** 2
    mean_x, mean_y = F.conv2d(x, kernel), F.conv2d(y, kernel)
    var_x = F.conv2d(x * x, kernel) - mean_x ** 2
    var_y = F.conv2d(y * y, kernel) - mean_y ** 2
    cov = F.conv2d(x * y, kernel) - mean_x * mean_y
    value = ((2 * mean_x * mean_y + c1) * (2 * cov + c2)) / ((mean_x ** 2 + mean_y ** 2 + c1) * (var_x + var_y + c2))
    return value.flatten(1).mean(dim=1)
