"""The learned P of a map or a stack of maps, the one place that pads a map
with a border of obstacles for the model and crops P back."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..core.arrays import validate_occupancy
from ..core.defaults import LEARNED_BORDER_WIDTH
from ..core.errors import InputError
from ..costs.costmaps import DEFAULT_TARGET_REACH, check_border


def predict_within_border(network, maps: np.ndarray, *, border: str = "free", visible: np.ndarray | None = None,
                          clearance: float | None = None) -> np.ndarray:
    """P of one (H, W) map or an (N, H, W) stack from a loaded model
    (:func:`vikpath.model.inference.load_model`): with ``border="obstacle"``
    each map inside a ring of obstacle cells (:data:`LEARNED_BORDER_WIDTH`
    wide, or ``clearance`` rounded up), P cropped back; ``visible`` the
    maps' visibility masks, the ring observed; ``clearance`` (cells, one map):
    P reaching 0 there (:func:`vikpath.model.inference.resampled_prob_map`).
    The one place the learned P meets a border: the Planner, plan_many and
    eval all come here, with ``maps`` and ``visible`` validated (0/1, the
    same shape), so nothing here checks them again."""
    from .inference import infer_prob_maps, resampled_prob_map

    def infer(grid, mask):
        if clearance is None:
            return infer_prob_maps(network, grid, visible=mask)
        return resampled_prob_map(network, grid, clearance / DEFAULT_TARGET_REACH, visible=mask)

    pad = ring_width(border, clearance)
    if not pad:
        return infer(maps, visible)
    ring = ((pad, pad),) * 2 if maps.ndim == 2 else ((0, 0), (pad, pad), (pad, pad))
    mask = None if visible is None else np.pad(visible, ring, constant_values=1)
    return infer(np.pad(maps, ring, constant_values=1), mask)[..., pad:-pad, pad:-pad]


def ring_width(border: str, clearance: float | None = None) -> int:
    """The ring of obstacle cells a map gets for its learned P: with
    ``border="obstacle"`` :data:`LEARNED_BORDER_WIDTH` cells, or ``clearance``
    rounded up; none with a free border."""
    if not check_border(border):
        return 0
    return LEARNED_BORDER_WIDTH if clearance is None else int(np.ceil(clearance))


def model_label(network) -> str:
    """What a result's settings call the model: its file's name and hash."""
    from .inference import model_attributes

    info = model_attributes(network)
    return f"model {Path(info.get('model_path', 'model')).name} sha256:{info['model_sha256'][:12]}"


def learned_prob_map(occupancy: np.ndarray, model=None, *, border: str = "free",
                     clearance: float | None = None, visible: np.ndarray | None = None
                     ) -> tuple[np.ndarray, str, float]:
    """P from a trained Vision Kansformer (``model``: a file, or None for the
    bundled one), with a label naming the model and the inference time in ms.
    With ``border="obstacle"`` the map is padded with
    :data:`LEARNED_BORDER_WIDTH` cells of obstacle first and P cropped back.
    ``clearance`` (cells): P reaches 0 there, the map resampled so that the
    model's reach spans it (:func:`vikpath.model.inference.resampled_prob_map`).
    ``visible``: the map's visibility mask (:mod:`vikpath.costs.observed`); the
    border ring counts as observed. The model is loaded on first use and cached."""
    from .inference import load_model

    network = load_model(model)
    began = time.perf_counter()
    prob_map = predict_within_border(network, occupancy, border=border, visible=visible, clearance=clearance)
    return prob_map, model_label(network), (time.perf_counter() - began) * 1e3


def learned_prob_stack(occupancy: np.ndarray, model, border: str, visible: np.ndarray | None = None
                   ) -> tuple[np.ndarray, str, float, list]:
    """The learned P of every valid map of a stack in one batch: ``(P, label,
    ms per map, errors)`` with ``errors[i]`` the message for a bad map i (its
    P is then zeros and unused); ``visible``: the maps' visibility masks."""
    from .inference import load_model

    errors: list[str | None] = []
    maps = np.zeros(occupancy.shape, dtype=np.uint8)
    for i, one in enumerate(occupancy):
        try:
            maps[i] = validate_occupancy(one)
            errors.append(None)
        except InputError as error:
            errors.append(str(error))
    network = load_model(model)
    good = [i for i, error in enumerate(errors) if error is None]
    prob = np.zeros(occupancy.shape, dtype=np.float64)
    began = time.perf_counter()
    if good:
        prob[good] = predict_within_border(network, maps[good], border=border,
                                           visible=None if visible is None else visible[good])
    elapsed_ms = (time.perf_counter() - began) * 1e3 / max(len(good), 1)
    return prob, model_label(network), elapsed_ms, errors


