"""Plain JSON values from results: the one conversion every JSON output of slumplab uses.

JSON has no NaN or infinity and the :mod:`json` module knows no numpy types, while results
hold numpy scalars and arrays and NaN for "no value".  :func:`json_ready` turns them into
what ``json.dumps(..., allow_nan=False)`` writes: numbers, None for a missing value.
"""

from __future__ import annotations

import math

import numpy as np


def json_ready(obj):
    """A copy of ``obj`` that :func:`json.dumps` writes as standard JSON.

    Dicts (keys as strings), lists and tuples (as lists) are copied element by element;
    numpy scalars become Python numbers and bools, numpy arrays nested lists; a float that
    is NaN or infinite becomes None.  Anything else is returned as it is.
    """
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, np.generic):
        return json_ready(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


__all__ = ["json_ready"]
