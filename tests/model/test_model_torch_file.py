"""The torch-free reader of torch.save files, checked against torch.load itself."""

import collections
import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="needs torch (the train extra; .ci/run installs the CPU build)")
from hypothesis import given, settings
from hypothesis import strategies as st

from vikpath.core.errors import InputError
from vikpath.model.torch_file import read_torch_file

REPO = Path(__file__).resolve().parents[2]
BUNDLED = sorted((REPO / "vikpath" / "bundled").glob("*.pt"))

DTYPES = [torch.float32, torch.float64, torch.float16, torch.int64, torch.int32, torch.int16,
          torch.int8, torch.uint8, torch.bool]


def assert_same(ours, theirs, where="top"):
    """``ours`` (read_torch_file) holds what ``theirs`` (torch.load) does, tensors as
    owned C-contiguous arrays equal bit for bit; containers of the same types."""
    if isinstance(theirs, torch.Tensor):
        expected = theirs.detach().numpy()
        assert isinstance(ours, np.ndarray), f"{where}: {type(ours).__name__}, not an array"
        assert ours.dtype == expected.dtype, f"{where}: dtype {ours.dtype} != {expected.dtype}"
        assert ours.shape == expected.shape, f"{where}: shape {ours.shape} != {expected.shape}"
        assert ours.tobytes() == expected.tobytes(), f"{where}: values differ"  # exact, NaNs too
        assert ours.flags.c_contiguous and ours.flags.owndata and ours.flags.writeable, where
    elif isinstance(theirs, torch.Size):
        assert type(ours) is tuple and ours == tuple(theirs), where
    elif isinstance(theirs, dict):
        assert type(ours) is type(theirs), f"{where}: {type(ours).__name__} != {type(theirs).__name__}"
        assert list(ours) == list(theirs), f"{where}: keys differ"
        for key in theirs:
            assert_same(ours[key], theirs[key], f"{where}[{key!r}]")
    elif isinstance(theirs, (list, tuple)):
        assert type(ours) is type(theirs) and len(ours) == len(theirs), where
        for index, (a, b) in enumerate(zip(ours, theirs)):
            assert_same(a, b, f"{where}[{index}]")
    else:
        assert type(ours) is type(theirs), f"{where}: {type(ours).__name__} != {type(theirs).__name__}"
        if isinstance(theirs, float) and math.isnan(theirs):
            assert math.isnan(ours), where
        else:
            assert ours == theirs, where


def count_tensors(content):
    if isinstance(content, torch.Tensor):
        return 1
    if isinstance(content, dict):
        content = list(content.values())
    return sum(map(count_tensors, content)) if isinstance(content, (list, tuple)) else 0


def round_trip(path, content, weights_only=True, **save_options):
    torch.save(content, path, **save_options)
    ours = read_torch_file(path)
    assert_same(ours, torch.load(path, map_location="cpu", weights_only=weights_only))
    return ours


# --- agreement with torch.load ------------------------------------------------------------------

@pytest.mark.parametrize("path", BUNDLED, ids=[p.name for p in BUNDLED])
def test_every_bundled_file_reads_as_torch_loads_it(path):
    content = read_torch_file(path)
    assert_same(content, torch.load(path, map_location="cpu", weights_only=True))
    assert isinstance(content, dict) and content["format"].startswith("vikpath")


def test_tensors_of_every_supported_dtype_and_layout(tmp_path):
    base = torch.arange(24, dtype=torch.float32).reshape(4, 6)
    shared = torch.arange(10, dtype=torch.int64)
    content = {
        **{f"t_{dtype}".replace("torch.", ""): (torch.randn(3, 5) * 100).to(dtype) for dtype in DTYPES},
        "bool_mix": torch.tensor([True, False, True]),
        "scalar_float": torch.tensor(2.5),  # 0-d
        "scalar_int": torch.tensor(-7, dtype=torch.int64),
        "empty": torch.zeros(0),
        "empty_2d": torch.zeros(3, 0, dtype=torch.int32),
        "transposed": base.T,  # non-contiguous: strides (1, 6)
        "every_other_column": base[:, ::2],
        "shared": shared,
        "shared_slice": shared[3:7],  # the same storage, at offset 3
        "shared_strided": shared[1::3],
        "expanded": torch.tensor([1.0, 2.0]).expand(3, 2),  # stride 0
        "special": torch.tensor([float("nan"), float("inf"), -float("inf"), -0.0]),
        "size": torch.Size([2, 3]),
        "nested": {"list": [torch.ones(2), 3, "text", None, [1.5, {"deep": torch.eye(2)}]],
                   "tuple": (torch.zeros(1, dtype=torch.uint8), True, b"bytes\x00\xff"),
                   "set": {1, 2}, "complex": 1 + 2j, "nan": float("nan")},
        "state_dict": torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.ReLU(),
                                          torch.nn.Linear(4, 1)).state_dict(),
        "parameter": torch.nn.Parameter(torch.randn(2, 2)),
        "grad_tensor": torch.randn(3, requires_grad=True),
    }
    assert content["shared_slice"].storage_offset() == 3
    torch.save(content, tmp_path / "all.pt")
    with zipfile.ZipFile(tmp_path / "all.pt") as archive:  # the slices really share a record
        records = [name for name in archive.namelist() if "/data/" in name]
    # one record per storage: the two views of base share one, the three of shared another
    assert len(records) == count_tensors(content) - 1 - 2
    ours = round_trip(tmp_path / "all.pt", content)
    assert isinstance(ours["state_dict"], collections.OrderedDict)
    assert ours["scalar_float"].shape == () and ours["scalar_float"] == 2.5
    np.testing.assert_array_equal(ours["shared_slice"], [3, 4, 5, 6])
    ours["shared_slice"][0] = 99  # owned copies: writing one leaves the other alone
    assert ours["shared"][3] == 3


