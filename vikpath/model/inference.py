"""Using a trained model: load it once, predict P for maps of any size.

Two engines run a model file:

- ``numpy`` (``numpy_network``): the CPU default for the ``kansformer`` and
  ``vit`` backbones. It reads the file without torch (``torch_file``), so
  ``vikpath plan``, ``probmap`` and ``eval`` never import torch on the CPU.
- ``torch`` (``network.ProbabilityMapNetwork``): for ``device="cuda"``, for
  the ``mamba`` backbone (which has no numpy form), or when asked for with
  ``engine="torch"``. It needs the ``train`` extra.

Either engine gives the score map A; the min-max normalisation to P (and,
for maps larger than the model's training size, the windows of
``windows``) happen here, the same for both.

``load_model(None)`` is the model bundled in the package. Loaded models are
cached per (file, modification time, device, engine), so a planner that
asks for the model on every call pays the loading cost once.
"""

from __future__ import annotations

import glob
import importlib.util
import json
import os
from contextlib import contextmanager
from importlib import resources
from pathlib import Path

import numpy as np

from ..core.arrays import check_visible
from ..core.errors import InputError
from ..costs.costmaps import DEFAULT_RING_WEIGHTS, DEFAULT_TARGET_REACH, dilated, ring_weights_reaching, target_field
from ..io.store import file_sha256
from .checkpoint import read_checkpoint, read_model_arrays
from .numpy_network import NumpyNetwork, torch_only_reason
from .presets import ModelConfig
from .torch_file import NEEDS_TORCH
from .windows import blended_scores

BUNDLED_MODEL_NAME = "vikpath-general.pt"
ENGINES = ("numpy", "torch")
NEEDS_TRAIN_EXTRA = "install the train extra for it: pip install 'vikpath[train]'"


def torch_installed() -> bool:
    """Whether torch can be imported (without importing it)."""
    try:
        return importlib.util.find_spec("torch") is not None
    except (ImportError, ValueError):   # blocked, or a None placeholder in sys.modules
        return False


def require_torch(what: str) -> None:
    """InputError naming ``what`` when torch is not installed."""
    if not torch_installed():
        raise InputError(f"{what} needs torch, which is not installed; {NEEDS_TRAIN_EXTRA}")


def resolve_device(name: str) -> str:
    """``auto`` -> ``cuda`` when torch is installed and sees a GPU, else
    ``cpu``. torch is imported only where a GPU device node exists, so on a
    machine without one ``auto`` costs nothing."""
    name = str(name)
    if name == "auto":
        if not torch_installed() or not glob.glob("/dev/nvidia[0-9]*"):
            return "cpu"
        import torch

        return "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cpu":
        return "cpu"
    if name.startswith("cuda"):
        require_torch(f"--device {name}")
        import torch

        if not torch.cuda.is_available():
            raise InputError(f"--device {name}: no CUDA GPU is available here (use auto or cpu)")
        return name
    raise InputError(f"unknown device {name!r}; use auto, cpu or cuda")


class ProbabilityModel:
    """A loaded P model: ``config`` (its ``ModelConfig``), ``info`` (hash and
    settings, see :func:`model_attributes`), ``engine``, ``device``, and
    :meth:`scores`. ``network`` is the engine's network object (a
    ``NumpyNetwork`` or a torch ``ProbabilityMapNetwork``)."""

    def __init__(self, network, *, config: ModelConfig, engine: str, device: str = "cpu", info: dict | None = None):
        self.network = network
        self.config = config
        self.engine = engine
        self.device = device
        self.info = info
        self._batch_independent: bool | None = None

    def batch_independent(self) -> bool:
        """Whether a window's scores are the same bits alone as in a batch,
        BLAS held to one thread: so with numpy's OpenBLAS and the numpy
        engine's map-by-map products; a BLAS that rounds a product by where
        its rows lie in memory would not promise it. Checked once, on three
        random windows (a few ms); where it fails, a Planner's updates
        re-score the whole fixed groups of windows (exact either way)."""
        if self._batch_independent is None:
            from ..core.threads import blas_held_to_one

            size = self.config.image_size
            windows = (np.random.default_rng(39).random((3, size, size)) < 0.3).astype(np.float32)
            with blas_held_to_one():
                together = self.scores(windows)
                self._batch_independent = all(np.array_equal(self.scores(windows[i:i + 1])[0], together[i])
                                              for i in (0, 1))
        return self._batch_independent

    def scores(self, occupancy: np.ndarray, visible: np.ndarray | None = None) -> np.ndarray:
        """Score map A (B, H, W) float32 for a float32 stack (B, H, W), hidden
        cells free, and its visibility mask (B, H, W; 1 = observed; None:
        all observed), which only a ``mask_channel`` model reads."""
        if self.engine == "numpy":
            return self.network.scores(occupancy, visible)
        import torch

        def tensor(planes):
            return torch.from_numpy(np.ascontiguousarray(planes, dtype=np.float32))[:, None].to(self.device)

        with torch.inference_mode():
            _, scores = self.network.encode_and_score(tensor(occupancy),
                                                      None if visible is None else tensor(visible))
            return scores.float().cpu().numpy()


