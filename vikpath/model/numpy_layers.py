"""The P network's layers in numpy and numba, for CPU inference without torch.

Each function computes what the torch module of the same name computes in
``kan``, ``kansformer`` and ``head`` (float32 throughout), so a model trained
with torch predicts the same P here (``numpy_network`` wires them up; the
tests hold the two within 1e-4). Matrix products go to numpy (its BLAS uses
both cores); the element-wise work that numpy would do in many passes over
memory (GELU, LayerNorm, the B-spline basis, the 3x3 convolutions) is in
numba kernels, compiled once and cached like the search kernels. Every
kernel runs on its caller's thread and releases the GIL (``nogil``), so
``numpy_network`` can run two chunks of maps at once.

No kernel here calls ``np.dot``: inside numba that needs scipy's BLAS, which
the command line keeps out of its start-up (see ``vikpath.commands.startup``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_SQRT_HALF = np.float32(1.0 / math.sqrt(2.0))


# -- activations --------------------------------------------------------------

@njit(cache=True, inline="always", error_model="numpy")
def _gelu(value):
    """torch's default (exact, erf-based) GELU, x/2 (1 + erf(x/sqrt 2)).

    erf by Abramowitz & Stegun 7.1.28, erf(z) = 1 - (1 + a1 z + ... + a6 z^6)^-16
    for z >= 0 (absolute error below 3e-7, so below 1e-6 on GELU for |x|
    up to 6; the tests check it against ``math.erf``). It needs no exp, so
    the loops that call it vectorise; numba's ``math.erf`` is a scalar libm
    call, fifty times slower here, and GELU runs on every cell of the head's
    full-resolution feature maps. For large |x| the power overflows to inf
    and the formula gives 0 or x exactly."""
    size = abs(value)
    z = size * _SQRT_HALF
    p = np.float32(1.0) + z * (np.float32(0.0705230784) + z * (np.float32(0.0422820123) + z * (
        np.float32(0.0092705272) + z * (np.float32(0.0001520143) + z * (
            np.float32(0.0002765672) + z * np.float32(0.0000430638))))))
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    # x/2 (1 + sign(x) erf(|x|/sqrt 2)) = (x + |x| - |x| / p) / 2
    return np.float32(0.5) * (value + size - size / p)


@njit(cache=True, nogil=True, error_model="numpy")
def _gelu_flat(values):
    for i in range(values.size):
        values[i] = _gelu(values[i])


def gelu_(x: np.ndarray) -> np.ndarray:
    """GELU in place on a contiguous float32 array; returns ``x``."""
    _gelu_flat(x.reshape(-1))
    return x


@njit(cache=True, nogil=True, error_model="numpy")
def _silu_from_exp(values, exp_minus):
    """``exp_minus[i] = values[i] / (1 + exp_minus[i])``, given exp(-x) there."""
    for i in range(values.size):
        exp_minus[i] = values[i] / (np.float32(1.0) + exp_minus[i])


def silu(x: np.ndarray) -> np.ndarray:
    """x * sigmoid(x) = x / (1 + exp(-x)) (the KAN layer's base function), a
    new array. The exp is numpy's, which is vectorised; numba's is a scalar
    libm call (3.5x slower for the whole function on a block's tokens).
    Below x = -88 exp(-x) is inf in float32 and the quotient the right -0."""
    with np.errstate(over="ignore"):
        out = np.exp(-x)
    _silu_from_exp(x.reshape(-1), out.reshape(-1))
    return out


# -- LayerNorm, Linear, attention ---------------------------------------------

# reassoc: the row sums in vector lanes, not one by one (4x faster; the
# result moves by a few float32 ulps, far inside the 1e-4 kept to torch).
@njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc", "nsz", "contract"})
def _layer_norm_rows(x, weight, bias, eps, out):
    rows, width = x.shape
    for r in range(rows):
        mean = np.float32(0.0)
        for c in range(width):
            mean += x[r, c]
        mean /= width
        var = np.float32(0.0)
        for c in range(width):
            d = x[r, c] - mean
            var += d * d
        scale = np.float32(1.0) / np.sqrt(var / width + eps)
        for c in range(width):
            out[r, c] = (x[r, c] - mean) * scale * weight[c] + bias[c]


def layer_norm(x: np.ndarray, weight: np.ndarray, bias: np.ndarray, eps: float = 1e-5) -> np.ndarray:
    """LayerNorm over the last axis (biased variance, as torch)."""
    flat = np.ascontiguousarray(x).reshape(-1, x.shape[-1])
    out = np.empty_like(flat)
    _layer_norm_rows(flat, weight, bias, np.float32(eps), out)
    return out.reshape(x.shape)


def linear(x: np.ndarray, weight_t: np.ndarray, bias: np.ndarray | None) -> np.ndarray:
    """``x @ W.T + b`` with ``weight_t`` = W.T stored contiguously."""
    out = x @ weight_t
    if bias is not None:
        out += bias
    return out


@njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc", "nsz", "nnan", "ninf"})
def _shift_rows(logits, scale):
    """Each row of ``logits`` (rows, n), in place, to (row - max(row)) * scale
    (scale > 0): softmax's argument, the largest 0 so that exp cannot overflow."""
    rows, n = logits.shape
    for r in range(rows):
        row = logits[r]
        top = row[0]
        for c in range(1, n):
            top = max(top, row[c])
        for c in range(n):
            row[c] = (row[c] - top) * scale


@njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc", "nsz", "contract"})
def _normalise_rows(weights):
    """Each row of ``weights`` (rows, n), in place, divided by its sum."""
    rows, n = weights.shape
    for r in range(rows):
        row = weights[r]
        total = np.float32(0.0)
        for c in range(n):
            total += row[c]
        inverse = np.float32(1.0) / total
        for c in range(n):
            row[c] *= inverse


def self_attention(x: np.ndarray, heads: int, qkv_t: np.ndarray, qkv_bias: np.ndarray,
                   proj_t: np.ndarray, proj_bias: np.ndarray) -> np.ndarray:
    """Multi-head self-attention (B, T, D) -> (B, T, D), as ``SelfAttention``:
    softmax(q k^T / sqrt(d_head)) v per head, then the output projection.

    q, k and v stay strided views of the qkv product, each head's (T, d_head)
    block a plain BLAS operand, and the heads' outputs go straight to their
    places in the (B, T, heads, d_head) result; the softmax's row max and sum
    are numba loops around numpy's vectorised exp (numpy's reductions along
    a 64-long axis took 60% of the attention)."""
    batch, tokens, dim = x.shape
    d_head = dim // heads
    qkv = linear(x, qkv_t, qkv_bias)                                   # (B, T, 3 D)
    query = qkv[:, :, :dim].reshape(batch, tokens, heads, d_head).transpose(0, 2, 1, 3)
    key_t = qkv[:, :, dim:2 * dim].reshape(batch, tokens, heads, d_head).transpose(0, 2, 3, 1)
    value = qkv[:, :, 2 * dim:].reshape(batch, tokens, heads, d_head).transpose(0, 2, 1, 3)
    logits = np.matmul(query, key_t)                                   # (B, heads, T, T)
    rows = logits.reshape(-1, tokens)
    _shift_rows(rows, np.float32(1.0 / math.sqrt(d_head)))
    np.exp(rows, out=rows)
    _normalise_rows(rows)
    out = np.empty((batch, tokens, heads, d_head), dtype=np.float32)
    np.matmul(logits, value, out=out.transpose(0, 2, 1, 3))
    return linear(out.reshape(batch, tokens, dim), proj_t, proj_bias)


# -- the KAN layer's B-spline basis --------------------------------------------

@njit(cache=True, nogil=True, error_model="numpy")
def _uniform_cubic_basis(x, origin, step, n_basis, out):
    """``out[t, r * features + i] = N(u_i - r - 2)``, u_i = (x[t, i] - origin_i) / step_i,
    N the centred cardinal cubic B-spline (see ``kan.uniform_cubic_basis``).

    Basis function r of every input side by side (not the n_basis functions
    of each input): the inner loop then runs over the inputs, contiguous in
    both ``u`` and ``out``, and vectorises (1.9x faster than the input-major
    layout, same values); :class:`KANWeights` orders its spline rows to match."""
    tokens, features = x.shape
    u = np.empty(features, dtype=np.float32)
    for t in range(tokens):
        for i in range(features):
            u[i] = (x[t, i] - origin[i]) / step[i] - np.float32(2.0)
        for r in range(n_basis):
            base = r * features
            offset = np.float32(r)
            for i in range(features):
                s = abs(u[i] - offset)
                a = max(np.float32(2.0) - s, np.float32(0.0))
                b = max(np.float32(1.0) - s, np.float32(0.0))
                out[t, base + i] = (a * a * a - np.float32(4.0) * (b * b * b)) / np.float32(6.0)


def bspline_basis(x: np.ndarray, grid: np.ndarray, spline_order: int) -> np.ndarray:
    """Cox-de Boor recursion for any knots, as ``kan.bspline_basis``:
    (tokens, in) and (in, n_knots) -> (tokens, in, n_knots - 1 - order)."""
    x = x[..., None]
    basis = ((x >= grid[:, :-1]) & (x < grid[:, 1:])).astype(np.float32)
    for order in range(1, spline_order + 1):
        width = grid[:, order:] - grid[:, :-order]
        inverse = np.where(width > 0, 1.0 / np.where(width > 0, width, 1.0), 0.0).astype(np.float32)
        rising = (x - grid[:, : -(order + 1)]) * inverse[:, :-1]
        falling = (grid[:, order + 1:] - x) * inverse[:, 1:]
        basis = rising * basis[..., :-1] + falling * basis[..., 1:]
    return basis


def grid_is_uniform(grid: np.ndarray) -> bool:
    """The test ``KANLinear`` uses to pick the closed-form cubic basis."""
    steps = grid[:, 1:] - grid[:, :-1]
    return bool(np.allclose(steps, steps[:, :1], rtol=1e-4, atol=1e-7))


class KANWeights:
    """One ``KANLinear`` laid out for inference: the base weight transposed,
    the spline coefficients times their scales flattened to (n_basis * in,
    out), basis-major as :meth:`basis` lays out its columns."""

    def __init__(self, state: dict, spline_order: int):
        grid = np.ascontiguousarray(state["grid"], dtype=np.float32)
        self.grid = grid
        self.spline_order = spline_order
        self.cubic_uniform = spline_order == 3 and grid_is_uniform(grid)
        self.origin = np.ascontiguousarray(grid[:, 0])
        self.step = np.ascontiguousarray(grid[:, 1] - grid[:, 0])
        self.n_basis = state["spline_coefficients"].shape[-1]
        self.base_t = np.ascontiguousarray(state["base_weight"].T, dtype=np.float32)
        spline = state["spline_coefficients"].astype(np.float32) * state["spline_scale"].astype(np.float32)[..., None]
        # (out, in, n_basis) -> rows r * in + i
        self.spline_t = np.ascontiguousarray(spline.transpose(2, 1, 0).reshape(-1, spline.shape[0]))

    def basis(self, x: np.ndarray) -> np.ndarray:
        """(tokens, in) -> (tokens, n_basis * in): column r * in + i holds
        basis function r of input i."""
        if self.cubic_uniform:
            out = np.empty((x.shape[0], x.shape[1] * self.n_basis), dtype=np.float32)
            _uniform_cubic_basis(x, self.origin, self.step, self.n_basis, out)
            return out
        basis = bspline_basis(x, self.grid, self.spline_order)          # (tokens, in, n_basis)
        return np.ascontiguousarray(basis.transpose(0, 2, 1)).reshape(x.shape[0], -1)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """phi summed over the inputs: SiLU(x) W_base^T + basis(x) W_spline^T.

        The products map by map (a (B, T, in) stack is B matrix products, as
        :func:`linear`'s are), not one product of all B * T tokens: BLAS
        blocks a tall product's rows by their count, which moved a window's
        scores in the last bits with its place in its batch (2,900 of 4,096
        cells). So a map's scores are the same bits alone as in any batch,
        which lets a Planner re-score only the windows a change touches; it
        costs nothing measurable (1.11 against 1.15 ms a window in 16)."""
        x = np.ascontiguousarray(x, dtype=np.float32)
        flat = x.reshape(-1, x.shape[-1])
        stacked = x.shape[:-1] + (-1,)
        out = np.matmul(silu(flat).reshape(stacked), self.base_t)
        out += np.matmul(self.basis(flat).reshape(stacked), self.spline_t)
        return out


# -- convolutions ---------------------------------------------------------------

@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _taps(kernel, a0, a1, a2, m0, m1, m2, b0, b1, b2):
    """The 3x3 ``kernel`` times the window of rows above (a), middle (m), below (b)."""
    return (kernel[0, 0] * a0 + kernel[0, 1] * a1 + kernel[0, 2] * a2
            + kernel[1, 0] * m0 + kernel[1, 1] * m1 + kernel[1, 2] * m2
            + kernel[2, 0] * b0 + kernel[2, 1] * b1 + kernel[2, 2] * b2)


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _conv_row(out_row, above, middle, below, kernel, width):
    """One output row += the 3x3 kernel over three padded input rows; the
    nine taps in one pass keep the row's partial sums out of memory."""
    for c in range(width):
        out_row[c] += _taps(kernel, above[c], above[c + 1], above[c + 2], middle[c], middle[c + 1],
                            middle[c + 2], below[c], below[c + 1], below[c + 2])


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _conv_row_pair(out_row, out_row_2, above, middle, below, kernel, kernel_2, width):
    """:func:`_conv_row` for two output channels at once: each input value
    is loaded once for both (20% faster than two passes; more channels at
    once ran out of registers and was 2-5x slower)."""
    for c in range(width):
        a0, a1, a2 = above[c], above[c + 1], above[c + 2]
        m0, m1, m2 = middle[c], middle[c + 1], middle[c + 2]
        b0, b1, b2 = below[c], below[c + 1], below[c + 2]
        out_row[c] += _taps(kernel, a0, a1, a2, m0, m1, m2, b0, b1, b2)
        out_row_2[c] += _taps(kernel_2, a0, a1, a2, m0, m1, m2, b0, b1, b2)


#: What :func:`conv3x3` applies to its output.
NO_ACTIVATION, GELU, RELU = 0, 1, 2


@njit(cache=True, inline="always", error_model="numpy")
def _activate(plane, activation):
    height, width = plane.shape
    if activation == GELU:
        for y in range(height):
            for col in range(width):
                plane[y, col] = _gelu(plane[y, col])
    elif activation == RELU:
        for y in range(height):
            for col in range(width):
                plane[y, col] = max(plane[y, col], np.float32(0.0))


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _conv_planes(padded, weight, bias, activation, out, b, co, pair):
    """Output plane (b, co) of :func:`conv3x3` from the zero-padded input,
    and with ``pair`` plane (b, co + 1) beside it."""
    c_in = padded.shape[1]
    height, width = out.shape[2], out.shape[3]
    plane = out[b, co]
    plane[:, :] = bias[co]
    if pair:
        plane_2 = out[b, co + 1]
        plane_2[:, :] = bias[co + 1]
    for ci in range(c_in):
        source = padded[b, ci]
        if pair:
            kernel, kernel_2 = weight[co, ci], weight[co + 1, ci]
            for y in range(height):
                _conv_row_pair(plane[y], plane_2[y], source[y], source[y + 1], source[y + 2], kernel, kernel_2,
                               width)
        else:
            kernel = weight[co, ci]
            for y in range(height):
                _conv_row(plane[y], source[y], source[y + 1], source[y + 2], kernel, width)
    _activate(plane, activation)
    if pair:
        _activate(plane_2, activation)


@njit(cache=True, inline="always")
def _padded(x):
    # Loops, not a slice assignment: numba compiles an array assignment with
    # the code of its shape-mismatch error message, which took 4 s of the
    # first run's 9 s compile of conv3x3.
    batch, c_in, height, width = x.shape
    padded = np.zeros((batch, c_in, height + 2, width + 2), dtype=np.float32)
    for b in range(batch):
        for c in range(c_in):
            for y in range(height):
                for col in range(width):
                    padded[b, c, y + 1, col + 1] = x[b, c, y, col]
    return padded


@njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def conv3x3(x, weight, bias, activation):
    """3x3 convolution, zero padding 1, stride 1 (``nn.Conv2d(a, b, 3,
    padding=1)``), then ``activation`` (NO_ACTIVATION, GELU or RELU):
    (B, Cin, H, W) -> (B, Cout, H, W). On the calling thread, without the
    GIL: callers get both cores by running chunks of maps on two threads
    (see ``numpy_network``), with a few maps per chunk so that input and
    output stay in the core's caches."""
    batch, _, height, width = x.shape
    c_out = weight.shape[0]
    padded = _padded(x)
    out = np.empty((batch, c_out, height, width), dtype=np.float32)
    for b in range(batch):
        for co in range(0, c_out - 1, 2):
            _conv_planes(padded, weight, bias, activation, out, b, co, True)
        if c_out % 2:
            _conv_planes(padded, weight, bias, activation, out, b, c_out - 1, False)
    return out


# -- the positional embedding's resize ------------------------------------------

def _cubic_weights(t: float, a: float = -0.75) -> tuple[float, float, float, float]:
    """Keys' cubic convolution weights for the taps at -1, 0, 1, 2 (torch's A = -0.75)."""
    def near(d):
        return ((a + 2) * d - (a + 3)) * d * d + 1

    def far(d):
        return ((a * d - 5 * a) * d + 8 * a) * d - 4 * a

    return far(t + 1), near(t), near(1 - t), far(2 - t)


def bicubic_matrix(in_size: int, out_size: int) -> np.ndarray:
    """(out_size, in_size) matrix M with ``M @ v`` = torch's 1-D bicubic
    resize of v (``F.interpolate(mode="bicubic", align_corners=False)``:
    source = (i + 0.5) * in/out - 0.5, taps clamped to the edge)."""
    matrix = np.zeros((out_size, in_size), dtype=np.float64)
    scale = in_size / out_size
    for i in range(out_size):
        source = (i + 0.5) * scale - 0.5
        left = math.floor(source)
        for offset, w in zip(range(-1, 3), _cubic_weights(source - left)):
            matrix[i, min(max(left + offset, 0), in_size - 1)] += w
    return matrix


def resize_table(table: np.ndarray, out_h: int, out_w: int) -> np.ndarray:
    """A (h, w, D) table resized to (out_h, out_w, D), bicubically, each axis in turn."""
    rows = bicubic_matrix(table.shape[0], out_h)
    cols = bicubic_matrix(table.shape[1], out_w)
    return np.einsum("ih,hwd,jw->ijd", rows, table.astype(np.float64), cols).astype(np.float32)
