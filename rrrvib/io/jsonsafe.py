"""Plain Python values for ``json.dumps``: the one rule every artifact's JSON text follows."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["json_safe"]


def json_safe(x):
    """``x`` with numpy scalars and arrays converted to Python numbers and lists.

    Non-finite floats (a margin without a crossing, a value not judged) become ``None``
    (JSON ``null``, since JSON has no NaN or infinity). Dicts get ``str`` keys; an object with
    an ``as_dict()`` method is replaced by that dict; any other object by its ``str``.
    """
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, np.ndarray):
        return [json_safe(v) for v in x.tolist()]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, str) or x is None:
        return x
    if hasattr(x, "as_dict"):
        return json_safe(x.as_dict())
    return str(x)