@pytest.mark.parametrize("options", [{"pickle_protocol": 4}, {"_disable_byteorder_record": True}],
                         ids=["protocol-4", "no-byteorder-record"])
def test_other_save_options(tmp_path, options):
    # torch's own weights-only unpickler does not know protocol 4's FRAME opcode
    # (our file, so the full unpickler is safe to compare against)
    weights_only = "pickle_protocol" not in options
    round_trip(tmp_path / "x.pt", {"a": torch.randn(3, 2).T, "b": [torch.tensor(1), b"x", {7}]},
               weights_only=weights_only, **options)


def test_big_endian_files_are_byte_swapped(tmp_path):
    """A file saved on a big-endian machine: the same archive with byteorder 'big'
    and every storage's elements byte-swapped; torch.load reads it as we do."""
    content = {"f": torch.randn(4, 3), "i": torch.arange(-5, 5, dtype=torch.int64),
               "h": torch.randn(3).half(), "b": torch.tensor([True, False])}
    torch.save(content, tmp_path / "little.pt")
    dtype_of = {}  # record key -> numpy dtype, from the order torch numbers storages
    for key, tensor in zip(map(str, range(len(content))), content.values()):
        dtype_of[key] = tensor.numpy().dtype
    with zipfile.ZipFile(tmp_path / "little.pt") as source, \
            zipfile.ZipFile(tmp_path / "big.pt", "w", zipfile.ZIP_STORED) as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename.endswith("/byteorder"):
                data = b"big"
            elif "/data/" in info.filename and not info.filename.endswith("serialization_id"):
                key = info.filename.rsplit("/", 1)[1]
                data = np.frombuffer(data, dtype=dtype_of[key]).byteswap().tobytes()
            target.writestr(info.filename, data)
    ours = read_torch_file(tmp_path / "big.pt")
    assert_same(ours, torch.load(tmp_path / "big.pt", weights_only=True))
    assert_same(ours, content)
    assert all(array.dtype.isnative for array in ours.values())


@st.composite
def tensors(draw):
    """A tensor of a random dtype and shape, often a non-contiguous view of a bigger one."""
    dtype = draw(st.sampled_from(DTYPES))
    shape = draw(st.lists(st.integers(0, 5), min_size=0, max_size=4))
    seed = draw(st.integers(0, 2**31 - 1))
    generator = torch.Generator().manual_seed(seed)
    tensor = (torch.randn(shape, generator=generator) * 50).to(dtype)
    if tensor.dim() >= 2 and draw(st.booleans()):
        tensor = tensor.permute(*reversed(range(tensor.dim())))
    if tensor.dim() >= 1 and draw(st.booleans()):
        start, step = draw(st.integers(0, 2)), draw(st.integers(1, 3))
        tensor = tensor[start::step]
    return tensor


@settings(max_examples=60, deadline=None)
@given(items=st.lists(tensors(), min_size=1, max_size=4), as_list=st.booleans())
def test_random_tensors_match_torch(tmp_path_factory, items, as_list):
    path = tmp_path_factory.mktemp("random") / "r.pt"
    round_trip(path, items if as_list else {"nested": {str(i): t for i, t in enumerate(items)}})


# --- bad input ----------------------------------------------------------------------------------

class Custom:
    """A class torch.save pickles by reference: not something a model file may hold."""

    def __init__(self):
        self.value = 3


def rewrite_zip(source, target, drop=()):
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for info in old.infolist():
            if not any(info.filename.endswith(suffix) for suffix in drop):
                new.writestr(info.filename, old.read(info))


def error_for(path):
    with pytest.raises(InputError) as caught:
        read_torch_file(path)
    message = str(caught.value)
    assert "\n" not in message and str(path) in message
    return message


def test_a_missing_file(tmp_path):
    assert "no such file" in error_for(tmp_path / "none.pt")


def test_a_text_file(tmp_path):
    (tmp_path / "notes.pt").write_text("not a model\n")
    assert "not a zip archive" in error_for(tmp_path / "notes.pt")


