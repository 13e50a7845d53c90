"""Conversion of results to plain, strict JSON.

JSON has no NaN or Infinity, and dfiglab never writes them: a non-finite float becomes
``null``. Its meaning is "no such value": a quantity that does not exist for this result
(no intersection, hence no frequency; no margin for a case without a principal crossing;
an infinite X/R is written as the string ``"inf"`` by :func:`dfiglab.params.case_to_dict`
before it gets here). Arrays become lists, numpy scalars Python numbers, complex numbers
``[real, imag]``.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__ = ["to_jsonable", "dumps_strict"]


def to_jsonable(obj: Any) -> Any:
    """Plain JSON types; NaN and +-inf become None (``null``)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (complex, np.complexfloating)):
        return to_jsonable([obj.real, obj.imag])
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def dumps_strict(obj: Any, **kwargs: Any) -> str:
    """``json.dumps(to_jsonable(obj), allow_nan=False)``: raises rather than write NaN."""
    return json.dumps(to_jsonable(obj), allow_nan=False, **kwargs)
