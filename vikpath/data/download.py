"""``vikpath prepare NAME --download``: fetch a public source, check it, and
hand its folder to the builder.

Every file is checked against a SHA-256 we computed from the copies in
``../shared/data`` (the same blobs, at the commits below). Where we have no
copy, there is no checksum to pin: the digest is printed instead so it can
be pinned later. The commits are known to us only by their short hashes;
GitHub resolves those in archive and raw URLs.

Without a network the download fails at once with one line that says to
fetch the data elsewhere and pass it with ``--from DIR``.
"""

from __future__ import annotations

import hashlib
import sys
import tempfile
import urllib.error
import urllib.request
import zipfile
from pathlib import Path
from typing import NamedTuple

from ..core.errors import InputError
from ..io.store import file_sha256
from .mp_original import MP_TYPES

TIMEOUT_S = 20


class Remote(NamedTuple):
    url: str
    name: str                 # file name in the destination folder
    sha256: str | None        # None: no checksum known (see the module doc)
    unzip: bool = False


_MP_ORIGINALS_COMMIT = "ba1f0871"       # mohakbhardwaj/motion_planning_datasets
_PLANNING_DATASETS_COMMIT = "a982a041"  # omron-sinicx/planning-datasets
_TRANSPATH_COMMIT = "7e471c89"          # AIRI-Institute/TransPath

# SHA-256 over the sorted lines "<relative path> <sha256 of the PNG>\n" of
# the 8,000 PNGs <type>/<split folder>/<id>.png: checks the content, not the
# zip's metadata (and ignores any other files in the archive).
MP_ORIGINALS_CONTENT_SHA256 = "c547ef203bb68b076da54eb322d97aef774aa3fe9ec73b6381aafb99ee264a7d"

_NEURAL_ASTAR_SHA256 = {
    "alternating_gaps": "3f105d69d68a35738084e658911c877ae09d6ce55c2ea63fa070517cd47ae35e",
    "bugtrap_forest": "0791b86d787c4f23167b7590b58cecffc51605af08210fafaa5067d2e88318f1",
    "forest": "6ec48417fe4d4845e4b73df4c1be0fb2c9cfaedbb456e2c54ae6f49c404361fc",
    "gaps_and_forest": "5e70877db317fd8c1d697015d8886cf11793664e43c61fb20477d5b41bfa2775",
    "mazes": "8153402e23dc20098d4f4135de34b5c88316b36e56f5d0c8d59410307499b426",
    "multiple_bugtraps": "a68a2e2dc65a639b12bb1458ca256972d89859990c65b60d6fd733278e01f32c",
    "shifting_gaps": "957512936811284f63d2bd9f2d5d533e517b87af9a4f30d8cf307b98af7302e1",
    "single_bugtrap": "addc67d04432b60f360c275fea43f1b80b77bdb6f5590dbacaf4af532ea020a3",
}

_TRANSPATH_XML_SHA256 = {
    "heatmap_6_f.xml": "f3bb0ef4fe4b5409ef0e1835937616ab5524198ec3bb5f7e159d99ad0e3753a0",
    "heatmap_6_h.xml": "68c45e42b581d447b42648f70fe058e719fd2a0b5270e26c18d4c693e41d36d6",
    "heatmap_6_k.xml": "13e5b2130539dba946feab6da440ff383642c13ff64cb4d8f91104a5302bb9e9",
    "heatmap_7_f.xml": "9f9326385e2233d26b358d030800d9a63c43c3419a9ddd9058f54a39a8885420",
    "heatmap_7_h.xml": "bebb62727288617989d1ac262cccc60ea085cc81d5a1552d905716b0030c35f6",
    "heatmap_7_k.xml": "75090da0f210a6d15d74b74b5e68eb4b1852c1bab44bad94748168c340be52d0",
    "heatmap_8_f.xml": "5fcb845fc18511cecf06d2cd24af7f1222500c40da90fb4d62e9364586f1d0c1",
    "heatmap_8_h.xml": "6225bb0ae121d1fcf619f6c928ee82891d7e128162034ce46245556fb0ed2f7c",
    "heatmap_8_k.xml": "e72cf64e9f49ada9191fa5de6cc005ae926b84c4ed9112cdd52f2fa289837e9e",
}

_MP_ARCHIVE = Remote(f"https://github.com/mohakbhardwaj/motion_planning_datasets/archive/"
                     f"{_MP_ORIGINALS_COMMIT}.zip", "motion_planning_datasets.zip", None, unzip=True)

SOURCES: dict[str, list[Remote]] = {
    "mp": [_MP_ARCHIVE],
    "bf": [_MP_ARCHIVE],
    "tmp": [Remote(f"https://github.com/omron-sinicx/planning-datasets/raw/{_PLANNING_DATASETS_COMMIT}/"
                   f"data/mpd/{kind}_032_moore_c8.npz", f"{kind}_032_moore_c8.npz", digest)
            for kind, digest in _NEURAL_ASTAR_SHA256.items()],
    # MovingAI's archives: no copy here, so no checksum to pin (the digest is printed)
    "city": [Remote("https://movingai.com/benchmarks/street/street-map.zip", "street-map.zip", None, unzip=True)],
    "game": [Remote("https://movingai.com/benchmarks/dao/dao-map.zip", "dao-map.zip", None, unzip=True)],
    "transpath": [Remote(f"https://raw.githubusercontent.com/AIRI-Institute/TransPath/{_TRANSPATH_COMMIT}/"
                         f"maps/{name}", name, digest) for name, digest in _TRANSPATH_XML_SHA256.items()],
}

