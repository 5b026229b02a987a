"""The numpy engine against stored torch outputs: the parity check that runs
without torch (``tests/fixtures/make_torch_references.py`` made them; the
tests in test_model_numpy_engine.py check the same live where torch is
installed)."""

from pathlib import Path

import numpy as np
import pytest

from vikpath.model import inference

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
REFERENCES = np.load(FIXTURES / "torch_references.npz")
# The bound on P the live parity tests use (max abs): float32 rounding in two
# engines that sum in different orders stays two orders of magnitude below.
PARITY = 1e-4
MODELS = sorted({key.split("/")[0] for key in REFERENCES.files if "/" in key})


def _model_path(label: str) -> Path:
    if label == "micro":
        return FIXTURES / "micro.pt"
    return inference.bundled_model_path().parent / f"{label}.pt"


def test_every_bundled_model_has_references():
    bundled = {path.stem for path in inference.bundled_model_path().parent.glob("vikpath-*.pt")}
    assert bundled and bundled <= set(MODELS), "run tests/fixtures/make_torch_references.py"


@pytest.mark.parametrize("label", MODELS)
@pytest.mark.parametrize("maps", ["batch", "large"])
def test_numpy_engine_equals_stored_torch_output(label, maps):
    model = inference.load_model(_model_path(label), engine="numpy")
    assert model.engine == "numpy"
    got = inference.predict_prob_maps(model, REFERENCES[f"maps_{maps}"])
    expected = REFERENCES[f"{label}/{maps}"]
    assert got.shape == expected.shape and got.dtype == expected.dtype
    assert np.abs(got - expected).max() < PARITY


def test_the_comparison_can_fail():
    """The stored P of one model against the numpy engine running another:
    off by far more than the bound, so a wrong network or layer is caught."""
    other = inference.load_model(inference.bundled_model_path(), engine="numpy")
    got = inference.predict_prob_maps(other, REFERENCES["maps_batch"])
    assert np.abs(got - REFERENCES["micro/batch"]).max() > 100 * PARITY