def _told(mask: np.ndarray | None) -> bool:
    """Whether a mask hides any cell (else P's bounds are the open space's)."""
    return mask is not None and not mask.all()


class Bounds:
    """What a learned P is held to, kept so that a change refreshes it in
    part, as :func:`~vikpath.model.inference.finished_prob` makes it: the
    cells within ``reach`` (8-connected steps) of an obstacle, P being 0
    beyond (open space), or, on a partly observed map, R(I)'s two bounds
    (``ring_weights``) from the observed cells."""

    def __init__(self, observed: np.ndarray, mask: np.ndarray | None, reach: int, ring_weights) -> None:
        self._reach, self._rings = reach, tuple(ring_weights)
        self._whole(observed, mask)

    def _whole(self, observed: np.ndarray, mask: np.ndarray | None) -> None:
        from ..costs.costmaps import dilated
        from .inference import known_bounds

        self._told = _told(mask)
        if self._told:
            self._near = None
            self._lower, self._upper = known_bounds(observed, mask, ring_weights=self._rings)
        else:
            self._near, self._lower, self._upper = dilated(observed, self._reach), None, None

    def refresh(self, observed: np.ndarray, mask: np.ndarray | None, rect) -> tuple[int, int, int, int]:
        """The bounds after a change of ``rect`` ``(y0, y1, x0, x1)`` (the map
        and mask as they are now); returns the rectangle where they may have
        changed (the whole map when the mask stopped, or started, hiding cells)."""
        from ..costs.costmaps import dilated
        from ..costs.local import grown, target_near

        if _told(mask) != self._told:
            self._whole(observed, mask)
            return 0, observed.shape[0], 0, observed.shape[1]
        reach = grown(rect, max(self._reach, len(self._rings) + 1), observed.shape)
        y0, y1, x0, x1 = reach
        if self._near is not None:
            wy0, wy1, wx0, wx1 = grown(reach, self._reach, observed.shape)
            near = dilated(observed[wy0:wy1, wx0:wx1], self._reach)
            self._near[y0:y1, x0:x1] = near[y0 - wy0:y1 - wy0, x0 - wx0:x1 - wx0]
        else:
            self._lower[y0:y1, x0:x1] = target_near(observed, reach, self._rings)
            self._upper[y0:y1, x0:x1] = target_near(np.maximum(observed, 1 - mask), reach, self._rings)
        return reach

    def hold(self, prob: np.ndarray, part=(slice(None), slice(None))) -> np.ndarray:
        """``prob`` (the cells ``part`` of the map) held to the bounds, in place."""
        if self._near is not None:
            prob[~self._near[part]] = 0.0
        else:
            np.clip(prob, self._lower[part], self._upper[part], out=prob)
        return prob


class RingedMap:
    """A field's own copy of its map inside a ring of obstacle cells ``pad``
    wide (:func:`ring_width`): ``grid`` (uint8, 1 = obstacle), ``mask`` (the
    visibility mask, the ring observed; None without one) and ``observed``
    (the grid with hidden cells free)."""

    def __init__(self, occupancy: np.ndarray, visible: np.ndarray | None, pad: int) -> None:
        self.pad = pad
        self.grid = np.pad(occupancy, pad, constant_values=1) if pad else occupancy.astype(np.uint8, copy=True)
        self.mask = None if visible is None else (np.pad(visible, pad, constant_values=1) if pad
                                                  else visible.astype(np.uint8, copy=True))
        self.observed = self.grid if self.mask is None else self.grid * self.mask

    def change(self, occupancy: np.ndarray, visible: np.ndarray | None, changed) -> tuple[int, int, int, int]:
        """Take the cells ``changed`` ``(y0, y1, x0, x1)`` of the map (and mask)
        as they are now; returns that rectangle in the ringed map."""
        pad = self.pad
        y0, y1, x0, x1 = changed
        inner = (slice(pad + y0, pad + y1), slice(pad + x0, pad + x1))
        self.grid[inner] = occupancy[y0:y1, x0:x1]
        if self.mask is not None:
            self.mask[inner] = 1 if visible is None else visible[y0:y1, x0:x1]
            self.observed[inner] = self.grid[inner] * self.mask[inner]
        return pad + y0, pad + y1, pad + x0, pad + x1

    def inside(self, values: np.ndarray) -> np.ndarray:
        """The map's cells of ``values`` (the ringed map's shape): a view inside the ring."""
        pad = self.pad
        return values[pad:-pad, pad:-pad] if pad else values

    def on_map(self, rect) -> tuple[int, int, int, int]:
        """A rectangle of the ringed map as the map's cells it holds."""
        pad = self.pad
        height, width = self.grid.shape[0] - 2 * pad, self.grid.shape[1] - 2 * pad
        return max(0, rect[0] - pad), min(height, rect[1] - pad), max(0, rect[2] - pad), min(width, rect[3] - pad)


