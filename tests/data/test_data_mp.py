"""MP data: the original PNGs, Neural A*'s npz files, and the mp / bf / tmp
builders, on the real files in ../shared/data and on files written here."""

import numpy as np
import pytest
from data_reference import assert_tasks_valid
from PIL import Image

from vikpath.core.errors import InputError
from vikpath.data.augment import apply, augmentations
from vikpath.data.builders import PrepareOptions, prepare
from vikpath.data.mp_original import MP_TYPES, mp_png_paths, otsu_threshold, read_mp_originals, resize_like_neural_astar
from vikpath.data.neural_astar import read_neural_astar
from vikpath.data.transpath import read_transpath_xml, tile_2x2
from vikpath.io.store import read_attributes, read_maps, read_tasks

FAST = dict(progress=False)


def test_otsu_matches_scikit_image():
    filters = pytest.importorskip("skimage.filters", reason="scikit-image is the reference for Otsu")
    rng = np.random.default_rng(1)
    for _ in range(20):
        values = np.concatenate([rng.normal(0.2, 0.05, 300), rng.normal(0.7, 0.1, rng.integers(50, 500))])
        assert otsu_threshold(values) == pytest.approx(float(filters.threshold_otsu(values)), abs=1e-12)


def test_resizing_reproduces_neural_astar_32x32_maps(shared_data):
    """Neural A*'s arr_0 / arr_4 are the PNGs of the same split, in id order,
    resized with this recipe: check the first maps of every type."""
    for kind in MP_TYPES:
        for split, count in (("train", 3), ("test", 2)):
            ours = read_mp_originals(mp_png_paths(shared_data / "mpd_original", kind, split)[:count], 32)
            theirs = read_neural_astar(shared_data / "mpd" / f"{kind}_032_moore_c8.npz", split).maps[:count]
            assert np.array_equal(ours, theirs), (kind, split)


def test_neural_astar_file_convention(shared_data):
    split = read_neural_astar(shared_data / "mpd" / "forest_032_moore_c8.npz", "val")
    assert split.maps.shape == (100, 32, 32) and split.maps.dtype == np.uint8
    raw = np.load(shared_data / "mpd" / "forest_032_moore_c8.npz")["arr_4"]
    assert np.array_equal(split.maps, 1 - raw)  # there 1 = free, here 1 = obstacle
    x, y = split.goals[0]
    assert split.maps[0, y, x] == 0 and raw[0, y, x] == 1


def test_transpath_example_is_four_mp_train_tiles(shared_data):
    npz = {kind: read_neural_astar(shared_data / "mpd" / f"{kind}_032_moore_c8.npz", "train").maps
           for kind in ("forest", "bugtrap_forest", "single_bugtrap", "gaps_and_forest")}
    tiles = [npz["forest"][770], npz["bugtrap_forest"][436], npz["single_bugtrap"][231],
             npz["gaps_and_forest"][650]]
    example = read_transpath_xml(shared_data / "transpath_examples" / "heatmap_6_f.xml")
    assert np.array_equal(tile_2x2(np.stack(tiles)), example.occupancy)


def write_mp_folder(root, ids_per_split=(4, 2, 2), kinds=MP_TYPES):
    """A tiny MP originals tree with 201x201 PNGs (255 = free)."""
    rng = np.random.default_rng(0)
    next_id = 0
    for kind in kinds:
        for folder, count in zip(("train", "validation", "test"), ids_per_split):
            (root / kind / folder).mkdir(parents=True)
            for _ in range(count):
                pixels = np.full((201, 201), 255, dtype=np.uint8)
                y, x = rng.integers(20, 150, size=2)
                pixels[y:y + 40, x:x + 30] = 0
                Image.fromarray(pixels).save(root / kind / folder / f"{next_id}.png")
                next_id += 1
    return root


def test_mp_builder_on_written_pngs(tmp_path):
    source = write_mp_folder(tmp_path / "mpd_original")
    out = tmp_path / "mp.h5"
    summary = prepare("mp", source, out, PrepareOptions(originals=32, maps=32 * 36), **FAST)
    assert summary == {"train": {"maps": 26 * 36, "tasks": 26 * 36}, "val": {"maps": 3 * 36, "tasks": 3 * 36},
                       "test": {"maps": 3 * 36, "tasks": 3 * 36}}
    maps = read_maps(out, "train")
    assert maps.shape == (26 * 36, 64, 64) and maps.dtype == np.uint8
    assert 0 < maps.mean() < 0.2  # obstacles are the dark box: 1 = obstacle
    assert_tasks_valid(maps, read_tasks(out, "train")[::37])  # a plain BFS per task is slow
    attrs = read_attributes(out)
    assert attrs["dataset"] == "mp" and attrs["seed"] == 39 and not attrs["synthetic"]
    assert "vikpath_version" in attrs and "command" in attrs


