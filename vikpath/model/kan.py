"""A Kolmogorov-Arnold layer: every input-output edge carries its own learnable
univariate function (paper eq. kan_function)

    phi(z) = w_base * b(z) + w_spline * sum_r c_r B_r(z),

with b = SiLU and B_r the B-spline basis of order k on a grid of G intervals.
Output j is ``sum_i phi_ji(x_i)``. The spline grid can be re-placed from data
(eq. adaptive_grid), ``g = eps * g_uniform + (1 - eps) * g_adaptive``, and the
coefficients are refitted by least squares so the function is kept.

Memory: the basis tensor is (tokens, in_features, G + k). The forward pass
never forms a (tokens, in, out) tensor: the spline term is one matrix product
of the flattened basis with the flattened coefficients, so a layer costs
about ``G + k + 1`` times a plain linear layer, and the rows go through in
chunks of about a megabyte of basis values. Only ``update_grid`` forms the
per-edge values (tokens, in, out), once, without gradients.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def extended_grid(low: torch.Tensor, high: torch.Tensor, grid_size: int, spline_order: int) -> torch.Tensor:
    """Uniform knots for each input: ``grid_size`` intervals on [low, high] plus
    ``spline_order`` more knots beyond each end (so every point inside has a
    full set of ``grid_size + spline_order`` basis functions).
    Returns (in_features, grid_size + 2 * spline_order + 1)."""
    step = (high - low) / grid_size
    offsets = torch.arange(-spline_order, grid_size + spline_order + 1, dtype=low.dtype, device=low.device)
    return low[:, None] + offsets[None, :] * step[:, None]


def uniform_cubic_basis(x: torch.Tensor, grid: torch.Tensor) -> torch.Tensor:
    """The same basis as :func:`bspline_basis` for order 3 on a uniform grid,
    in closed form: with u the position in knot steps, B_r(x) = N(u - r - 2)
    where N(s) = ((2 - |s|)_+^3 - 4 (1 - |s|)_+^3) / 6 is the centred cardinal
    cubic B-spline. About three times fewer tensor operations than the
    recursion, which matters on CPU."""
    step = grid[:, 1] - grid[:, 0]
    u = (x - grid[:, 0]) / step
    shifted = u.unsqueeze(-1) - torch.arange(grid.shape[1] - 4, dtype=x.dtype, device=x.device) - 2.0
    distance = shifted.abs()
    return (torch.clamp(2.0 - distance, min=0.0).pow(3) - 4.0 * torch.clamp(1.0 - distance, min=0.0).pow(3)) / 6.0


def bspline_basis(x: torch.Tensor, grid: torch.Tensor, spline_order: int) -> torch.Tensor:
    """B-spline basis values by the Cox-de Boor recursion.

    ``x``: (tokens, in_features); ``grid``: (in_features, n_knots), each row
    non-decreasing. Returns (tokens, in_features, n_knots - 1 - spline_order).
    A zero-width knot span contributes 0 (the usual 0/0 := 0 convention); the
    reciprocal is taken on the grid, never on ``x``, so gradients stay finite.
    """
    x = x.unsqueeze(-1)
    left, right = grid[:, :-1], grid[:, 1:]
    basis = ((x >= left) & (x < right)).to(x.dtype)
    for order in range(1, spline_order + 1):
        width = grid[:, order:] - grid[:, :-order]            # knot spans t_{r+k} - t_r
        inverse = torch.where(width > 0, 1.0 / torch.where(width > 0, width, torch.ones_like(width)),
                              torch.zeros_like(width))
        rising = (x - grid[:, : -(order + 1)]) * inverse[:, :-1]
        falling = (grid[:, order + 1:] - x) * inverse[:, 1:]
        basis = rising * basis[..., :-1] + falling * basis[..., 1:]
    return basis


class KANLinear(nn.Module):
    """``in_features -> out_features`` KAN layer with SiLU base and B-splines.

    Parameters per edge (j, i): ``base_weight`` (w_base), ``spline_scale``
    (w_spline) and ``spline_coefficients`` c_r, r = 1..G+k. The grid is a
    buffer: it moves only through :meth:`update_grid`, not by gradients.
    """

    def __init__(self, in_features: int, out_features: int, *, grid_size: int = 5, spline_order: int = 3,
                 grid_range: tuple[float, float] = (-1.0, 1.0), grid_eps: float = 0.02):
        super().__init__()
        if grid_size < 1 or spline_order < 0:
            raise ValueError(f"grid_size must be >= 1 and spline_order >= 0, got {grid_size}, {spline_order}")
        self.in_features = in_features
        self.out_features = out_features
        self.grid_size = grid_size
        self.spline_order = spline_order
        self.grid_eps = grid_eps
        low = torch.full((in_features,), float(grid_range[0]))
        high = torch.full((in_features,), float(grid_range[1]))
        self.register_buffer("grid", extended_grid(low, high, grid_size, spline_order))
        self.base_weight = nn.Parameter(torch.empty(out_features, in_features))
        self.spline_scale = nn.Parameter(torch.empty(out_features, in_features))
        self.spline_coefficients = nn.Parameter(torch.empty(out_features, in_features, grid_size + spline_order))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        # The base path starts like a linear layer; the spline path starts as
        # small noise so the layer begins close to ``Linear(SiLU(x))``.
        nn.init.kaiming_uniform_(self.base_weight, a=math.sqrt(5))
        bound = 1.0 / math.sqrt(self.in_features)
        nn.init.uniform_(self.spline_scale, -bound, bound)
        nn.init.normal_(self.spline_coefficients, std=0.1 / math.sqrt(self.grid_size + self.spline_order))

    @property
    def n_basis(self) -> int:
        return self.grid_size + self.spline_order

    def _grid_is_uniform(self) -> bool:
        # Cached on the buffer's storage and version counter (every in-place
        # write, as in update_grid and load_state_dict, bumps the counter),
        # so a GPU is not synchronised on every call.
        version = (self.grid.data_ptr(), self.grid._version)
        if getattr(self, "_uniform_version", None) != version:
            steps = self.grid[:, 1:] - self.grid[:, :-1]
            self._uniform = bool(torch.allclose(steps, steps[:, :1].expand_as(steps), rtol=1e-4, atol=1e-7))
            self._uniform_version = version
        return self._uniform

    def basis(self, x: torch.Tensor) -> torch.Tensor:
        """(tokens, in) -> (tokens, in, G + k), in float32 or wider (the
        recursion loses too much in half precision)."""
        dtype = torch.promote_types(x.dtype, torch.float32)
        grid = self.grid.to(dtype)
        if self.spline_order == 3 and self._grid_is_uniform():
            return uniform_cubic_basis(x.to(dtype), grid)
        return bspline_basis(x.to(dtype), grid, self.spline_order)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        shape = x.shape
        x = x.reshape(-1, self.in_features)
        weights = (self.spline_coefficients * self.spline_scale.unsqueeze(-1)).reshape(self.out_features, -1)
        weights = weights.to(x.dtype)
        # Rows in chunks of about a megabyte of basis values: the elementwise
        # basis work then stays in cache (several times faster on CPU), and
        # without autograd the full basis tensor never exists at once.
        rows = max(64, 2 ** 18 // (self.in_features * self.n_basis))
        outputs = []
        for chunk in x.split(rows):
            basis = self.basis(chunk).to(x.dtype).reshape(chunk.shape[0], -1)
            outputs.append(F.linear(F.silu(chunk), self.base_weight.to(x.dtype)) + F.linear(basis, weights))
        out = outputs[0] if len(outputs) == 1 else torch.cat(outputs)
        return out.reshape(*shape[:-1], self.out_features)

    @torch.no_grad()
    def update_grid(self, x: torch.Tensor, *, eps: float | None = None, margin: float = 0.01) -> None:
        """Re-place the knots from the activations ``x`` (..., in_features) and
        refit the coefficients so each edge function keeps its values on ``x``.

        ``g = eps * g_uniform + (1 - eps) * g_adaptive`` (eq. adaptive_grid):
        g_adaptive puts the G + 1 knots at quantiles of the data, g_uniform
        spreads them evenly over its range. Both are then extended by k
        knots of the uniform step on each side.
        """
        eps = self.grid_eps if eps is None else float(eps)
        if not 0.0 <= eps <= 1.0:
            raise ValueError(f"grid eps must be in [0, 1], got {eps}")
        x = x.reshape(-1, self.in_features).float()
        if x.shape[0] < 2:
            raise ValueError("update_grid needs at least two samples")
        old_values = self._spline_values(x)                       # (tokens, in, out)
        ordered = torch.sort(x, dim=0).values
        quantile_at = torch.linspace(0, x.shape[0] - 1, self.grid_size + 1, device=x.device).round().long()
        adaptive = ordered[quantile_at].T                          # (in, G + 1)
        low, high = ordered[0] - margin, ordered[-1] + margin
        span = torch.clamp(high - low, min=1e-2)                  # constant inputs: keep a usable grid
        high = low + span
        uniform = low[:, None] + torch.linspace(0, 1, self.grid_size + 1, device=x.device)[None, :] * span[:, None]
        adaptive = torch.clamp(adaptive, low[:, None], high[:, None])
        inner = eps * uniform + (1 - eps) * adaptive
        step = span / self.grid_size
        before = inner[:, :1] - step[:, None] * torch.arange(self.spline_order, 0, -1, device=x.device)[None, :]
        after = inner[:, -1:] + step[:, None] * torch.arange(1, self.spline_order + 1, device=x.device)[None, :]
        new_grid = torch.cat([before, inner, after], dim=1)
        # keep the top end inside the last interval (the basis is half-open)
        new_grid[:, self.spline_order + self.grid_size] += 1e-6 * span
        self.grid.copy_(new_grid.to(self.grid.dtype))
        self._fit_coefficients(x, old_values)

    def _spline_values(self, x: torch.Tensor) -> torch.Tensor:
        """Each edge's spline term w_spline * sum_r c_r B_r(x_i): (tokens, in, out)."""
        basis = self.basis(x)                                       # (tokens, in, n_basis)
        weights = self.spline_coefficients * self.spline_scale.unsqueeze(-1)
        return torch.einsum("tib,oib->tio", basis, weights.to(basis.dtype))

    def _fit_coefficients(self, x: torch.Tensor, values: torch.Tensor) -> None:
        """Least squares, per input: basis(x) @ c = values, with a whisker of
        ridge so knot spans holding no data stay determined (at zero)."""
        basis = self.basis(x).transpose(0, 1).double()             # (in, tokens, n_basis)
        target = values.transpose(0, 1).double()                   # (in, tokens, out)
        gram = basis.transpose(1, 2) @ basis
        ridge = 1e-8 * torch.eye(self.n_basis, dtype=gram.dtype, device=gram.device)
        solution = torch.linalg.solve(gram + ridge, basis.transpose(1, 2) @ target)   # (in, n_basis, out)
        scale = self.spline_scale.double()
        safe_scale = torch.where(scale.abs() > 1e-12, scale, torch.ones_like(scale))
        coefficients = solution.permute(2, 0, 1) / safe_scale.unsqueeze(-1)
        coefficients = torch.where(scale.abs().unsqueeze(-1) > 1e-12, coefficients, torch.zeros_like(coefficients))
        self.spline_coefficients.copy_(coefficients.to(self.spline_coefficients.dtype))

    def extra_repr(self) -> str:
        return (f"in_features={self.in_features}, out_features={self.out_features}, "
                f"grid_size={self.grid_size}, spline_order={self.spline_order}")
