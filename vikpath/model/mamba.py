"""The Vision Mamba ("Vim") encoder: the ``mamba`` backbone of the paper's
Table 4 comparison (Zhu et al. 2024, "Vision Mamba: Efficient visual
representation learning with bidirectional state space model").

Same outer interface, patch embedding, positional embedding (bicubically
resized for other map sizes) and drop-path schedule as the Vision
Kansformer (all from ``kansformer.PatchTokenEncoder``); only the blocks
differ. Each block is

    Z = Z + DropPath(BiMamba(LN(Z)))

and BiMamba, for tokens X (B, L, D) with E = expand * D inner channels, is

    x, z  = split(W_in LN(Z))                 W_in: D -> 2E (no bias)
    for o in (forward, backward):             backward = token order reversed
        x_o   = SiLU(CausalDepthwiseConv1d_o(x in o's order))      kernel d_conv
        Delta_o, B_o, C_o = selective parameters of x_o:
              [r, B_o, C_o] = W_x,o x_o        W_x,o: E -> R + 2N (no bias)
              Delta_o = softplus(W_dt,o r + b_dt,o)       R = ceil(D / 16), Delta_o: (B, L, E)
        A_o   = -exp(A_log,o)                 (E, N), input-independent
        h_t   = exp(Delta_t A_o) * h_{t-1} + Delta_t B_t x_t       per channel e, state size N
        y_o,t = C_t . h_t + D_o * x_t         (h_{-1} = 0)
    y     = (y_forward + flip(y_backward)) / 2    back in token order
    out   = W_out (y * SiLU(z))               W_out: E -> D (no bias)

with N = d_state = 16, d_conv = 4, expand = 2 by default. The in/out
projections and the gate z are shared by the two directions; each direction
has its own convolution, W_x, W_dt, b_dt, A_log and D (Vim's "v2"
bidirectional block).

Choices (Vim and Mamba leave these open for our use, or we depart on
purpose):

- **Discretisation**: A_bar = exp(Delta A) (zero-order hold) but
  B_bar x = Delta B x (the Euler simplification the Mamba paper uses in
  practice, and its reference scan), not the exact ZOH
  (Delta A)^-1 (exp(Delta A) - 1) Delta B.
- **The two directions are averaged** (Vim's released models set
  ``if_devide_out``), so a block's output scale does not double.
- **No class token.** Vim puts one in the middle of the sequence for
  classification; our reconstruction head needs exactly one token per
  patch, and the contrastive s_i is the mean of the tokens, as for the
  other backbones.
- **Token order**: row-major over the patch grid (the order the patch
  embedding flattens to); the backward direction is that order reversed.
  No other scan orders.
- **Same depth as the preset**, not twice it: Vim-Ti doubles ViT's depth
  to match parameters; here a Vim block of the ``tiny`` preset has 41 k
  parameters against the ViT block's 50 k and the Kansformer block's 58 k,
  close enough (see docs/model.md for the counts), and the schedule and
  drop-path stay identical.
- **Norm**: LayerNorm as in the other backbones (Vim-Ti uses RMSNorm), the
  residual stream is the plain tensor (no fused add-norm, no fp32 residual).
- **Initialisation**: S4D-real A (A_log = log n, n = 1..N, every channel),
  D = 1, W_dt uniform in +-R^-1/2, b_dt the inverse softplus of a
  log-uniform Delta in [0.001, 0.1] (floored at 1e-4): Mamba's. Every other
  layer keeps PyTorch's default initialisation, as our ViT's layers do (no
  rescaling of W_out by depth).
- **Weight decay**: A_log and D decay like every other parameter (training
  uses one AdamW parameter group for all backbones; Mamba exempts them).
- **Precision**: Delta's softplus, A, the discretisation and the scan run in
  float32 even under mixed precision (as Mamba keeps them).
- **The scan** is plain PyTorch (no mamba_ssm, no Triton): a loop over
  the L tokens, each step one fused multiply-add on all (batch, channel,
  state) entries at once, both directions in the same loop. Its backward is
  written by hand (a reverse loop, dL/dh_t = C_t dL/dy_t + exp(Delta_{t+1} A)
  dL/dh_{t+1}) and recomputes the states rather than keeping them, the way
  Mamba's kernel does; on a CPU it works through the batch a few rows at a
  time so that its (L, rows, E, N) tensors stay in the cache. About six
  times faster than autograd through the same loop (one ``tiny`` block,
  batch 64, one thread: 0.13 s against 0.8 s, forward and backward); tested
  against a per-step, per-channel loop and by ``gradcheck``.
- ``heads`` is not used by this backbone. d_state, d_conv and expand are not
  in ModelConfig: the ``mamba`` backbone always has the defaults above, and a
  model file whose weights do not match them fails to load with a clear
  message (every one of them changes a weight's shape).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn
from torch.autograd.function import once_differentiable

from .kansformer import DropPath, PatchTokenEncoder, drop_path_rates

D_STATE = 16
D_CONV = 4
EXPAND = 2
DT_MIN, DT_MAX, DT_FLOOR = 0.001, 0.1, 1e-4


#: Rows of the batch the CPU scan takes at a time: its (L, S, rows, E, N)
#: work tensors of about this many elements stay in the cache.
CPU_CHUNK_ELEMENTS = 2 ** 20


def selective_scan(u: torch.Tensor, delta: torch.Tensor, A: torch.Tensor, B: torch.Tensor, C: torch.Tensor,
                   D: torch.Tensor) -> torch.Tensor:
    """The selective SSM (S6) over the time axis, first token to last, for
    S independent parameter sets (the two directions) at once:

        h_t = exp(delta_t * A) * h_{t-1} + delta_t * B_t * u_t,   h_{-1} = 0
        y_t = C_t . h_t + D * u_t

    u, delta: (S, batch, L, E); A: (S, E, N); B, C: (S, batch, L, N),
    shared by the E channels; D: (S, E). Returns y (S, batch, L, E).
    Differentiable in every input (a hand-written backward that recomputes
    the states instead of keeping them)."""
    return _SelectiveScan.apply(u, delta, A, B, C, D)


def _row_chunks(u: torch.Tensor, A: torch.Tensor) -> list[slice]:
    sets, batch, length, inner = u.shape
    rows = batch
    if u.device.type == "cpu":
        rows = max(1, CPU_CHUNK_ELEMENTS // (sets * length * inner * A.shape[-1]))
    return [slice(begin, begin + rows) for begin in range(0, batch, rows)]


def _time_first(x: torch.Tensor) -> torch.Tensor:
    """(S, b, L, F) -> (L, S, b, F), contiguous: each step of the scan then
    reads one contiguous slab."""
    return x.permute(2, 0, 1, 3).contiguous()


def _states(u: torch.Tensor, delta: torch.Tensor, A: torch.Tensor, B: torch.Tensor):
    """Time-first u, delta (L, S, b, E), B (L, S, b, N) -> the decays
    exp(delta_t A) and all the states h_t, both (L, S, b, E, N)."""
    decay = (delta.unsqueeze(-1) * A.unsqueeze(1)).exp_()
    h = (delta * u).unsqueeze(-1) * B.unsqueeze(-2)                 # delta_t B_t u_t
    for t in range(1, len(h)):
        h[t].addcmul_(decay[t], h[t - 1])
    return decay, h


def _sum_over_time_and_rows(g: torch.Tensor, delta: torch.Tensor) -> torch.Tensor:
    """sum over t and b of g (L, S, b, E, N) * delta (L, S, b, E): (S, E, N),
    as one batched matrix product (several times faster than einsum here)."""
    length, sets, rows, inner, state = g.shape
    g = g.permute(1, 3, 0, 2, 4).reshape(sets, inner, length * rows, state)
    delta = delta.permute(1, 3, 0, 2).reshape(sets, inner, 1, length * rows)
    return (delta @ g).squeeze(-2)


class _SelectiveScan(torch.autograd.Function):
    """The scan in chunks of batch rows, nothing of size (L, E, N) kept
    between forward and backward. With autograd through a plain loop, every
    step's (batch, E, N) operands would be kept and every big temporary
    freshly allocated (and page-faulted), several times slower on a CPU."""

    @staticmethod
    def forward(ctx, u, delta, A, B, C, D):
        ctx.save_for_backward(u, delta, A, B, C, D)
        y = torch.empty_like(u)
        for rows in _row_chunks(u, A):
            u_t, delta_t, B_t, C_t = (_time_first(x[:, rows]) for x in (u, delta, B, C))
            _, h = _states(u_t, delta_t, A, B_t)
            y[:, rows] = (h * C_t.unsqueeze(-2)).sum(-1).permute(1, 2, 0, 3)
        return y.addcmul_(D[:, None, None], u)

    @staticmethod
    @once_differentiable
    def backward(ctx, grad_y):
        u, delta, A, B, C, D = ctx.saved_tensors
        grad_u, grad_delta, grad_B, grad_C = (torch.empty_like(x) for x in (u, delta, B, C))
        grad_A = torch.zeros_like(A)
        for rows in _row_chunks(u, A):
            u_t, delta_t, B_t, C_t, gy = (_time_first(x[:, rows]) for x in (u, delta, B, C, grad_y))
            decay, h = _states(u_t, delta_t, A, B_t)
            grad_C[:, rows] = (gy.unsqueeze(-2) @ h).squeeze(-2).permute(1, 2, 0, 3)
            # dL/dh_t = C_t gy_t + exp(delta_{t+1} A) dL/dh_{t+1}, last token first
            gh = gy.unsqueeze(-1) * C_t.unsqueeze(-2)
            for t in range(len(gh) - 2, -1, -1):
                gh[t].addcmul_(decay[t + 1], gh[t + 1])
            # dL/d(delta_t A) = dL/dh_t * h_{t-1} * exp(delta_t A), zero at t = 0 (h_{-1} = 0)
            g_log = decay
            g_log[1:].mul_(gh[1:]).mul_(h[:-1])
            g_log[0].zero_()
            grad_A += _sum_over_time_and_rows(g_log, delta_t)
            g_delta = g_log.mul_(A.unsqueeze(1)).sum(-1)
            g_drive = (gh * B_t.unsqueeze(-2)).sum(-1)               # dL/d(delta_t u_t)
            grad_B[:, rows] = ((delta_t * u_t).unsqueeze(-2) @ gh).squeeze(-2).permute(1, 2, 0, 3)
            grad_u[:, rows] = (g_drive * delta_t).permute(1, 2, 0, 3)
            grad_delta[:, rows] = g_drive.mul_(u_t).add_(g_delta).permute(1, 2, 0, 3)
        grad_u.addcmul_(D[:, None, None], grad_y)
        grad_D = (grad_y * u).sum(dim=(1, 2))
        return grad_u, grad_delta, grad_A, grad_B, grad_C, grad_D


class ScanBranch(nn.Module):
    """One direction of BiMamba: the causal depthwise convolution and the
    selective SSM's own parameters. Works on tokens already in its order."""

    def __init__(self, inner: int, *, d_state: int, d_conv: int, dt_rank: int):
        super().__init__()
        self.d_state, self.dt_rank = d_state, dt_rank
        self.conv1d = nn.Conv1d(inner, inner, kernel_size=d_conv, groups=inner, padding=d_conv - 1)
        self.x_proj = nn.Linear(inner, dt_rank + 2 * d_state, bias=False)
        self.dt_proj = nn.Linear(dt_rank, inner)
        with torch.no_grad():
            bound = dt_rank ** -0.5
            self.dt_proj.weight.uniform_(-bound, bound)
            dt = torch.exp(torch.rand(inner) * (math.log(DT_MAX) - math.log(DT_MIN)) + math.log(DT_MIN))
            dt = dt.clamp(min=DT_FLOOR)
            self.dt_proj.bias.copy_(dt + torch.log(-torch.expm1(-dt)))   # softplus^-1(dt)
        self.A_log = nn.Parameter(torch.log(torch.arange(1, d_state + 1, dtype=torch.float32)).repeat(inner, 1))
        self.D = nn.Parameter(torch.ones(inner))

    def scan_inputs(self, x: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """x (B, L, E) -> the scan's u, delta (B, L, E) and B, C (B, L, N),
        all float32."""
        length = x.shape[1]
        u = F.silu(self.conv1d(x.transpose(1, 2))[..., :length].transpose(1, 2))  # causal: t-3..t
        low_rank, B, C = self.x_proj(u).split([self.dt_rank, self.d_state, self.d_state], dim=-1)
        delta = F.softplus(self.dt_proj(low_rank).float())
        return u.float(), delta, B.float(), C.float()

    def A(self) -> torch.Tensor:
        return -torch.exp(self.A_log.float())


class BiMamba(nn.Module):
    """Vim's bidirectional Mamba mixer: (B, L, dim) -> (B, L, dim)."""

    def __init__(self, dim: int, *, d_state: int = D_STATE, d_conv: int = D_CONV, expand: int = EXPAND):
        super().__init__()
        inner = expand * dim
        branch = dict(d_state=d_state, d_conv=d_conv, dt_rank=math.ceil(dim / 16))
        self.in_proj = nn.Linear(dim, 2 * inner, bias=False)
        self.forward_branch = ScanBranch(inner, **branch)
        self.backward_branch = ScanBranch(inner, **branch)
        self.out_proj = nn.Linear(inner, dim, bias=False)

    def forward(self, hidden: torch.Tensor) -> torch.Tensor:
        x, z = self.in_proj(hidden).chunk(2, dim=-1)
        ahead = self.forward_branch.scan_inputs(x)
        behind = self.backward_branch.scan_inputs(x.flip(1))
        with torch.autocast(device_type=hidden.device.type, enabled=False):
            # both directions in one scan: a leading axis of 2
            u, delta, B, C = (torch.stack(pair) for pair in zip(ahead, behind))
            A = torch.stack([self.forward_branch.A(), self.backward_branch.A()])                   # (2, E, N)
            D = torch.stack([self.forward_branch.D, self.backward_branch.D]).float()               # (2, E)
            y = selective_scan(u, delta, A, B, C, D)                                               # (2, B, L, E)
            y = 0.5 * (y[0] + y[1].flip(1))
        return self.out_proj(y.to(z.dtype) * F.silu(z))


class MambaBlock(nn.Module):
    """Z = Z + DropPath(BiMamba(LN(Z)))."""

    def __init__(self, dim: int, drop_path: float, **mixer):
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.mixer = BiMamba(dim, **mixer)
        self.drop_path = DropPath(drop_path)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.drop_path(self.mixer(self.norm(x)))


class VisionMamba(PatchTokenEncoder):
    """Occupancy (B, 1, H, W) with H, W multiples of ``patch_size`` ->
    tokens (B, H/p * W/p, dim) after the final LayerNorm."""

    def __init__(self, *, image_size: int, patch_size: int, dim: int, depth: int, drop_path: float = 0.1,
                 d_state: int = D_STATE, d_conv: int = D_CONV, expand: int = EXPAND, in_channels: int = 1):
        super().__init__(image_size=image_size, patch_size=patch_size, dim=dim, in_channels=in_channels)
        self.blocks = nn.ModuleList(MambaBlock(dim, rate, d_state=d_state, d_conv=d_conv, expand=expand)
                                    for rate in drop_path_rates(depth, drop_path))
        self.norm = nn.LayerNorm(dim)