_NO_SOURCE = {
    "synthetic": "synthetic maps are generated, there is nothing to download",
    "files": "'files' reads your own files; pass them with --from",
}

_open_url = urllib.request.urlopen  # tests replace this to simulate no network


def download_source(name: str, destination: Path | None = None, *, progress: bool = True) -> Path:
    """Fetch the public source of data set ``name`` into ``destination``
    (default ``datasets/sources/NAME``) and return the folder to build from."""
    if name in _NO_SOURCE:
        raise InputError(f"--download: {_NO_SOURCE[name]}")
    if name not in SOURCES:
        raise InputError(f"--download: no public source known for {name!r}")
    destination = Path(destination) if destination is not None else Path("datasets") / "sources" / name
    for remote in SOURCES[name]:
        target = destination / remote.name
        if not target.is_file() or (remote.sha256 and file_sha256(target) != remote.sha256):
            _fetch(remote, target, progress)
        if remote.unzip:
            _unzip(target, destination)
    if name in ("mp", "bf"):
        root = _find_mp_root(destination)
        found = mp_content_sha256(root)
        if found != MP_ORIGINALS_CONTENT_SHA256:
            raise InputError(f"{root}: the MP PNGs do not match the expected content "
                             f"(sha256 {found}, expected {MP_ORIGINALS_CONTENT_SHA256})")
        return root
    return destination


def _fetch(remote: Remote, target: Path, progress: bool) -> None:
    try:
        response = _open_url(remote.url, timeout=TIMEOUT_S)
    except (urllib.error.URLError, OSError, ValueError) as error:
        reason = getattr(error, "reason", error)
        raise InputError(f"cannot download {remote.url} ({reason}); no network here? Fetch it on a "
                         f"machine with internet and pass the data with --from DIR") from None
    target.parent.mkdir(parents=True, exist_ok=True)  # only once the network answers
    digest = hashlib.sha256()
    with response, tempfile.NamedTemporaryFile(dir=target.parent, prefix=f".{target.name}.",
                                               delete=False) as partial:
        try:
            total = int(response.headers.get("Content-Length") or 0) if hasattr(response, "headers") else 0
            with _bytes_progress(remote.name, total, progress) as advance:
                while chunk := response.read(1 << 20):
                    partial.write(chunk)
                    digest.update(chunk)
                    advance(len(chunk))
        except BaseException:
            Path(partial.name).unlink(missing_ok=True)
            raise
    found = digest.hexdigest()
    if remote.sha256 and found != remote.sha256:
        Path(partial.name).unlink(missing_ok=True)
        raise InputError(f"{remote.url}: checksum mismatch (sha256 {found}, expected {remote.sha256})")
    if not remote.sha256:
        print(f"downloaded {remote.url}: sha256 {found} (no checksum pinned for it)", file=sys.stderr)
    Path(partial.name).replace(target)


class _bytes_progress:
    def __init__(self, name: str, total: int, enabled: bool):
        self._name, self._total, self._enabled, self._bars = name, total, enabled, None

    def __enter__(self):
        if not self._enabled:
            return lambda n: None
        from rich.console import Console
        from rich.progress import DownloadColumn, Progress

        self._bars = Progress(*Progress.get_default_columns(), DownloadColumn(), console=Console(stderr=True))
        self._bars.start()
        task = self._bars.add_task(f"downloading {self._name}", total=self._total or None)
        return lambda n: self._bars.advance(task, n)

    def __exit__(self, *exc):
        if self._bars is not None:
            self._bars.stop()


def _unzip(archive: Path, destination: Path) -> None:
    marker = destination / f".{archive.name}.unpacked"
    if marker.is_file():
        return
    try:
        with zipfile.ZipFile(archive) as opened:
            opened.extractall(destination)
    except zipfile.BadZipFile as error:
        raise InputError(f"{archive}: not a zip archive ({error}); delete it and download again") from None
    marker.touch()


def _find_mp_root(folder: Path) -> Path:
    for candidate in [folder, *sorted(p for p in folder.rglob("*") if p.is_dir())]:
        if all((candidate / kind / "train").is_dir() for kind in MP_TYPES):
            return candidate
    raise InputError(f"{folder}: the download holds no MP originals (<type>/train/<id>.png)")


def mp_content_sha256(root: Path) -> str:
    """The content digest of an MP originals folder (see the constant above)."""
    from .mp_original import SPLIT_FOLDERS

    paths = sorted(path for kind in MP_TYPES for folder in SPLIT_FOLDERS.values()
                   for path in (Path(root) / kind / folder).glob("*.png"))
    lines = [f"{path.relative_to(root).as_posix()} {file_sha256(path)}\n" for path in paths]
    return hashlib.sha256("".join(lines).encode()).hexdigest()