def bundled_model_path() -> Path:
    """The model file shipped inside the package (``vikpath/bundled/``)."""
    return Path(str(resources.files("vikpath") / "bundled" / BUNDLED_MODEL_NAME))


_LOADED: dict[tuple, ProbabilityModel] = {}


def load_model(path: str | os.PathLike | None = None, *, device: str = "cpu",
               engine: str | None = None) -> ProbabilityModel:
    """A ready-to-run P model from a vikpath model file; ``None`` loads the
    bundled model. ``engine``: None picks numpy on the CPU where the
    backbone allows, else torch. Raises InputError when the file is missing,
    unreadable or not a vikpath model, or the engine it needs is absent."""
    path = bundled_model_path() if path is None else Path(path)
    if not path.is_file():
        what = "the bundled model is missing from the installation" if path == bundled_model_path() else "no such model file"
        raise InputError(f"{what}: {path}")
    if engine is not None and engine not in ENGINES:
        raise InputError(f"unknown inference engine {engine!r}; use {' or '.join(ENGINES)}")
    device = str(device)
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size, device, engine)
    if key not in _LOADED:
        _LOADED[key] = _load(path, device, engine)
    return _LOADED[key]


def _load(path: Path, device: str, engine: str | None) -> ProbabilityModel:
    if engine == "numpy" and device != "cpu":
        raise InputError(f"the numpy engine runs on the CPU only, not on {device!r}")
    if engine != "torch" and device == "cpu":
        try:
            content = read_model_arrays(path)
        except InputError as error:
            # a file only torch can read (e.g. torch's legacy format): use
            # torch when it is there, unless numpy was asked for
            if engine == "numpy" or NEEDS_TORCH not in str(error) or not torch_installed():
                raise
            content = None
        if content is not None:
            _check_content(path, content)
            config = _config(path, content)
            reason = torch_only_reason(config)
            if reason is None:
                network = _fitted(path, lambda: NumpyNetwork(config, content["model_state"]))
                return ProbabilityModel(network, config=config, engine="numpy", info=_describe(path, content))
            if engine == "numpy":
                raise InputError(f"{path}: {reason}")
    network, config, info = _load_torch_network(path, device)
    return ProbabilityModel(network, config=config, engine="torch", device=device, info=info)


def _check_content(path: Path, content) -> None:
    """A model file holds a dict with the settings (a dict) and the weights
    (a dict of arrays), every weight finite: a file that does not is refused
    here, naming it, rather than failing in the network or giving a P of NaN."""
    if not isinstance(content, dict) or not isinstance(content.get("model_config"), dict) \
            or not isinstance(content.get("model_state"), dict):
        raise InputError(f"{path} is not a vikpath model file (no model_config and model_state)")
    for name, weights in content["model_state"].items():
        if hasattr(weights, "detach"):  # a torch tensor (from torch.load): any float dtype, bfloat16 too
            finite = not weights.is_floating_point() or bool(weights.detach().isfinite().all())
        else:
            values = np.asarray(weights)
            finite = values.dtype.kind != "f" or bool(np.isfinite(values).all())
        if not finite:
            raise InputError(f"{path}: the model's weights {name} hold NaN or infinite values")
    try:
        _describe_fields(content)
    except (TypeError, ValueError, AttributeError) as error:
        raise InputError(f"{path}: the model's record is malformed: {error}") from None


