"""KANLinear: the B-spline basis against scipy, grid updates, edge cases, gradients."""

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="needs torch (the train extra; .ci/run installs the CPU build)")
from scipy.interpolate import BSpline

from vikpath.model.kan import KANLinear, bspline_basis, extended_grid, uniform_cubic_basis


def scipy_basis(x: np.ndarray, knots: np.ndarray, order: int) -> np.ndarray:
    """Every B-spline of the knot vector at x, by scipy (0 outside the base interval)."""
    count = len(knots) - order - 1
    spline = BSpline(knots, np.eye(count), order, extrapolate=False)
    return np.nan_to_num(spline(x))


def test_basis_equals_scipy_on_the_uniform_grid():
    grid = extended_grid(torch.tensor([-1.0, 0.0], dtype=torch.float64), torch.tensor([1.0, 3.0], dtype=torch.float64), 5, 3)
    x = torch.stack([torch.linspace(-1.0, 0.999, 301), torch.linspace(0.0, 2.999, 301)], 1).double()
    ours_recursive = bspline_basis(x, grid, 3).numpy()
    ours_closed_form = uniform_cubic_basis(x, grid).numpy()
    for column in range(2):
        reference = scipy_basis(x[:, column].numpy(), grid[column].numpy(), 3)
        np.testing.assert_allclose(ours_recursive[:, column], reference, atol=1e-12)
        np.testing.assert_allclose(ours_closed_form[:, column], reference, atol=1e-12)


@pytest.mark.parametrize("order", [1, 2, 3])
def test_basis_equals_scipy_on_an_uneven_grid(order):
    rng = np.random.default_rng(0)
    knots = np.sort(rng.uniform(-2, 2, 5 + 2 * order + 1))
    x = np.linspace(knots[order], knots[-order - 1] - 1e-9, 200)
    ours = bspline_basis(torch.tensor(x)[:, None], torch.tensor(knots)[None], order)[:, 0].numpy()
    np.testing.assert_allclose(ours, scipy_basis(x, knots, order), atol=1e-10)


def test_basis_is_a_partition_of_unity_inside_the_grid():
    layer = KANLinear(3, 2).double()
    x = torch.rand(500, 3, dtype=torch.float64) * 1.999 - 1.0     # inside [-1, 1)
    total = layer.basis(x).sum(-1)
    np.testing.assert_allclose(total.numpy(), 1.0, atol=1e-12)
    outside = layer.basis(torch.full((1, 3), 5.0, dtype=torch.float64))
    assert float(outside.abs().max()) == 0.0


def test_forward_is_base_plus_splines_per_edge():
    torch.manual_seed(0)
    layer = KANLinear(3, 2).double()
    x = torch.rand(7, 3, dtype=torch.float64) * 2 - 1
    grid = layer.grid.numpy()
    expected = np.zeros((7, 2))
    for j in range(2):
        for i in range(3):
            splines = scipy_basis(x[:, i].numpy(), grid[i], 3) @ layer.spline_coefficients[j, i].detach().numpy()
            silu = x[:, i].numpy() / (1 + np.exp(-x[:, i].numpy()))
            expected[:, j] += layer.base_weight[j, i].item() * silu + layer.spline_scale[j, i].item() * splines
    # the grid buffer was built in float32, hence the looser tolerance
    np.testing.assert_allclose(layer(x).detach().numpy(), expected, atol=1e-6)


@torch.no_grad()
def test_grid_update_keeps_the_outputs():
    torch.manual_seed(1)
    layer = KANLinear(4, 3)
    layer.spline_coefficients.normal_(0, 1.0)        # rough functions, far from the initial ones
    x = torch.rand(2000, 4) * 2 - 1
    before = layer(x)
    layer.update_grid(x, eps=0.02)
    after = layer(x)
    assert not torch.allclose(layer.grid, extended_grid(torch.full((4,), -1.0), torch.full((4,), 1.0), 5, 3))
    # a least-squares refit on a different grid: close, not exact
    assert float((after - before).abs().mean()) < 0.02 * float(before.std())