def test_a_truncated_file(tmp_path):
    torch.save({"w": torch.randn(100, 100)}, tmp_path / "whole.pt")
    data = (tmp_path / "whole.pt").read_bytes()
    (tmp_path / "cut.pt").write_bytes(data[: len(data) // 2])
    assert "damaged" in error_for(tmp_path / "cut.pt")


def test_a_corrupted_storage(tmp_path):
    torch.save({"w": torch.zeros(1000)}, tmp_path / "x.pt")
    data = bytearray((tmp_path / "x.pt").read_bytes())
    start = data.index(bytes(64))  # inside the zeros of the storage
    data[start + 10] = 1
    (tmp_path / "x.pt").write_bytes(bytes(data))
    assert "CRC" in error_for(tmp_path / "x.pt")


def test_a_zip_without_data_pkl(tmp_path):
    with zipfile.ZipFile(tmp_path / "other.pt", "w") as archive:
        archive.writestr("archive/readme.txt", "hello")
    assert "no <archive>/data.pkl" in error_for(tmp_path / "other.pt")


def test_a_missing_storage_record(tmp_path):
    torch.save({"w": torch.randn(3)}, tmp_path / "x.pt")
    rewrite_zip(tmp_path / "x.pt", tmp_path / "y.pt", drop=("/data/0",))
    assert "storage record" in error_for(tmp_path / "y.pt") and "missing" in error_for(tmp_path / "y.pt")


def test_a_pickled_custom_class_is_refused(tmp_path):
    torch.save({"w": torch.randn(3), "thing": Custom()}, tmp_path / "x.pt")
    message = error_for(tmp_path / "x.pt")
    assert "pickled Python object" in message and "Custom" in message


def test_a_pickled_function_is_refused_without_running_it(tmp_path, capfd):
    class Exploit:
        def __reduce__(self):
            return (print, ("ran",))

    torch.save([Exploit()], tmp_path / "x.pt")
    assert "builtins.print" in error_for(tmp_path / "x.pt")
    assert "ran" not in capfd.readouterr().out


def hand_made(path, pickled, storage=np.arange(4, dtype="<f4").tobytes()):
    """A torch-style archive around a hand-written data.pkl and one storage ``0``."""
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("a/data.pkl", pickled)
        archive.writestr("a/byteorder", "little")
        archive.writestr("a/data/0", storage)
    return path


def tensor_pickle(size: int) -> bytes:
    """``_rebuild_tensor_v2(<FloatStorage '0' of 4>, 0, (size,), (1,), False, OrderedDict())``."""
    storage = b"(X\x07\x00\x00\x00storagectorch\nFloatStorage\nX\x01\x00\x00\x000X\x03\x00\x00\x00cpuK\x04tQ"
    return (b"\x80\x02ctorch._utils\n_rebuild_tensor_v2\n(" + storage + b"K\x00K" + bytes([size]) + b"\x85K\x01\x85"
            b"\x89ccollections\nOrderedDict\n)RtR.")


def test_a_tensor_reaching_past_its_storage_is_refused(tmp_path):
    np.testing.assert_array_equal(read_torch_file(hand_made(tmp_path / "ok.pt", tensor_pickle(4))), np.arange(4))
    assert "past the end of its storage" in error_for(hand_made(tmp_path / "bad.pt", tensor_pickle(100)))


def test_a_file_cannot_modify_the_readers_functions(tmp_path):
    """BUILD (set attributes) aimed at an admitted global is refused, and a later read is unaffected."""
    evil = b"\x80\x02ctorch._utils\n_rebuild_tensor_v2\n}X\x0c\x00\x00\x00__defaults__(K\x01tsb."
    assert "malformed" in error_for(hand_made(tmp_path / "evil.pt", evil))
    evil_storage = b"\x80\x02ctorch\nFloatStorage\n}X\x05\x00\x00\x00dtypeK\x01sb."
    assert "malformed" in error_for(hand_made(tmp_path / "evil2.pt", evil_storage))
    np.testing.assert_array_equal(read_torch_file(hand_made(tmp_path / "ok.pt", tensor_pickle(4))), np.arange(4))


@pytest.mark.parametrize("content, reason", [
    ({"w": torch.randn(2).bfloat16()}, "bfloat16"),
    ({"device": torch.device("cpu")}, "torch.device"),
    ({"dtype": torch.float32}, "torch.float32"),
])
def test_what_only_torch_can_read_says_so(tmp_path, content, reason):
    torch.save(content, tmp_path / "x.pt")
    message = error_for(tmp_path / "x.pt")
    assert reason in message and "needs torch" in message and "vikpath[train]" in message


def test_the_legacy_format_says_it_needs_torch(tmp_path):
    torch.save({"w": torch.randn(3)}, tmp_path / "old.pt", _use_new_zipfile_serialization=False)
    message = error_for(tmp_path / "old.pt")
    assert "legacy" in message and "needs torch" in message


# --- torch stays unloaded -----------------------------------------------------------------------

def test_reading_does_not_import_torch():
    script = (
        "import sys\n"
        "from vikpath.model.torch_file import read_torch_file\n"
        "from vikpath.baselines.sail import load_weights\n"
        f"content = read_torch_file({str(BUNDLED[0])!r})\n"
        "weights = load_weights()\n"
        "assert weights.w1.shape == (17, 100), weights.w1.shape\n"
        "print('torch' in sys.modules, any(name.startswith('torch.') for name in sys.modules))\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=REPO)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["False", "False"]
