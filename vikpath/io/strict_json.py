"""JSON that every parser reads: strict RFC 8259, never ``NaN`` or ``Infinity``.

Python's :func:`json.dumps` writes a float NaN or infinity as the bare words
``NaN`` and ``Infinity``, which are not JSON (``jq``, JavaScript and Go
refuse them). Every JSON document vikpath prints or writes goes through
:func:`dumps`, where such a number is ``null``, as it is in the planner's own
results (:meth:`vikpath.planning.result.PlanResult.to_dict`).

>>> dumps({"cost": float("inf"), "values": [1.0, float("nan")]})
'{"cost": null, "values": [1.0, null]}'
"""

from __future__ import annotations

import json
import math

import numpy as np


def finite(value):
    """``value`` with every non-finite float (at any depth) replaced by None,
    and numpy scalars and arrays as Python numbers and lists."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: finite(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(item) for item in value]
    if isinstance(value, np.ndarray):
        return finite(value.tolist())
    if isinstance(value, np.generic):
        return finite(value.item())
    return value


def dumps(value, **options) -> str:
    """:func:`json.dumps` of ``value`` made :func:`finite`; anything else
    json cannot write is written as its ``str`` (paths, say)."""
    options.setdefault("default", str)
    return json.dumps(finite(value), allow_nan=False, **options)