@torch.no_grad()
def test_grid_update_onto_the_same_grid_is_exact():
    layer = KANLinear(2, 2)
    x = torch.linspace(-1, 1, 1001)[:, None].repeat(1, 2)   # uniform eps=1 grid = the initial grid
    before = layer(x)
    layer.update_grid(x, eps=1.0, margin=0.0)
    torch.testing.assert_close(layer(x), before, rtol=0, atol=1e-6)


def test_grid_update_mixes_uniform_and_adaptive_knots():
    layer = KANLinear(1, 1, grid_size=4, spline_order=1)
    x = torch.tensor([[0.0], [0.0], [0.0], [1.0], [9.0]])
    layer.update_grid(x, eps=1.0, margin=0.0)
    np.testing.assert_allclose(layer.grid[0, 1:-1].numpy(), [0, 2.25, 4.5, 6.75, 9.0], atol=1e-4)
    layer.update_grid(x, eps=0.0, margin=0.0)
    # adaptive: the quantiles of the data (0, 0, 0, 1, 9), at the five inner knots
    np.testing.assert_allclose(layer.grid[0, 1:-1].numpy(), [0, 0, 0, 1, 9], atol=1e-4)


@pytest.mark.parametrize("eps", [0.0, 0.02, 1.0])
def test_constant_and_repeated_inputs_give_no_nan(eps):
    layer = KANLinear(3, 2)
    constant = torch.full((64, 3), 0.3, requires_grad=True)
    layer(constant).sum().backward()
    layer.update_grid(constant.detach(), eps=eps)
    repeated = torch.tensor([[0.1, 0.1, 0.1], [0.1, 0.1, 0.1], [0.5, 0.5, 0.5]]).repeat(10, 1).requires_grad_()
    layer.update_grid(repeated.detach(), eps=eps)
    out = layer(repeated)
    out.sum().backward()
    assert torch.isfinite(out).all() and torch.isfinite(repeated.grad).all()
    assert all(torch.isfinite(p.grad).all() for p in layer.parameters())


def test_gradients_check_in_float64():
    torch.manual_seed(2)
    layer = KANLinear(3, 2, grid_size=3).double()
    x = (torch.rand(5, 3, dtype=torch.float64) * 1.8 - 0.9).requires_grad_()
    assert torch.autograd.gradcheck(lambda inp: layer(inp), (x,))
    names = ("base_weight", "spline_scale", "spline_coefficients")
    params = tuple(getattr(layer, name).detach().clone().requires_grad_() for name in names)
    assert torch.autograd.gradcheck(
        lambda *values: torch.func.functional_call(layer, dict(zip(names, values)), (x,)), params)


def test_gradients_check_on_an_updated_uneven_grid():
    torch.manual_seed(3)
    layer = KANLinear(2, 2, grid_size=4).double()
    layer.update_grid(torch.randn(100, 2, dtype=torch.float64) ** 3, eps=0.1)
    x = (torch.randn(4, 2, dtype=torch.float64) * 0.3).requires_grad_()
    assert torch.autograd.gradcheck(layer, (x,))


def test_chunked_forward_matches_one_pass():
    torch.manual_seed(4)
    layer = KANLinear(64, 8)
    x = torch.randn(3000, 64)          # several chunks of rows
    weights = (layer.spline_coefficients * layer.spline_scale.unsqueeze(-1)).reshape(8, -1)
    whole = torch.nn.functional.linear(torch.nn.functional.silu(x), layer.base_weight) + \
        torch.nn.functional.linear(layer.basis(x).reshape(3000, -1), weights)
    torch.testing.assert_close(layer(x), whole, rtol=1e-5, atol=1e-5)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError):
        KANLinear(2, 2, grid_size=0)
    with pytest.raises(ValueError):
        KANLinear(2, 2).update_grid(torch.zeros(10, 2), eps=1.5)
