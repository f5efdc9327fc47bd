"""One JSON sanitiser for every file the package writes (results, summaries, models, fit reports)."""

from __future__ import annotations

import math
from pathlib import PurePath
from typing import Any

import numpy as np

__all__ = ["to_jsonable"]


def to_jsonable(obj: Any, *, nan_as_null: bool = True) -> Any:
    """A copy of ``obj`` that :func:`json.dumps` writes: dict keys as strings, tuples as lists, NumPy
    arrays and scalars as Python values, paths as POSIX strings.

    ``nan_as_null`` writes non-finite floats as ``null`` (strict JSON, for the files people and other
    tools read); without it they stay floats (``NaN``, which :func:`json.loads` reads back: model
    files, whose state must round-trip). Other objects are returned as they are.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v, nan_as_null=nan_as_null) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v, nan_as_null=nan_as_null) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), nan_as_null=nan_as_null)
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, PurePath):
        return obj.as_posix()
    if nan_as_null and isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
