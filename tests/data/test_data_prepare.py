"""`vikpath prepare` and `vikpath inspect` end to end: the synthetic default,
plain-file sources, one-line errors with exit 2, and --download without a
network."""

import json
import urllib.error

import numpy as np
import pytest
from data_reference import assert_tasks_valid
from PIL import Image
from typer.testing import CliRunner

from vikpath.cli.app import app
from vikpath.io.store import read_attributes, read_maps, read_tasks

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(arg) for arg in args])


def assert_one_line_error(result, *fragments):
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vikpath: error:"), result.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def test_synthetic_prepare_and_inspect(tmp_path):
    out = tmp_path / "syn.h5"
    result = invoke("prepare", "synthetic", "--out", out, "--originals", 20, "--maps", 40,
                    "--size", 32, "--tasks-per-map", 2, "--quiet")
    assert result.exit_code == 0, result.output
    assert "train 32 maps / 64 tasks" in result.stdout
    attrs = read_attributes(out)
    assert attrs["synthetic"] and attrs["source"].startswith("synthetic")
    assert attrs["seed"] == 39 and attrs["command"] and attrs["vikpath_version"]
    assert json.loads(attrs["settings"])["tasks_per_map"] == 2
    maps = read_maps(out, "train")
    assert maps.shape == (32, 32, 32)
    assert_tasks_valid(maps, read_tasks(out, "train")[::3])
    shown = invoke("inspect", out, "--render", tmp_path / "pictures", "--count", 2)
    assert shown.exit_code == 0, shown.output
    assert "train: 32 maps 32x32, obstacle density mean" in shown.stdout
    assert "tasks: 64, start-goal octile distance" in shown.stdout
    pictures = sorted((tmp_path / "pictures").iterdir())
    assert [p.name for p in pictures] == ["syn_test_0.png", "syn_test_1.png"]
    with Image.open(pictures[0]) as image:
        assert image.size == (512, 512)
    as_json = json.loads(invoke("inspect", out, "--json").stdout)
    assert as_json["splits"]["val"]["maps"] == 4


def test_files_from_png_folder_and_npy_stack(tmp_path):
    folder = tmp_path / "pngs"
    folder.mkdir()
    rng = np.random.default_rng(2)
    stack = (rng.random((10, 16, 16)) < 0.15).astype(np.uint8)
    for index, grid in enumerate(stack):
        Image.fromarray(np.where(grid == 1, 0, 255).astype(np.uint8)).save(folder / f"{index:02d}.png")
    out = tmp_path / "files.h5"
    assert invoke("prepare", "files", "--from", folder, "--out", out, "--quiet").exit_code == 0
    got = np.concatenate([read_maps(out, split) for split in ("train", "val", "test")])
    assert sorted(m.tobytes() for m in got) == sorted(m.tobytes() for m in stack)  # dark = obstacle
    np.save(tmp_path / "stack.npy", stack)
    out2 = tmp_path / "stack.h5"
    assert invoke("prepare", "files", "--from", tmp_path / "stack.npy", "--out", out2, "--quiet",
                  "--splits", "0,0,1").exit_code == 0
    assert np.array_equal(np.sort(read_maps(out2, "test").reshape(10, -1), axis=0),
                          np.sort(stack.reshape(10, -1), axis=0))


def test_bad_input_is_one_line_and_exit_2(tmp_path, monkeypatch):
    monkeypatch.setenv("VIKPATH_SHARED_DATA", str(tmp_path / "nothing"))  # no source to find
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "x.h5"
    assert_one_line_error(invoke("prepare", "lava", "--out", out), "unknown data set 'lava'")
    assert_one_line_error(invoke("prepare", "mp", "--out", out), "--from")
    assert_one_line_error(invoke("prepare", "synthetic", "--out", out, "--splits", "0.5,0.5"),
                          "--splits", "3 comma-separated")
    assert_one_line_error(invoke("prepare", "synthetic", "--out", out, "--splits", "0.5,0.6,0.1"),
                          "adding up to 1")
    assert_one_line_error(invoke("prepare", "synthetic", "--out", out, "--kinds", "forest,lava"),
                          "unknown synthetic kind 'lava'")
    np.save(tmp_path / "bad.npy", np.full((2, 4, 4), 7))
    assert_one_line_error(invoke("prepare", "files", "--from", tmp_path / "bad.npy", "--out", out),
                          "bad.npy", "values other than 0 and 1")
    (tmp_path / "broken.npy").write_bytes(b"\x93NUMPY broken")
    assert_one_line_error(invoke("prepare", "files", "--from", tmp_path / "broken.npy", "--out", out),
                          "broken.npy")
    assert_one_line_error(invoke("inspect", tmp_path / "bad.npy"), "bad.npy")
    assert not out.exists() and not list(tmp_path.glob(".x.h5*"))


def test_download_without_network_fails_at_once_naming_from(tmp_path, monkeypatch):
    import vikpath.data.download as download

    calls = []

    def unreachable(url, timeout):
        calls.append(url)
        raise urllib.error.URLError("[Errno -2] Name or service not known")

    monkeypatch.setattr(download, "_open_url", unreachable)
    result = invoke("prepare", "tmp", "--download", "--from", tmp_path / "src", "--out", tmp_path / "t.h5")
    assert_one_line_error(result, "cannot download https://", "--from DIR")
    assert len(calls) == 1 and not (tmp_path / "src").exists() and not (tmp_path / "t.h5").exists()
    assert_one_line_error(invoke("prepare", "synthetic", "--download"), "nothing to download")


def test_download_checks_the_checksum(tmp_path, monkeypatch):
    import io

    import vikpath.data.download as download

    monkeypatch.setattr(download, "_open_url", lambda url, timeout: io.BytesIO(b"not the file"))
    with pytest.raises(download.InputError, match="checksum mismatch"):
        download.download_source("transpath", tmp_path, progress=False)
    assert list(tmp_path.iterdir()) == []  # the bad download is not kept


def test_inspect_a_p_store_and_a_broken_image(tmp_path):
    from vikpath.io.store import write_prob_store

    path = tmp_path / "p.h5"
    write_prob_store(path, {"test": np.full((3, 4, 4), 0.5)})
    shown = invoke("inspect", path)
    assert shown.exit_code == 0 and "test: 3 P fields 4x4, P mean 0.500" in shown.stdout
    folder = tmp_path / "pngs"
    folder.mkdir()
    (folder / "a.png").write_bytes(b"\x89PNG\r\n broken")
    assert_one_line_error(invoke("prepare", "files", "--from", folder, "--out", tmp_path / "o.h5"),
                          "a.png")


def test_mp_download_unpacks_and_checks_the_content(tmp_path, monkeypatch, shared_data):
    import io
    import zipfile

    import vikpath.data.download as download
    from vikpath.data.mp_original import MP_TYPES

    # the pinned digest is that of the real originals
    assert download.mp_content_sha256(shared_data / "mpd_original") == download.MP_ORIGINALS_CONTENT_SHA256
    archive = io.BytesIO()
    with zipfile.ZipFile(archive, "w") as packed:  # the right layout, the wrong PNGs
        for kind in MP_TYPES:
            packed.writestr(f"motion_planning_datasets-x/{kind}/train/0.png", b"png")
    monkeypatch.setattr(download, "_open_url", lambda url, timeout: io.BytesIO(archive.getvalue()))
    with pytest.raises(download.InputError, match="do not match the expected content"):
        download.download_source("mp", tmp_path, progress=False)
    assert (tmp_path / "motion_planning_datasets-x" / "forest" / "train" / "0.png").is_file()
