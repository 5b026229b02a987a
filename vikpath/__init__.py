"""vikpath: grid path planning that keeps paths away from obstacles and free of
sharp turns (the VikPath paper: a Vision Kansformer obstacle probability map
and an obstacle- and smoothness-aware weighted A*).

>>> import numpy as np, vikpath
>>> occupancy = np.zeros((4, 4), dtype=np.uint8)  # 1 = obstacle
>>> vikpath.plan(occupancy, (0, 0), (3, 0)).path.tolist()
[[0, 0], [1, 0], [2, 0], [3, 0]]

The planner is imported on first use, so ``import vikpath`` stays cheap.
"""

from .core.version import __version__

__all__ = ["plan", "plan_many", "Planner", "PlanResult", "MapPlanner", "InputError",  # noqa: F822 (__getattr__)
           "__version__"]


def __getattr__(name):
    if name in ("plan", "plan_many", "Planner", "PlanResult"):
        from .planning import api  # puts the four on this package (api._register_on_package)
        return getattr(api, name)
    if name == "MapPlanner":  # a map file, as `vikpath plan` reads it (commands layer: files, ROS maps)
        from .commands.map_planner import MapPlanner
        return MapPlanner
    if name == "InputError":
        from .core.errors import InputError
        return InputError
    raise AttributeError(f"module 'vikpath' has no attribute {name!r}")
