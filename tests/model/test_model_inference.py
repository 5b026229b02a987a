"""Inference: P in [0, 1] with each map's shape, model files, the probmap
command, and the bundled model."""

import json
import subprocess
import sys

import h5py
import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="needs torch (the train extra; .ci/run installs the CPU build)")
from typer.testing import CliRunner

from vikpath.cli.app import app
from vikpath.core.errors import InputError
from vikpath.io.store import write_map_store
from vikpath.model import inference
from vikpath.model.checkpoint import read_checkpoint, save_checkpoint


@pytest.mark.parametrize("shape", [(16, 16), (64, 64), (37, 50), (5, 130), (3, 3)])
def test_p_is_in_unit_range_with_the_maps_shape(model_file, shape):
    model = inference.load_model(model_file)
    maps = (np.random.default_rng(0).random((3,) + shape) < 0.3).astype(np.uint8)
    prob = inference.predict_prob_maps(model, maps, batch_size=2)
    assert prob.shape == maps.shape and prob.dtype == np.float32
    assert prob.min() >= 0.0 and prob.max() <= 1.0
    assert np.isclose(prob.reshape(3, -1).min(1), 0.0).all()           # min-max: 0 at each map's minimum
    single = inference.predict_prob_maps(model, maps[1])
    assert single.shape == shape
    np.testing.assert_allclose(single, prob[1], atol=1e-5)             # batching does not change P


def test_padding_does_not_leak_into_the_map(model_file):
    """A map that is not a multiple of the patch size equals the same map
    padded with free cells and cropped, before normalisation."""
    model = inference.load_torch_network(model_file)
    occupancy = (torch.rand(1, 1, 14, 10) < 0.3).float()
    padded = torch.nn.functional.pad(occupancy, (0, 2, 0, 2))
    with torch.inference_mode():
        _, scores = model.encode_and_score(occupancy)
        _, scores_padded = model.encode_and_score(padded)
    torch.testing.assert_close(scores, scores_padded[:, :14, :10])


def test_positional_embedding_is_interpolated_for_other_sizes(model_file):
    encoder = inference.load_torch_network(model_file).encoder
    assert encoder.positional_embedding(4, 4) is encoder.pos_embed
    table = encoder.positional_embedding(8, 6)
    assert table.shape == (1, 48, 16)


def test_the_model_is_cached_between_calls(model_file):
    assert inference.load_model(model_file) is inference.load_model(model_file)


def test_attributes_give_the_hash_and_settings(model_file):
    import hashlib

    attributes = inference.model_attributes(inference.load_model(model_file))
    assert attributes["model_sha256"] == hashlib.sha256(model_file.read_bytes()).hexdigest()
    assert json.loads(attributes["model_settings"])["patch_size"] == 4
    assert attributes["model_preset"] == "micro" and attributes["model_epochs"] == 3


def test_bad_model_files_are_clear_errors(tmp_path, model_file):
    with pytest.raises(InputError, match="no such model file"):
        inference.load_model(tmp_path / "absent.pt")
    (tmp_path / "junk.pt").write_bytes(b"\x00garbage")
    with pytest.raises(InputError, match="junk.pt cannot be read as a vikpath model file"):
        inference.load_model(tmp_path / "junk.pt")
    torch.save({"weights": torch.zeros(2)}, tmp_path / "other.pt")
    with pytest.raises(InputError, match="other.pt is not a vikpath model file"):
        inference.load_model(tmp_path / "other.pt")
    content = read_checkpoint(model_file)
    content["model_config"]["dim"] = 24
    save_checkpoint(tmp_path / "mismatch.pt", content)
    with pytest.raises(InputError, match="do not fit together"):
        inference.load_model(tmp_path / "mismatch.pt")


def test_bad_maps_are_clear_errors(model_file):
    model = inference.load_model(model_file)
    with pytest.raises(InputError, match="only 0"):
        inference.predict_prob_maps(model, np.full((4, 4), 2, dtype=np.uint8))
    with pytest.raises(InputError, match="dtype float"):
        inference.predict_prob_maps(model, np.zeros((4, 4), dtype=np.float32))
    with pytest.raises(InputError, match="shape"):
        inference.predict_prob_maps(model, np.zeros((2, 2, 2, 2), dtype=np.uint8))
    with pytest.raises(InputError, match="batch size"):
        inference.predict_prob_maps(model, np.zeros((4, 4), dtype=np.uint8), batch_size=0)