class LearnedField:
    """The learned P of one map (:attr:`prob`, float32, the map's shape),
    kept with what made it so that a change of some cells refreshes it in
    part (:meth:`update`), to the same bits as making it again.

    It is :func:`predict_within_border`'s P (no clearance): the map inside
    its obstacle ring when ``border="obstacle"``; a map larger than the
    model's window blended from windows that are each scored alone
    (:class:`~vikpath.model.windows.BlendedScores`), so that re-scoring the
    windows a change touches gives what scoring them all gave; the
    min-max normalisation over the whole map, from its blended scores, which
    are kept (when a change moves the map's lowest or highest score, every
    cell's P changes: a pass over memory, not the model); then P clipped to
    zero in open space, or to what the observed cells prove."""

    def __init__(self, network, occupancy: np.ndarray, *, border: str = "free",
                 visible: np.ndarray | None = None) -> None:
        from ..costs.costmaps import DEFAULT_RING_WEIGHTS
        from .inference import OPEN_SPACE_REACH
        from .windows import BlendedScores

        self._network = network
        self._map = ringed = RingedMap(occupancy, visible, ring_width(border))
        window = network.config.image_size
        self._windowed = ringed.grid.shape[0] > window or ringed.grid.shape[1] > window
        if self._windowed:
            from .inference import window_grouping

            self._blend = BlendedScores(network.scores, ringed.observed, window, visible=ringed.mask,
                                        **window_grouping(network, for_updates=True))
            self._scores = self._blend.total
        else:
            self._blend = None
            self._scores = self._whole_scores()
        self._bounds = Bounds(ringed.observed, ringed.mask, OPEN_SPACE_REACH, DEFAULT_RING_WEIGHTS)
        self._prob = self._finished_whole()

    @property
    def prob(self) -> np.ndarray:
        """P of the map (a view inside the ring of a walled map)."""
        return self._map.inside(self._prob)

    def _whole_scores(self) -> np.ndarray:
        """A of a map no larger than the window: one forward pass, as
        :func:`~vikpath.model.inference.infer_prob_maps` makes it."""
        ringed = self._map
        chunk = np.ascontiguousarray(ringed.observed[None], dtype=np.float32)
        return self._network.scores(chunk, None if ringed.mask is None else ringed.mask[None])[0]

    def _finished(self, scores: np.ndarray, part=(slice(None), slice(None))) -> np.ndarray:
        """P of the cells ``part`` from their blended ``scores``: normalised by
        the map's lowest and highest score, checked finite, held to the bounds."""
        from .inference import finite_prob

        low, high = (np.asarray(value, dtype=np.float32).reshape(1, 1) for value in self._low_high)
        prob = (scores - low) / (high - low + np.float32(self._network.config.delta))
        prob = finite_prob(np.clip(prob, 0.0, 1.0, out=prob), self._network)
        return self._bounds.hold(prob, part)

    def _finished_whole(self) -> np.ndarray:
        self._low_high = (self._scores.min(), self._scores.max())
        return self._finished(self._scores)

    def update(self, occupancy: np.ndarray, visible: np.ndarray | None, changed) -> tuple[int, int, int, int]:
        """The map (and mask) now, of which the cells of ``changed``
        ``(y0, y1, x0, x1)`` changed: :attr:`prob` refreshed; returns the
        rectangle of the map's cells whose P may have changed."""
        from ..costs.local import union

        ringed = self._map
        told_before = _told(ringed.mask)
        rect = ringed.change(occupancy, visible, changed)
        shape = ringed.grid.shape
        if self._windowed:
            region = self._blend.update(ringed.observed, ringed.mask, rect)
        else:
            self._scores[...] = self._whole_scores()
            region = (0, shape[0], 0, shape[1])
        bounds = self._bounds.refresh(ringed.observed, ringed.mask, rect)
        if (self._scores.min(), self._scores.max()) != self._low_high or _told(ringed.mask) != told_before:
            self._prob[...] = self._finished_whole()  # a new lowest or highest score: every cell's P moves
            return 0, occupancy.shape[0], 0, occupancy.shape[1]
        ry0, ry1, rx0, rx1 = union(bounds, region)
        part = (slice(ry0, ry1), slice(rx0, rx1))
        self._prob[part] = self._finished(self._scores[part], part)
        return ringed.on_map((ry0, ry1, rx0, rx1))


