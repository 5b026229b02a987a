"""Plan on a map file from Python as ``vikpath plan`` does: :class:`MapPlanner`.

``vikpath plan map.yaml --world --robot-radius 0.2 --smooth --start X,Y
--goal X,Y`` in Python, with the map and P prepared once for any number of
queries::

    from vikpath import MapPlanner

    robot = MapPlanner("warehouse.yaml", world=True, robot_radius=0.2, cost="geometric")
    route = robot.plan((1.0, 2.5), (6.0, 0.5), smooth=True)   # metres, map frame
    route.path_world          # (N, 2) x, y in metres, the grid path's cell centres
    route.waypoints_world     # (K, 3) x, y, yaw (radians): what a controller follows
    route.to_dict()           # what `vikpath plan` prints as JSON

Any map ``vikpath plan`` reads works (a PNG, a ``.npy``, a MovingAI map, a
map store ``STORE.h5:test/3``); ``world=True`` needs a ROS map (its YAML
gives the resolution and origin). Distances (``robot_radius``,
``clearance``) are metres on a ROS map and cells on any other, as on the
command line; points are metres with ``world=True`` and ``(x, y)`` cells
otherwise. Errors are :class:`~vikpath.core.errors.InputError` with the
messages the command prints.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.defaults import DEFAULT_CONNECTIVITY, DEFAULT_W_H, DEFAULT_W_O, DEFAULT_W_S
from ..planning.planner import Planner
from .plan import PlanMap, PlanReport, answer_on_map, check_options, load_plan_map, make_planner

__all__ = ["MapPlanner"]


class MapPlanner:
    """The map of ``map_spec`` and its :class:`~vikpath.planning.planner.Planner`,
    made once; :meth:`plan` answers queries on them as ``vikpath plan``.

    Parameters
    ----------
    map_spec : str or Path
        A map file as ``vikpath plan`` takes it (``map.yaml``, ``map.png``,
        ``maps.h5:test/0``, ...).
    cost : str
        ``"model"`` (the learned P; ``model`` names the file, default the
        bundled model), ``"geometric"``, ``"target"``, or a P file
        (``P.h5[:SPLIT/INDEX]``, ``P.npy``) as ``--cost`` takes it.
    world : bool
        Points in metres in the map frame (a ROS map only).
    robot_radius, clearance : float, optional
        The robot's radius and where P reaches 0: metres on a ROS map, cells
        on any other map.
    unknown : str, optional
        A ROS map's unknown cells: ``"obstacle"`` (the default), ``"free"``
        or ``"infer"`` (the learned P decides).
    visible : str, optional
        A mask file of the observed cells (maps other than ROS maps).
    w_h, w_o, w_s, connectivity, border, max_memory, invert, threshold
        As the options of the same names of ``vikpath plan``.
    live
        A map you will change (``planner.update``): the learned P's parts
        kept from the start, as :class:`~vikpath.planning.planner.Planner`'s
        ``live`` says.

    Raises
    ------
    InputError
        For a file that cannot be read or an option out of range, with the
        message ``vikpath plan`` gives.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> occupancy = np.zeros((5, 8), dtype=np.uint8); occupancy[0:4, 3] = 1
    >>> np.save(folder / "map.npy", occupancy)
    >>> planner = MapPlanner(folder / "map.npy", cost="geometric")
    >>> route = planner.plan((0, 0), (7, 0), smooth=True)
    >>> route.found, route.result.path[0].tolist(), route.waypoints.points[-1].tolist()
    (True, [0, 0], [7, 0])
    """

    def __init__(self, map_spec: str | Path, *, cost: str = "model", model: str | Path | None = None,
                 world: bool = False, robot_radius: float | None = None, clearance: float | None = None,
                 unknown: str | None = None, visible: str | Path | None = None,
                 w_h: float = DEFAULT_W_H, w_o: float = DEFAULT_W_O, w_s: float = DEFAULT_W_S,
                 connectivity: int = DEFAULT_CONNECTIVITY, border: str = "free", max_memory: int | None = None,
                 invert: bool = False, threshold: int = 128, live: bool = False) -> None:
        map_spec = str(map_spec)
        model = None if model is None else Path(model)
        check_options(cost=cost, model=model, unknown=unknown, border=border)
        plan_map = load_plan_map(map_spec, invert=invert, threshold=threshold, unknown=unknown, world=world,
                                 robot_radius=robot_radius, reach=clearance,
                                 visible=None if visible is None else str(visible), cost=cost)
        planner = make_planner(plan_map, map_spec, cost=cost, model=model, w_h=w_h, w_o=w_o, w_s=w_s,
                               connectivity=connectivity, border=border, max_memory=max_memory, live=live)
        self.map: PlanMap = plan_map
        self.planner: Planner = planner

    @property
    def occupancy(self) -> np.ndarray:
        """The map planned on (1 = obstacle; a ROS map's unknown cells as ``unknown`` reads them)."""
        return self.planner.occupancy

    @property
    def prob_map(self) -> np.ndarray:
        """The P the search uses."""
        return self.planner.prob_map

    def plan(self, start, goal, *, smooth: bool = False, names: tuple[str, str] = ("start", "goal")) -> PlanReport:
        """The route from ``start`` to ``goal`` (metres with ``world``, else
        cells): a :class:`~vikpath.commands.plan.PlanReport` with the grid
        path (``result``), ``path_world`` and, with ``smooth``, the
        waypoints (``waypoints``, ``waypoints_world``). A point off the map,
        on an obstacle or closer to one than the robot radius is an
        :class:`~vikpath.core.errors.InputError` naming it as ``names`` say;
        no path is a report whose ``found`` is False."""
        return answer_on_map(self.map, self.planner, start, goal, smooth=smooth, names=names)