def test_the_bundled_model_ships_and_predicts():
    path = inference.bundled_model_path()
    assert path.is_file(), f"bundled model missing at {path}"
    assert sum(f.stat().st_size for f in path.parent.glob("*.pt")) <= 20 * 2 ** 20   # every bundled file
    model = inference.load_model(None)
    saved = read_checkpoint(path)
    assert "optimizer_state" not in saved and saved["preset"] == "general"
    assert (path.parent / "MODEL_CARD.md").is_file()
    # a wall: P is high on and near it and low far from it, and close to R(I)
    from vikpath.costs import costmaps

    occupancy = np.zeros((64, 64), dtype=np.uint8)
    occupancy[:, 30:34] = 1
    prob = inference.predict_prob_maps(model, occupancy)
    assert prob[:, 30:34].mean() > 0.9 and prob[:, 0:5].mean() < 0.1 and prob[:, 58:].mean() < 0.1
    assert ((prob - costmaps.proximity_target(occupancy)) ** 2).mean() < 0.01


def test_probmap_command_on_a_store_and_on_one_map(tmp_path, model_file):
    maps = (np.random.default_rng(0).random((5, 20, 28)) < 0.3).astype(np.uint8)
    write_map_store(tmp_path / "maps.h5", {"train": {"maps": maps[:3]}, "test": {"maps": maps[3:]}})
    runner = CliRunner()
    result = runner.invoke(app, ["probmap", str(tmp_path / "maps.h5"), "--model", str(model_file),
                                 "--out", str(tmp_path / "P.h5"), "--device", "cpu"])
    assert result.exit_code == 0, result.output
    with h5py.File(tmp_path / "P.h5") as handle:
        assert handle.attrs["format"] == "vikpath-probmaps"
        assert handle["train/P"].shape == (3, 20, 28) and handle["test/P"].shape == (2, 20, 28)
        assert handle.attrs["model_sha256"] == inference.model_attributes(inference.load_model(model_file))["model_sha256"]
        P = handle["test/P"][...]
    np.testing.assert_allclose(P, inference.predict_prob_maps(inference.load_model(model_file), maps[3:]), atol=1e-6)
    np.save(tmp_path / "one.npy", maps[0])
    result = runner.invoke(app, ["probmap", str(tmp_path / "one.npy"), "--model", str(model_file),
                                 "--out", str(tmp_path / "one.h5"), "--device", "cpu"])
    assert result.exit_code == 0, result.output
    with h5py.File(tmp_path / "one.h5") as handle:
        assert handle["test/P"].shape == (1, 20, 28)


@pytest.mark.parametrize("args, message", [
    (["probmap", "absent.h5", "--out", "P.h5"], "no such file"),
    (["probmap", "maps.h5", "--out", "P.h5", "--model", "absent.pt"], "no such model file"),
    (["probmap", "maps.h5", "--out", "P.h5", "--split", "val"], "has no split 'val'"),
    (["train", "maps.h5", "--out", "m.pt", "--preset", "huge"], "unknown preset"),
    (["train", "maps.h5", "--out", "m.pt", "--teacher", "imagenet", "--teacher-weights", "nope.pth"],
     "no such weight file"),
])
def test_command_line_mistakes_are_one_line_and_exit_2(tmp_path, monkeypatch, model_file, args, message):
    monkeypatch.chdir(tmp_path)
    write_map_store(tmp_path / "maps.h5", {"train": {"maps": np.zeros((2, 16, 16))}, "test": {"maps": np.zeros((1, 16, 16))}})
    if "--model" not in args and args[0] == "probmap":
        args = args + ["--model", str(model_file)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    assert message in result.output and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1


def test_importing_the_command_line_does_not_import_torch():
    code = "import sys, vikpath.cli; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_a_single_map_runs_on_one_thread_and_the_setting_is_restored(model_file, monkeypatch):
    model = inference.load_model(model_file, engine="torch")
    seen = []
    network_class = type(model.network)
    real_forward = network_class.encode_and_score
    monkeypatch.setattr(network_class, "encode_and_score",
                        lambda self, *a, **k: (seen.append(torch.get_num_threads()), real_forward(self, *a, **k))[1])
    before = torch.get_num_threads()
    inference.predict_prob_maps(model, np.zeros((16, 16), dtype=np.uint8))
    inference.predict_prob_maps(model, np.zeros((3, 16, 16), dtype=np.uint8), threads=2)
    assert seen == [1, 2] and torch.get_num_threads() == before
    with pytest.raises(InputError, match="threads"):
        inference.predict_prob_maps(model, np.zeros((16, 16), dtype=np.uint8), threads=0)