def resampled_cells(shape: tuple[int, int], clearance: float, border: str = "free") -> int:
    """The cells of the map a learned P with ``clearance`` is inferred on
    (:func:`predict_within_border`: the map inside its ring, resampled)."""
    from .inference import CoarseLayout

    pad = ring_width(border, clearance)
    height, width = CoarseLayout((shape[0] + 2 * pad, shape[1] + 2 * pad), clearance / DEFAULT_TARGET_REACH).coarse_shape
    return height * width


class ResampledField:
    """The learned P of one map with a ``clearance`` (:attr:`prob`), kept so
    that a change of some cells refreshes it in part (:meth:`update`), to
    the same bits as :func:`predict_within_border` with that clearance
    makes it (:func:`~vikpath.model.inference.resampled_prob_map`): the map
    (inside its obstacle ring when ``border="obstacle"``) resampled by
    1 / scale, its P a :class:`LearnedField` of that coarse map, then
    interpolated back bilinearly and held to the bounds at the scaled reach.
    A change re-makes the coarse cells over it, refreshes the coarse field,
    and interpolates again the fine cells that read a changed coarse one."""

    def __init__(self, network, occupancy: np.ndarray, clearance: float, *, border: str = "free",
                 visible: np.ndarray | None = None) -> None:
        from ..costs.costmaps import ring_weights_reaching
        from .inference import OPEN_SPACE_REACH, CoarseLayout

        self._map = ringed = RingedMap(occupancy, visible, ring_width(border, clearance))
        scale = clearance / DEFAULT_TARGET_REACH
        self._layout = CoarseLayout(ringed.grid.shape, scale)
        coarse_observed, coarse_visible = self._layout.coarse(ringed.observed, ringed.mask)
        self._coarse_map, self._coarse_mask = coarse_observed, coarse_visible
        self._coarse = LearnedField(network, coarse_observed, visible=coarse_visible)
        self._bounds = Bounds(ringed.observed, ringed.mask, max(1, round(OPEN_SPACE_REACH * scale)),
                              ring_weights_reaching(DEFAULT_TARGET_REACH * scale))
        self._prob = self._bounds.hold(self._layout.fine(self._coarse.prob))

    @property
    def prob(self) -> np.ndarray:
        """P of the map (a view inside the ring of a walled map)."""
        return self._map.inside(self._prob)

    def update(self, occupancy: np.ndarray, visible: np.ndarray | None, changed) -> tuple[int, int, int, int]:
        """As :meth:`LearnedField.update`."""
        from ..costs.local import union

        ringed, layout = self._map, self._layout
        rect = ringed.change(occupancy, visible, changed)
        coarse_rect = layout.coarse_cells(rect)  # the coarse cells made from a changed one (maybe none)
        cells = (slice(coarse_rect[0], coarse_rect[1]), slice(coarse_rect[2], coarse_rect[3]))
        part_map, part_mask = layout.coarse(ringed.observed, ringed.mask, coarse_rect)
        before = (self._coarse_map[cells].copy(), None if part_mask is None else self._coarse_mask[cells].copy())
        self._coarse_map[cells] = part_map
        if part_mask is not None:
            self._coarse_mask[cells] = part_mask
        bounds = self._bounds.refresh(ringed.observed, ringed.mask, rect)
        fine_rect = bounds
        if not (np.array_equal(before[0], part_map) and (part_mask is None or np.array_equal(before[1], part_mask))):
            coarse_changed = self._coarse.update(self._coarse_map, self._coarse_mask, coarse_rect)
            fine_rect = union(bounds, layout.fine_cells(coarse_changed))
        part = (slice(fine_rect[0], fine_rect[1]), slice(fine_rect[2], fine_rect[3]))
        self._prob[part] = self._bounds.hold(layout.fine(self._coarse.prob, fine_rect), part)
        return ringed.on_map(fine_rect)


def learned_field(occupancy: np.ndarray, model=None, *, border: str = "free", visible: np.ndarray | None = None,
                  clearance: float | None = None) -> tuple[LearnedField | ResampledField, str, float]:
    """:func:`learned_prob_map` kept as a :class:`LearnedField` (or, with a
    ``clearance``, a :class:`ResampledField`): the field, the model's label
    and the inference time in ms."""
    from .inference import load_model

    network = load_model(model)
    began = time.perf_counter()
    if clearance is None:
        field = LearnedField(network, occupancy, border=border, visible=visible)
    else:
        field = ResampledField(network, occupancy, clearance, border=border, visible=visible)
    return field, model_label(network), (time.perf_counter() - began) * 1e3
