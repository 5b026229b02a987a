"""Shared test fixtures.

Real public data lives outside the repository, in ``../shared/data`` beside
the checkout (or where ``VIKPATH_SHARED_DATA`` points); tests that need it
skip with a reason when it is absent.
"""

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("VIKPATH_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The folder of real public data, or skip the test."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"public data not found at {SHARED_DATA} (set VIKPATH_SHARED_DATA)")
    return SHARED_DATA


#: A tiny untrained model file made by tests/fixtures/make_torch_references.py,
#: the same network :func:`model_file` builds when torch is installed.
MICRO_MODEL = REPO / "tests" / "fixtures" / "micro.pt"


def micro_config():
    from vikpath.model.presets import ModelConfig

    return ModelConfig(image_size=16, patch_size=4, dim=16, depth=2, heads=2, head_hidden=32,
                       head_out=16, conv_channels=(8, 4, 3), student_dim=32)


def save_micro_model(path) -> None:
    """The tiny untrained Vision Kansformer (seed 0) as a vikpath model file (needs torch)."""
    import torch

    from vikpath.model.checkpoint import save_checkpoint
    from vikpath.model.network import ProbabilityMapNetwork

    config = micro_config()
    torch.manual_seed(0)
    network = ProbabilityMapNetwork(config)
    save_checkpoint(path, {"model_config": config.to_dict(), "model_state": network.state_dict(),
                           "preset": "micro", "epoch": 3, "seed": 39,
                           "losses_active": {"reconstruction": True}})


@pytest.fixture
def model_file(tmp_path):
    """A tiny, untrained Vision Kansformer saved as a vikpath model file: made
    here with torch, or without it the stored copy of the same network."""
    import shutil

    from vikpath.model.inference import torch_installed

    path = tmp_path / "micro.pt"
    if torch_installed():
        save_micro_model(path)
    else:
        shutil.copyfile(MICRO_MODEL, path)
    return path


def write_ros_map(folder: Path, image, *, resolution: float, origin=(0.0, 0.0)) -> Path:
    """A ROS map (``room.yaml`` + ``room.pgm``) of ``image`` (uint8 grey:
    254 free, 0 occupied, 205 unknown) in ``folder``; its YAML's path."""
    from PIL import Image

    Image.fromarray(image).save(folder / "room.pgm")
    (folder / "room.yaml").write_text(f"image: room.pgm\nresolution: {resolution}\n"
                                      f"origin: [{origin[0]}, {origin[1]}, 0.0]\n"
                                      "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return folder / "room.yaml"
