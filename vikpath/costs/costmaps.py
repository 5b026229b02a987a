"""Cost maps from occupancy: dilation rings, the proximity target R(I), the
exact Euclidean distance to the nearest obstacle, and the geometric P.

All arrays are indexed ``[y, x]``; occupancy is 1 = obstacle, 0 = free.
By default (``border="free"``) cells outside the map count as free, as in
``scipy.ndimage`` with its default border value: the paper's convention,
which R(I) and training assume. ``border="obstacle"`` is for maps whose edge
is a wall: the outside counts as obstacle, exactly as if the map were padded
with a ring of obstacle cells (:func:`with_border`) and the result cropped.

The public functions check their map (:func:`~vikpath.core.arrays.validate_occupancy`)
and options. :func:`distance_field`, :func:`target_field` and :func:`dilated`
are the same computations for callers that have checked them already (the
Planner, the model, eval): a map is checked once per call, at the boundary.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..core.arrays import validate_occupancy
from ..core.defaults import check_connectivity
from ..core.errors import InputError

#: What lies outside the map: ``free`` (the default, the paper's convention)
#: or ``obstacle`` (a walled map).
BORDERS = ("free", "obstacle")

#: Rings of the proximity target and their weights rho_1..rho_L (rho_0 = 1 on
#: obstacles). The paper fixes neither L nor rho; a linear fall-off over four
#: rings is our choice, documented in docs/costmaps.md.
DEFAULT_RING_WEIGHTS = (0.8, 0.6, 0.4, 0.2)

#: The geometric P falls linearly from 1 on obstacles to 0 at this distance.
DEFAULT_CLEARANCE_RADIUS = 6.0

_NOT_REACHED = np.iinfo(np.int32).max


@njit(cache=True, nogil=True)
def _dilation_steps(occupancy, connectivity, max_steps):
    """For each cell, the first dilation step that covers it (0 on obstacles).

    A multi-source breadth-first search from every obstacle: iterating a
    binary dilation with the 3x3 cross (4) or square (8) covers exactly the
    cells within BFS depth ``l`` after ``l`` steps, so one O(H·W) pass gives
    every ring at once. Cells beyond ``max_steps`` stay at int32 max.
    """
    height, width = occupancy.shape
    steps = np.full((height, width), _NOT_REACHED, dtype=np.int32)
    queue_y = np.empty(height * width, dtype=np.int64)
    queue_x = np.empty(height * width, dtype=np.int64)
    tail = 0
    for y in range(height):
        for x in range(width):
            if occupancy[y, x] != 0:
                steps[y, x] = 0
                queue_y[tail] = y
                queue_x[tail] = x
                tail += 1
    head = 0
    while head < tail:
        y = queue_y[head]
        x = queue_x[head]
        head += 1
        depth = steps[y, x] + 1
        if depth > max_steps:
            continue
        for dy in range(-1, 2):
            for dx in range(-1, 2):
                if dy == 0 and dx == 0:
                    continue
                if connectivity == 4 and dy != 0 and dx != 0:
                    continue
                ny = y + dy
                nx = x + dx
                if 0 <= ny < height and 0 <= nx < width and steps[ny, nx] == _NOT_REACHED:
                    steps[ny, nx] = depth
                    queue_y[tail] = ny
                    queue_x[tail] = nx
                    tail += 1
    return steps


def check_border(border) -> bool:
    """Whether ``border`` (``"free"`` or ``"obstacle"``) makes the outside an
    obstacle; anything else is an :class:`~vikpath.core.errors.InputError`."""
    if border not in BORDERS:
        raise InputError(f"border must be 'free' or 'obstacle', got {border!r}")
    return border == "obstacle"


def with_border(occupancy: np.ndarray, width: int = 1) -> np.ndarray:
    """``occupancy`` inside a ring of obstacle cells ``width`` wide (uint8).

    >>> with_border(np.zeros((1, 2), dtype=np.uint8)).tolist()
    [[1, 1, 1, 1], [1, 0, 0, 1], [1, 1, 1, 1]]
    """
    return np.pad(np.asarray(occupancy, dtype=np.uint8), width, constant_values=1)


def dilate(occupancy: np.ndarray, iterations: int = 1, *, connectivity: int = 8) -> np.ndarray:
    """Binary dilation of the obstacles, ``iterations`` times, with the 3x3
    cross (``connectivity=4``) or square (8) structuring element.

    >>> dilate(np.array([[0, 0, 0], [0, 1, 0], [0, 0, 0]]), connectivity=4).astype(int)
    array([[0, 1, 0],
           [1, 1, 1],
           [0, 1, 0]])
    """
    check_connectivity(connectivity)
    if iterations < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations}")
    return dilated(validate_occupancy(occupancy), iterations, connectivity=connectivity)


def dilated(occupancy: np.ndarray, iterations: int, *, connectivity: int = 8) -> np.ndarray:
    """:func:`dilate` of a map already checked (0/1, 2-D), ``iterations`` >= 0."""
    return _dilation_steps(occupancy, connectivity, iterations) <= iterations


def proximity_target(occupancy: np.ndarray, *, ring_weights=DEFAULT_RING_WEIGHTS,
                     connectivity: int = 8, border: str = "free") -> np.ndarray:
    """The paper's reconstruction target R(I) (eqs. iterative_expansion to
    pseudo_label): 1 on obstacles, ``ring_weights[l-1]`` on the cells the
    l-th dilation adds, 0 beyond the last ring. float32, shape of the map.

    >>> proximity_target(np.array([[1, 0, 0, 0]]), ring_weights=(0.5, 0.25))
    array([[1.  , 0.5 , 0.25, 0.  ]], dtype=float32)
    """
    check_connectivity(connectivity)
    rho = np.asarray(ring_weights, dtype=np.float64)
    if rho.ndim != 1 or np.any(rho < 0) or np.any(rho > 1) or np.any(np.diff(rho) > 0):
        raise ValueError(f"ring_weights must be non-increasing values in [0, 1], got {ring_weights!r}")
    return target_field(validate_occupancy(occupancy), rho, walled=check_border(border), connectivity=connectivity)


def target_field(occupancy: np.ndarray, ring_weights, *, walled: bool = False, connectivity: int = 8) -> np.ndarray:
    """:func:`proximity_target` of a map already checked (0/1, 2-D), with
    ring weights already checked; ``walled``: the outside is obstacle."""
    rings = len(ring_weights)
    if walled:  # one ring is enough: every ring of R(I) starts at the nearest outside cell
        steps = _dilation_steps(with_border(occupancy), connectivity, rings)[1:-1, 1:-1]
    else:
        steps = _dilation_steps(occupancy, connectivity, rings)
    return _ring_table(ring_weights)[np.minimum(steps, rings + 1)]


#: R(I)'s default rings reach 0 at this many dilation steps (1 - step / 5).
DEFAULT_TARGET_REACH = len(DEFAULT_RING_WEIGHTS) + 1


def ring_weights_reaching(reach: float) -> tuple[float, ...]:
    """R(I)'s ring weights falling linearly from 1 on obstacles to 0 at
    ``reach`` dilation steps, as the default rings do at 5
    (``--clearance``).

    >>> ring_weights_reaching(5.0)
    (0.8, 0.6, 0.4, 0.2)
    """
    if not reach >= 1:
        raise ValueError(f"reach must be >= 1 cell, got {reach!r}")
    return tuple(round(1.0 - step / reach, 12) for step in range(1, int(np.ceil(reach))))


def _ring_table(ring_weights) -> np.ndarray:
    """R(I)'s value by dilation step (float32): 1 on obstacles, the ring
    weights, then 0 beyond the last ring."""
    return np.concatenate([[1.0], ring_weights, [0.0]]).astype(np.float32)


@njit(cache=True, nogil=True)
def _squared_distance_1d(f, out, hull_at, hull_from):
    """Felzenszwalb & Huttenlocher's lower envelope of parabolas: ``out[q] =
    min_p (q - p)^2 + f[p]`` in O(n). ``f`` may hold inf (no site)."""
    n = f.shape[0]
    k = -1
    for q in range(n):
        if f[q] == np.inf:
            continue
        if k < 0:
            k = 0
            hull_at[0] = q
            hull_from[0] = -np.inf
            continue
        while True:
            p = hull_at[k]
            s = ((f[q] + q * q) - (f[p] + p * p)) / (2.0 * (q - p))
            if s <= hull_from[k]:
                k -= 1
                if k < 0:
                    break
            else:
                break
        k += 1
        hull_at[k] = q
        hull_from[k] = -np.inf if k == 0 else s
    if k < 0:
        for q in range(n):
            out[q] = np.inf
        return
    j = 0
    for q in range(n):
        while j < k and hull_from[j + 1] < q:
            j += 1
        p = hull_at[j]
        out[q] = (q - p) * (q - p) + f[p]


@njit(cache=True, nogil=True)
def _distance_kernel(occupancy):
    height, width = occupancy.shape
    squared = np.empty((height, width), dtype=np.float64)
    n = max(height, width)
    f = np.empty(n, dtype=np.float64)
    out = np.empty(n, dtype=np.float64)
    hull_at = np.empty(n, dtype=np.int64)
    hull_from = np.empty(n, dtype=np.float64)
    for x in range(width):  # columns: distance to the nearest obstacle in the column
        for y in range(height):
            f[y] = 0.0 if occupancy[y, x] != 0 else np.inf
        _squared_distance_1d(f[:height], out[:height], hull_at, hull_from)
        for y in range(height):
            squared[y, x] = out[y]
    for y in range(height):  # rows: combine the columns
        for x in range(width):
            f[x] = squared[y, x]
        _squared_distance_1d(f[:width], out[:width], hull_at, hull_from)
        for x in range(width):  # (a loop rather than np.sqrt, whose compiled ufunc costs a cold start 0.3 s)
            squared[y, x] = math.sqrt(out[x])
    return squared


def obstacle_distance(occupancy: np.ndarray, *, border: str = "free") -> np.ndarray:
    """Exact Euclidean distance (in cells) from each cell to the nearest
    obstacle cell: 0 on obstacles, ``inf`` everywhere if there is none (with
    ``border="obstacle"`` the cells just outside the map count too).

    >>> obstacle_distance(np.array([[1, 0, 0], [0, 0, 0]]))
    array([[0.        , 1.        , 2.        ],
           [1.        , 1.41421356, 2.23606798]])
    """
    return distance_field(validate_occupancy(occupancy), walled=check_border(border))


def distance_field(occupancy: np.ndarray, *, walled: bool = False) -> np.ndarray:
    """:func:`obstacle_distance` of a map already checked (0/1, 2-D);
    ``walled``: the cells just outside the map are obstacles."""
    if walled:
        return np.ascontiguousarray(_distance_kernel(with_border(occupancy))[1:-1, 1:-1])
    return _distance_kernel(occupancy)


def geometric_prob_map(occupancy: np.ndarray, *, radius: float = DEFAULT_CLEARANCE_RADIUS,
                       distance: np.ndarray | None = None, border: str = "free") -> np.ndarray:
    """The analytic obstacle-proximity map ("Improved A* with obstacle
    proximity" in the paper's Table 3): ``P = clip(1 - d / radius, 0, 1)``
    with d the Euclidean obstacle distance, so 1 on obstacles and 0 at
    ``radius`` cells or more from any obstacle. float64 in [0, 1].

    ``distance`` may pass a precomputed :func:`obstacle_distance` (of the
    same ``border``).
    """
    if not radius > 0:
        raise ValueError(f"radius must be > 0, got {radius!r}")
    d = obstacle_distance(occupancy, border=border) if distance is None else distance
    prob = d / radius  # then in place: one array a cell, not three, on a big map
    np.subtract(1.0, prob, out=prob)
    return np.clip(prob, 0.0, 1.0, out=prob)


@njit(cache=True, nogil=True)
def _cost_stack_kernel(maps, geometric, border_obstacle, radius, ring_table):
    """:func:`geometric_prob_map` (``geometric``) or :func:`proximity_target`
    (8-connected rings; ``ring_table`` = 1, the ring weights, 0) of every map
    of an (N, H, W) stack, float64, in one compiled call that releases the
    GIL; a map whose values are not all 0 or 1 gets zeros. The same steps as
    the one-map functions, value for value (a test holds them together)."""
    n, height, width = maps.shape
    pad = 1 if border_obstacle else 0  # the ring of obstacles of with_border
    occupancy = np.ones((height + 2 * pad, width + 2 * pad), dtype=np.uint8)
    max_steps = ring_table.shape[0] - 2
    out = np.zeros((n, height, width))
    for i in range(n):
        bad = False
        for y in range(height):
            for x in range(width):
                value = maps[i, y, x]
                bad |= (value != 0) & (value != 1)
                occupancy[y + pad, x + pad] = value != 0
        if bad:
            continue
        if geometric:
            distance = _distance_kernel(occupancy)
            for y in range(height):
                for x in range(width):
                    out[i, y, x] = min(max(1.0 - distance[y + pad, x + pad] / radius, 0.0), 1.0)
        else:
            steps = _dilation_steps(occupancy, 8, max_steps)
            for y in range(height):
                for x in range(width):
                    out[i, y, x] = ring_table[min(steps[y + pad, x + pad], max_steps + 1)]
    return out


def cost_stack(maps: np.ndarray, kind: str, *, border: str = "free") -> np.ndarray:
    """The geometric P (``kind="geometric"``) or R(I) (``"target"``) of every
    map of an (N, H, W) stack, with the default radius and ring weights:
    equal to :func:`geometric_prob_map` and :func:`proximity_target` (as
    float64) map by map, in one compiled call (``vikpath.plan_many`` runs
    chunks of a stack on threads with it). A map that is not 0/1 gets zeros."""
    return _cost_stack_kernel(np.ascontiguousarray(maps), kind == "geometric", check_border(border),
                              DEFAULT_CLEARANCE_RADIUS, _ring_table(DEFAULT_RING_WEIGHTS).astype(np.float64))