def _config(path: Path, content: dict) -> ModelConfig:
    try:
        return ModelConfig.from_dict(content["model_config"])
    except InputError as error:  # names the setting
        raise InputError(f"{path}: {error}") from None
    except (TypeError, ValueError) as error:
        raise InputError(f"{path}: model settings are not readable: {error}") from None


def _fitted(path: Path, build):
    try:
        with np.errstate(all="ignore"):  # huge weights: refused by the finite check on P, not warned about
            return build()
    except (TypeError, ValueError, RuntimeError, KeyError) as error:
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InputError(f"{path}: model settings and weights do not fit together: {first}") from None


def _load_torch_network(path: Path, device: str):
    require_torch(f"{path} on {device}" if device != "cpu" else f"{path} (its backbone)")
    from .network import ProbabilityMapNetwork

    content = read_checkpoint(path)
    _check_content(path, content)
    config = _config(path, content)

    def build():
        network = ProbabilityMapNetwork(config)
        network.load_state_dict(content["model_state"], strict=True)
        return network

    network = _fitted(path, build)
    network.eval().requires_grad_(False).to(device)
    info = _describe(path, content)
    network.vikpath_info = info
    return network, config, info


def load_torch_network(path: str | os.PathLike | None = None, *, device: str = "cpu"):
    """The torch ``ProbabilityMapNetwork`` of a model file (eval mode, no
    gradients), for code that needs the module itself (``vikpath
    reconstruction``, fine-tuning checks)."""
    return load_model(path, device=device, engine="torch").network


def _describe(path: Path, content: dict) -> dict:
    return {"model_path": str(path), "model_sha256": file_sha256(path), **_describe_fields(content)}


def _describe_fields(content: dict) -> dict:
    best = content.get("best") or {}
    return {
        "model_preset": str(content.get("preset", "")),
        "model_epochs": int(content.get("epoch", 0)),
        "model_settings": json.dumps(content["model_config"], sort_keys=True),
        "model_losses_active": json.dumps(content.get("losses_active", {}), sort_keys=True),
        "model_val_bce": float(best.get("val_bce", float("nan"))),
        "model_seed": int(content.get("seed", 39)),
    }


def model_attributes(model) -> dict:
    """The model's hash and settings, ready to store as HDF5 attributes."""
    info = getattr(model, "info", None) or getattr(model, "vikpath_info", None)
    if info is None:
        return {"model_sha256": "", "model_settings": json.dumps(model.config.to_dict(), sort_keys=True)}
    return dict(info)


def _as_model(model) -> ProbabilityModel:
    """A torch ``ProbabilityMapNetwork`` passed directly (tests, training)
    runs through the torch engine on its own device."""
    if isinstance(model, ProbabilityModel):
        return model
    device = str(next(model.parameters()).device)
    return ProbabilityModel(model, config=model.config, engine="torch", device=device,
                            info=getattr(model, "vikpath_info", None))


def _checked_maps(maps) -> np.ndarray:
    maps = np.asarray(maps)
    if maps.ndim not in (2, 3) or 0 in maps.shape:
        raise InputError(f"maps must be a non-empty (H, W) or (N, H, W) array, got shape {maps.shape}")
    if maps.dtype != np.bool_ and not np.issubdtype(maps.dtype, np.integer):
        raise InputError(f"maps must hold 0/1 integers (1 = obstacle), got dtype {maps.dtype}")
    if maps.dtype != np.bool_ and (maps.min() < 0 or maps.max() > 1):
        raise InputError(f"maps must hold only 0 (free) and 1 (obstacle), found values in "
                         f"[{maps.min()}, {maps.max()}]")
    return maps