def test_mp_copies_stay_with_their_original_and_split(tmp_path):
    import h5py

    source = write_mp_folder(tmp_path / "src")
    out = tmp_path / "mp.h5"
    prepare("mp", source, out, PrepareOptions(originals=16), **FAST)
    chosen = augmentations(36, mirrors=False)
    with h5py.File(out) as handle:
        origins = {split: set(handle[split]["origin"][...].tolist()) for split in handle}
        assert not (origins["train"] & origins["val"] or origins["train"] & origins["test"]
                    or origins["val"] & origins["test"])
        folder_of = {"train": "train", "val": "validation", "test": "test"}
        for split in handle:  # every map is an augmented copy of a PNG of its own split
            maps, origin = handle[split]["maps"][...], handle[split]["origin"][...]
            for index in (0, len(maps) - 1):
                kind = MP_TYPES[origin[index] // 100000]
                png = source / kind / folder_of[split] / f"{origin[index] % 100000}.png"
                assert png.is_file()
                assert np.array_equal(maps[index], apply(resize_like_neural_astar(png, 64), chosen[index % 36]))


def test_same_seed_same_file_and_interrupted_run_leaves_nothing(tmp_path, monkeypatch):
    source = write_mp_folder(tmp_path / "src", (2, 1, 1), kinds=("bugtrap_forest",))
    options = PrepareOptions(originals=4, maps=4 * 8, split_fractions=(0.5, 0.25, 0.25))
    first, second = tmp_path / "a.h5", tmp_path / "b.h5"
    prepare("bf", source, first, options, **FAST)

    import vikpath.io.store as store

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(store, "_write", interrupted)
    with pytest.raises(KeyboardInterrupt):
        prepare("bf", source, second, options, **FAST)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.h5", "src"]
    monkeypatch.undo()
    prepare("bf", source, second, options, **FAST)
    assert first.read_bytes() == second.read_bytes()
    third = tmp_path / "c.h5"
    prepare("bf", source, third, PrepareOptions(originals=4, maps=32, seed=40,
                                                            split_fractions=(0.5, 0.25, 0.25)), **FAST)
    assert not np.array_equal(read_tasks(first, "train"), read_tasks(third, "train"))
    mirrors = read_maps(first, "train")[:8]
    assert len({m.tobytes() for m in mirrors}) == 8  # 4 rotations x 2 mirrors, all different


def test_tmp_builder_tiles_come_from_one_split(tmp_path, shared_data):
    import h5py

    out = tmp_path / "tmp.h5"
    prepare("tmp", shared_data / "mpd", out, PrepareOptions(originals=40, maps=40 * 2), **FAST)
    pools = {split: np.concatenate([read_neural_astar(shared_data / "mpd" / f"{kind}_032_moore_c8.npz",
                                                      split).maps for kind in MP_TYPES])
             for split in ("train", "val", "test")}
    with h5py.File(out) as handle:
        for split in handle:
            maps, tiles = handle[split]["maps"][...], handle[split]["tiles"][...]
            assert maps.shape[1:] == (64, 64) and tiles.shape == (len(maps), 4)
            sizes = {kind: 800 if split == "train" else 100 for kind in MP_TYPES}
            offsets = np.cumsum([0] + list(sizes.values()))[:-1]
            index = offsets[tiles[0] // 100000] + tiles[0] % 100000  # position in the split pool
            assert np.array_equal(maps[0], tile_2x2(pools[split][index]))
        assert handle["train/maps"].shape[0] == 32 * 2


def test_source_found_without_from_or_a_clear_error(tmp_path, monkeypatch, shared_data):
    from vikpath.data.locate import locate_source

    monkeypatch.setenv("VIKPATH_SHARED_DATA", str(shared_data))
    monkeypatch.chdir(tmp_path)
    assert locate_source("tmp", None, "") == shared_data / "mpd"
    assert locate_source("bf", None, "") == shared_data / "mpd_original"
    monkeypatch.setenv("VIKPATH_SHARED_DATA", str(tmp_path / "nothing"))
    with pytest.raises(InputError, match="prepare mp needs --from DIR .* prepare synthetic"):
        prepare("mp", None, tmp_path / "x.h5", PrepareOptions(), **FAST)


def test_bad_mp_sources(tmp_path):
    with pytest.raises(InputError, match="is not the MP originals folder .* nor Neural A"):
        prepare("mp", tmp_path, tmp_path / "x.h5", PrepareOptions(), **FAST)
    source = write_mp_folder(tmp_path / "src", (1, 1, 1), kinds=("forest",))
    (source / "forest" / "train" / "0.png").write_bytes(b"\x89PNG broken")
    with pytest.raises(InputError, match=r"cannot read .*forest/train/0.png as an image"):
        prepare("mp", source, tmp_path / "x.h5", PrepareOptions(originals=1, kinds=("forest",)), **FAST)
    Image.new("L", (20, 30), 255).save(source / "forest" / "train" / "0.png")
    with pytest.raises(InputError, match=r"forest/train/0.png: 20x30 pixels; an MP map is square"):
        prepare("mp", source, tmp_path / "x.h5", PrepareOptions(originals=1, kinds=("forest",)), **FAST)
    with pytest.raises(InputError, match="needs 5 train PNGs, found 1"):
        prepare("mp", source, tmp_path / "x.h5", PrepareOptions(originals=7, kinds=("forest",)), **FAST)
    with pytest.raises(InputError, match="not a multiple"):
        prepare("mp", source, tmp_path / "x.h5", PrepareOptions(originals=3, maps=10, kinds=("forest",)), **FAST)
    assert not (tmp_path / "x.h5").exists()


def test_bad_neural_astar_files(tmp_path):
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"PK not really")
    with pytest.raises(InputError, match="broken.npz"):
        read_neural_astar(broken, "train")
    np.savez(tmp_path / "other.npz", something=np.zeros(3))
    with pytest.raises(InputError, match="no arr_0"):
        read_neural_astar(tmp_path / "other.npz", "train")
    np.savez(tmp_path / "shape.npz", arr_0=np.ones((2, 4)), arr_1=np.zeros((2, 4)))
    with pytest.raises(InputError, match=r"\(N, H, W\)"):
        read_neural_astar(tmp_path / "shape.npz", "train")
    goals = np.zeros((1, 1, 4, 4))
    np.savez(tmp_path / "goals.npz", arr_0=np.ones((1, 4, 4)), arr_1=goals)
    with pytest.raises(InputError, match="not one goal per map"):
        read_neural_astar(tmp_path / "goals.npz", "train")


@pytest.mark.parametrize("name", ["mp", "bf"])
def test_builders_on_the_real_originals(tmp_path, shared_data, name):
    out = tmp_path / f"{name}.h5"
    copies = 36 if name == "mp" else 64
    summary = prepare(name, shared_data / "mpd_original", out, PrepareOptions(originals=10), **FAST)
    assert sum(info["maps"] for info in summary.values()) == 10 * copies
    for split in summary:
        maps = read_maps(out, split)
        assert maps.shape[1:] == (64, 64) and set(np.unique(maps).tolist()) == {0, 1}
        assert 0.02 < maps.mean() < 0.5  # obstacles are the minority in every MP type
        assert_tasks_valid(maps, read_tasks(out, split)[::copies])


def test_mp_at_32_from_the_npz_files_equals_the_pngs(tmp_path, shared_data):
    options = PrepareOptions(originals=16, size=32, maps=16 * 4, kinds=("forest", "mazes"))
    from_npz, from_png = tmp_path / "npz.h5", tmp_path / "png.h5"
    prepare("mp", shared_data / "mpd", from_npz, options, **FAST)
    prepare("mp", shared_data / "mpd_original", from_png, options, **FAST)
    for split in ("train", "val", "test"):
        assert np.array_equal(read_maps(from_npz, split), read_maps(from_png, split))
        assert np.array_equal(read_tasks(from_npz, split), read_tasks(from_png, split))
    with pytest.raises(InputError, match="use --size 32"):
        prepare("mp", shared_data / "mpd", tmp_path / "x.h5", PrepareOptions(originals=8), **FAST)
