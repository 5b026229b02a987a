"""Independent reference implementations the tests compare against.

Nothing here imports vikpath's kernels: plain Python/numpy and scipy only.
"""

import math
from collections import deque

from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

FOUR = [(1, 0), (0, 1), (-1, 0), (0, -1)]
EIGHT = FOUR + [(1, 1), (-1, 1), (-1, -1), (1, -1)]


def moves(connectivity):
    return FOUR if connectivity == 4 else EIGHT


def allowed(occupancy, x, y, dx, dy):
    """A move from (x, y) by (dx, dy): in the map, onto a free cell, and for a
    diagonal with both orthogonal side cells free."""
    h, w = occupancy.shape
    nx, ny = x + dx, y + dy
    if not (0 <= nx < w and 0 <= ny < h) or occupancy[ny, nx]:
        return False
    if dx and dy and (occupancy[y, x + dx] or occupancy[y + dy, x]):
        return False
    return True


def reachable(occupancy, start, goal, connectivity):
    """Breadth-first search over the same move rules."""
    seen = {start}
    frontier = [start]
    while frontier:
        nxt = []
        for x, y in frontier:
            if (x, y) == goal:
                return True
            for dx, dy in moves(connectivity):
                if allowed(occupancy, x, y, dx, dy) and (x + dx, y + dy) not in seen:
                    seen.add((x + dx, y + dy))
                    nxt.append((x + dx, y + dy))
        frontier = nxt
    return False


def bfs_length(occupancy, start, goal):
    """Shortest 4-connected path length (steps), or None when unreachable."""
    h, w = occupancy.shape
    seen = {start: 0}
    queue = deque([start])
    while queue:
        x, y = queue.popleft()
        if (x, y) == goal:
            return seen[(x, y)]
        for dx, dy in ((1, 0), (0, 1), (-1, 0), (0, -1)):
            nx, ny = x + dx, y + dy
            if 0 <= nx < w and 0 <= ny < h and not occupancy[ny, nx] and (nx, ny) not in seen:
                seen[(nx, ny)] = seen[(x, y)] + 1
                queue.append((nx, ny))
    return None


def turn_angle(a, b):
    """The angle between moves a and b: the paper's arccos(cos), written as
    atan2(|cross|, dot), which is exactly 0 for a straight diagonal (arccos
    of the rounded cosine gives 2e-8 there)."""
    return math.atan2(abs(a[0] * b[1] - a[1] * b[0]), a[0] * b[0] + a[1] * b[1])


def optimal_cost(occupancy, prob_map, start, goal, *, w_o, w_s, connectivity):
    """Dijkstra (scipy) over the explicit (incoming move, cell) state graph of
    the paper's cost; inf when the goal is unreachable."""
    h, w = occupancy.shape
    dirs = moves(connectivity)
    n_dirs = len(dirs)
    start_node = h * w * n_dirs

    def node(x, y, d):
        return (y * w + x) * n_dirs + d

    rows, cols, vals = [], [], []

    def successors(x, y, incoming):
        for d, (dx, dy) in enumerate(dirs):
            if not allowed(occupancy, x, y, dx, dy):
                continue
            cost = math.hypot(dx, dy) + w_o * prob_map[y + dy, x + dx]
            if incoming is not None:
                cost += w_s * turn_angle(dirs[incoming], (dx, dy))
            yield node(x + dx, y + dy, d), cost

    for nbr, cost in successors(*start, None):
        rows.append(start_node); cols.append(nbr); vals.append(cost)
    for y in range(h):
        for x in range(w):
            if occupancy[y, x]:
                continue
            for d in range(n_dirs):
                for nbr, cost in successors(x, y, d):
                    rows.append(node(x, y, d)); cols.append(nbr); vals.append(cost)
    if start == goal:
        return 0.0
    n = start_node + 1
    graph = coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()
    dist = dijkstra(graph, indices=start_node)
    gx, gy = goal
    return float(min(dist[node(gx, gy, d)] for d in range(n_dirs)))


def path_cost(path, prob_map, *, w_o, w_s):
    """The paper's cost of a given path (list of (x, y))."""
    total = 0.0
    for i in range(1, len(path)):
        (x0, y0), (x1, y1) = path[i - 1], path[i]
        total += math.hypot(x1 - x0, y1 - y0) + w_o * prob_map[y1, x1]
        if i >= 2:
            px, py = path[i - 2]
            total += w_s * turn_angle((x0 - px, y0 - py), (x1 - x0, y1 - y0))
    return total


def euclidean_distance(occupancy):
    """scipy's exact Euclidean distance to the nearest obstacle."""
    return ndimage.distance_transform_edt(occupancy == 0)