#: The learned P is exactly 0 farther than this many cells (8-connected
#: steps, i.e. Chebyshev distance) from every obstacle: one ring beyond the
#: four of R(I), the target the model learns (costmaps.DEFAULT_RING_WEIGHTS).
#: The min-max normalisation leaves small noise everywhere (mean 0.003 where
#: R(I) is 0; up to 0.9997 on an obstacle-free map, whose scores it stretches
#: to [0, 1]), and those tiny values break the ties of f that the search's
#: stack follows. Measured on the City / Game crops (benchmarks/RESULTS.md,
#: "Open space"): PSNR to R(I) 23.46 -> 23.46 dB / 25.45 -> 25.48 dB; the
#: paths' clearance 1.001 / 1.005 of R(I)'s (at reach 4, R(I)'s own support,
#: it fell to 0.996 / 0.997); expanded states 0.99 / 1.01 of R(I)'s.
OPEN_SPACE_REACH = 5


def resampled_prob_map(model, occupancy: np.ndarray, scale: float, *, visible: np.ndarray | None = None) -> np.ndarray:
    """P of ``occupancy`` (H, W) for a model whose reach (R(I)'s rings and
    :data:`OPEN_SPACE_REACH`) should span ``scale`` times as many cells:
    the map is resampled by 1 / ``scale`` (a coarse cell is an obstacle when
    any fine cell it covers is, so nothing thin is lost; unknown when any is
    unknown and no observed obstacle is there), P is inferred there and interpolated back bilinearly to the
    map's cells. A coarser map is also cheaper: ``scale`` 3 infers on a
    ninth of the cells. ``model``, ``occupancy`` and ``visible`` already
    checked, as for :func:`infer_prob_maps`."""
    observed = occupancy if visible is None else occupancy * visible
    layout = CoarseLayout(occupancy.shape, scale)
    coarse_observed, coarse_visible = layout.coarse(observed, visible)
    fine = layout.fine(infer_prob_maps(model, coarse_observed, visible=coarse_visible))
    # interpolation spreads the coarse P a coarse cell farther: open space is 0 at the scaled reach
    if visible is None or visible.all():
        return zero_in_open_space(fine, occupancy, reach=max(1, round(OPEN_SPACE_REACH * scale)))
    return bounded_by_known(fine, observed, visible, ring_weights=ring_weights_reaching(DEFAULT_TARGET_REACH * scale))


class CoarseLayout:
    """How :func:`resampled_prob_map` resamples an (H, W) map by 1 / ``scale``
    and interpolates P back, on the whole map or on a rectangle of it (the
    same values, cell by cell: a Planner's update re-makes only the cells a
    change reaches)."""

    def __init__(self, shape: tuple[int, int], scale: float) -> None:
        height, width = shape
        self.shape = shape
        self.coarse_shape = max(1, round(height / scale)), max(1, round(width / scale))
        self._pooled = scale >= 1  # each coarse cell covers one or more fine cells, else samples one
        coarse_h, coarse_w = self.coarse_shape
        if self._pooled:  # coarse cell i covers fine rows edges[i] .. edges[i + 1]
            self._edges = [np.minimum((np.arange(n + 1) * size / n).astype(np.int64), size)
                           for n, size in ((coarse_h, height), (coarse_w, width))]
        else:  # coarse cell i takes the fine cell it lies in
            self._samples = [np.minimum(((np.arange(n) + 0.5) * size / n).astype(int), size - 1)
                             for n, size in ((coarse_h, height), (coarse_w, width))]
        self._linear = [_linear_table(n, size) for n, size in ((coarse_h, height), (coarse_w, width))]

    def _coarse(self, planes: np.ndarray, combine, rect) -> np.ndarray:
        y0, y1, x0, x1 = rect
        if self._pooled:
            rows, cols = self._edges
            block = planes[rows[y0]:rows[y1], cols[x0]:cols[x1]]
            if block.size == 0:
                return np.zeros((y1 - y0, x1 - x0), dtype=planes.dtype)
            return combine.reduceat(combine.reduceat(block, rows[y0:y1] - rows[y0], axis=0),
                                    cols[x0:x1] - cols[x0], axis=1)
        rows, cols = self._samples
        return planes[rows[y0:y1]][:, cols[x0:x1]]

    def coarse(self, observed: np.ndarray, visible: np.ndarray | None, rect=None):
        """The coarse map (uint8, 1 = obstacle) and its mask (None without
        one) over the coarse cells ``rect`` ``(y0, y1, x0, x1)`` (default all)."""
        rect = (0, self.coarse_shape[0], 0, self.coarse_shape[1]) if rect is None else rect
        coarse_observed = np.ascontiguousarray(self._coarse(observed, np.maximum, rect), dtype=np.uint8)
        if visible is None:
            return coarse_observed, None
        # hidden where any fine cell is, unless an observed obstacle lies there
        return coarse_observed, np.maximum(self._coarse(visible, np.minimum, rect), coarse_observed)

    def coarse_cells(self, rect) -> tuple[int, int, int, int]:
        """The coarse cells made from a fine cell of ``rect`` (maybe none)."""
        (y0, y1), (x0, x1) = (rect[0], rect[1]), (rect[2], rect[3])
        if self._pooled:
            rows, cols = self._edges
            return (int(np.searchsorted(rows, y0, "right")) - 1, int(np.searchsorted(rows, y1, "left")),
                    int(np.searchsorted(cols, x0, "right")) - 1, int(np.searchsorted(cols, x1, "left")))
        rows, cols = self._samples
        return (int(np.searchsorted(rows, y0)), int(np.searchsorted(rows, y1)),
                int(np.searchsorted(cols, x0)), int(np.searchsorted(cols, x1)))

    def fine(self, prob: np.ndarray, rect=None) -> np.ndarray:
        """P of the fine cells ``rect`` (default all), bilinear from the coarse
        P, as two linear passes (rows, then columns) at the fine cells' centres."""
        rect = (0, self.shape[0], 0, self.shape[1]) if rect is None else rect
        (low_r, high_r, w_r), (low_c, high_c, w_c) = self._linear
        rows, cols = slice(rect[0], rect[1]), slice(rect[2], rect[3])
        first, last = (int(low_c[cols].min()), int(high_c[cols].max()) + 1) if rect[3] > rect[2] else (0, 0)
        part = prob[:, first:last]
        by_rows = part[low_r[rows]] * (1 - w_r[rows])[:, None] + part[high_r[rows]] * w_r[rows][:, None]
        return by_rows[:, low_c[cols] - first] * (1 - w_c[cols])[None, :] + by_rows[:, high_c[cols] - first] * w_c[cols][None, :]

    def fine_cells(self, rect) -> tuple[int, int, int, int]:
        """The fine cells whose P reads a coarse cell of ``rect``."""
        (low_r, high_r, _), (low_c, high_c, _) = self._linear
        return (int(np.searchsorted(high_r, rect[0])), int(np.searchsorted(low_r, rect[1])),
                int(np.searchsorted(high_c, rect[2])), int(np.searchsorted(low_c, rect[3])))


def _linear_table(n: int, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For ``n`` values resampled linearly to ``size``, sampled at the centres
    of ``size`` equal cells (edges held): each cell's two source indices and
    the second one's weight (float32)."""
    position = np.clip((np.arange(size) + 0.5) * n / size - 0.5, 0.0, n - 1)
    low = np.floor(position).astype(np.int64)
    return low, np.minimum(low + 1, n - 1), (position - low).astype(np.float32)


def zero_in_open_space(prob: np.ndarray, maps: np.ndarray, *, reach: int = OPEN_SPACE_REACH) -> np.ndarray:
    """``prob`` (H, W) or (N, H, W), set to 0 in place beyond ``reach``
    (8-connected steps) of every obstacle of ``maps``."""
    for field, occupancy in zip(prob.reshape(-1, *prob.shape[-2:]), maps.reshape(-1, *maps.shape[-2:])):
        field[~dilated(occupancy, reach)] = 0.0
    return prob


def bounded_by_known(prob: np.ndarray, observed: np.ndarray, visible: np.ndarray, *,
                     ring_weights=DEFAULT_RING_WEIGHTS) -> np.ndarray:
    """``prob`` (H, W) of a partly observed map, clipped in place to what its
    observed cells prove about R(I) of the whole map.

    ``observed`` is the map with hidden cells free (1 = an observed
    obstacle), ``visible`` 1 where a cell was observed. The whole map's
    obstacles hold every observed one and lie nowhere but on them and on
    hidden cells, and R(I) only grows with the obstacles, so

        R(observed) <= R(whole map) <= R(observed, every hidden cell an obstacle)

    cell by cell. Clipping P to the two bounds can only bring it nearer
    the truth: within R(I)'s rings of a hidden cell the model decides
    between them; farther away they meet, and P is R(I) exactly (open
    space 0, observed obstacles 1)."""
    return np.clip(prob, *known_bounds(observed, visible, ring_weights=ring_weights), out=prob)


def known_bounds(observed: np.ndarray, visible: np.ndarray, *, ring_weights=DEFAULT_RING_WEIGHTS
                 ) -> tuple[np.ndarray, np.ndarray]:
    """R(I)'s lower and upper bound on a partly observed map (:func:`bounded_by_known`)."""
    return target_field(observed, ring_weights), target_field(np.maximum(observed, 1 - visible), ring_weights)


def normalise(scores: np.ndarray, delta: float) -> np.ndarray:
    """P = (A - min A) / (max A - min A + delta) per map (eq.
    probability_normalization) over the last two axes, clipped to [0, 1]."""
    low = scores.min(axis=(-2, -1), keepdims=True)
    high = scores.max(axis=(-2, -1), keepdims=True)
    prob = (scores - low) / (high - low + np.float32(delta))
    return np.clip(prob, 0.0, 1.0, out=prob)


def window_grouping(model: ProbabilityModel, batch_size: int = 64, *, for_updates: bool = False) -> dict:
    """How a map's windows are batched (:class:`~vikpath.model.windows.BlendedScores`):
    the numpy engine in its fixed groups, a group per core; a torch engine
    in batches of ``batch_size`` on its device. ``for_updates`` (a field a
    Planner updates): whether a window may be re-scored alone, so with the
    numpy engine where its scores do not depend on their batch
    (:meth:`ProbabilityModel.batch_independent`); else an update re-scores
    the whole fixed batches that hold a touched window."""
    if model.engine == "numpy":
        return {"group": None, "parallel": True, "independent": for_updates and model.batch_independent()}
    return {"group": batch_size, "parallel": False}


def finished_prob(prob: np.ndarray, observed: np.ndarray, visible: np.ndarray | None, model) -> np.ndarray:
    """P of one map from its normalised scores: checked finite, then 0 in
    open space, or, on a partly observed map, clipped to what its observed
    cells prove (``observed``: the map, hidden cells free; ``visible``: its
    mask or None)."""
    prob = finite_prob(prob, model)
    if visible is None or visible.all():
        return zero_in_open_space(prob, observed)
    return bounded_by_known(prob, observed, visible)


def finite_prob(prob: np.ndarray, model) -> np.ndarray:
    """``prob``, unless the model gave NaN or infinite scores (then P would be
    NaN, which no search can use): an :class:`InputError` naming the model."""
    if not np.isfinite(prob).all():
        raise InputError(f"{(model.info or {}).get('model_path', 'the model')}: the model's P is not finite "
                         "(NaN or infinite scores): the file's weights are damaged or untrained")
    return prob


def predict_prob_maps(model, maps: np.ndarray, *, visible: np.ndarray | None = None, batch_size: int = 64,
                      device: str | None = None, threads: int | None = None, progress=None,
                      overlap: int | None = None, margin: int | None = None) -> np.ndarray:
    """P (float32, in [0, 1]) with the shape of ``maps``: (H, W) or (N, H, W)
    occupancy, 1 = obstacle.

    ``visible`` (the shape of ``maps``, 0/1; None: every cell observed): 1
    where a cell was observed, 0 where it is unknown. The model sees hidden
    cells as free and, when it has a mask input (the bundled model does),
    is told which they are: it infers the obstacles around them, as it was
    trained to. P is then clipped to what the observed cells prove
    (:func:`bounded_by_known`): away from the hidden cells it is R(I) of
    the observed map exactly. An all-ones mask gives the P of no mask.

    Any H x W: a map larger than the model's
    training size on an axis goes through windows of that size
    (``windows``; ``overlap`` and ``margin`` in cells, None for its defaults). ``progress(done)``
    is called after each batch with the number of maps done so far.

    ``threads`` (torch engine only): CPU threads for this call, restored
    afterwards. By default a single map runs on one thread (its tensors are
    too small to gain from more); batches use torch's setting.
    ``device``: ignored unless it differs from the model's (then the torch
    network moves there); kept for callers that pass it per call.
    """
    model = _as_model(model)
    maps = _checked_maps(maps)
    if batch_size < 1:
        raise InputError(f"batch size must be >= 1, got {batch_size}")
    if threads is not None and threads < 1:
        raise InputError(f"threads must be >= 1, got {threads}")
    if device is not None and str(device) != model.device:
        if model.engine == "numpy":
            raise InputError(f"the numpy engine runs on the CPU only, not on {device!r}")
        model.network.to(device)
        model.device = str(device)
    if visible is not None:
        visible = check_visible(visible, maps.shape, name="the visibility mask")
    return infer_prob_maps(model, maps, visible=visible, batch_size=batch_size, threads=threads,
                           progress=progress, overlap=overlap, margin=margin)


def infer_prob_maps(model: ProbabilityModel, maps: np.ndarray, *, visible: np.ndarray | None = None,
                    batch_size: int = 64, threads: int | None = None, progress=None,
                    overlap: int | None = None, margin: int | None = None) -> np.ndarray:
    """:func:`predict_prob_maps` for inputs already checked: ``model`` from
    :func:`load_model`, ``maps`` 0/1 (H, W) or (N, H, W), ``visible`` None or
    a 0/1 uint8 mask of their shape, ``batch_size`` and ``threads`` >= 1.
    The Planner, plan_many, eval and ``vikpath probmap`` call this once they
    have validated their map, so that one call checks each input once."""
    stack = maps[None] if maps.ndim == 2 else maps
    if visible is not None:
        visible = visible[None] if maps.ndim == 2 else visible
        stack = stack * visible  # Î = I ⊙ M: a hidden cell reads as free, as in training
    window = model.config.image_size
    windowed = stack.shape[1] > window or stack.shape[2] > window
    out = np.empty(stack.shape, dtype=np.float32)

    def finished(prob, index):
        return finished_prob(prob, stack[index], None if visible is None else visible[index], model)

    # damaged weights can overflow in the numpy engine: no warnings, the
    # finite check refuses the P in one line
    with _torch_threads(model, threads, single=len(stack) == 1), np.errstate(all="ignore"):
        if windowed:
            for index, occupancy in enumerate(stack):
                scores = blended_scores(model.scores, occupancy, window, overlap=overlap, margin=margin,
                                        **window_grouping(model, batch_size),
                                        batch_size=batch_size, visible=None if visible is None else visible[index])
                out[index] = finished(normalise(scores, model.config.delta), index)
                if progress is not None:
                    progress(index + 1)
        else:
            for begin in range(0, len(stack), batch_size):
                chunk = np.ascontiguousarray(stack[begin:begin + batch_size], dtype=np.float32)
                chunk_visible = None if visible is None else visible[begin:begin + batch_size]
                prob = normalise(model.scores(chunk, chunk_visible), model.config.delta)
                for offset in range(len(chunk)):
                    out[begin + offset] = finished(prob[offset], begin + offset)
                if progress is not None:
                    progress(begin + len(chunk))
    return out[0] if maps.ndim == 2 else out


@contextmanager
def _torch_threads(model: ProbabilityModel, threads: int | None, *, single: bool):
    """torch's CPU threads set for a call of the torch engine, then restored
    (one thread for a single map unless told otherwise)."""
    threads = 1 if threads is None and single else threads
    if model.engine != "torch" or not model.device.startswith("cpu") or threads is None:
        yield
        return
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(previous)
