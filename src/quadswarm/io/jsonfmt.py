"""Standard-JSON encoding of metrics with non-finite values (``metrics.json``, sweep chunk files).

JSON has no infinity and no NaN, and the two mean different things in a metrics file:

* ``+inf`` -- e.g. a settling time of a run that did **not converge** within the horizon --
  is written as the string ``"inf"`` (``-inf`` as ``"-inf"``);
* ``NaN`` -- an **undefined** value, e.g. the final error of a run that diverged (no finite
  sample) -- is written as ``null``, like a value that does not apply (``None``).

:func:`read_json` (and :func:`decode`) turn ``"inf"`` / ``"-inf"`` back into floats and leave
``null`` as ``None``; :func:`as_float` reads one value of either form as a float (``None`` ->
NaN).  Every file is standard JSON (``json.dumps(..., allow_nan=False)``), readable by any
JSON parser.  Only the exact strings ``"inf"`` and ``"-inf"`` are decoded.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["INF", "NEG_INF", "encode", "decode", "dumps", "read_json", "as_float"]

#: the string a +inf float is written as
INF = "inf"
#: the string a -inf float is written as
NEG_INF = "-inf"


def encode(obj: Any) -> Any:
    """A copy of ``obj`` that :func:`json.dumps` writes as standard JSON.

    Mappings get string keys, tuples and numpy arrays become lists, numpy scalars Python
    scalars; ``+inf`` -> ``"inf"``, ``-inf`` -> ``"-inf"``, ``NaN`` -> ``None`` (``null``).
    """
    if isinstance(obj, dict):
        return {str(k): encode(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    if isinstance(obj, list | tuple):
        return [encode(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        if math.isnan(obj):
            return None
        return INF if obj > 0 else NEG_INF
    return obj


def decode(obj: Any) -> Any:
    """Inverse of :func:`encode` for the infinities: ``"inf"`` -> ``inf``, ``"-inf"`` -> ``-inf``."""
    if isinstance(obj, dict):
        return {k: decode(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [decode(v) for v in obj]
    if obj == INF and isinstance(obj, str):
        return math.inf
    if obj == NEG_INF and isinstance(obj, str):
        return -math.inf
    return obj


def dumps(obj: Any, *, indent: int | None = 2) -> str:
    """Standard-JSON text of ``obj`` (see :func:`encode`)."""
    return json.dumps(encode(obj), indent=indent, allow_nan=False)


def read_json(path: str | Path) -> Any:
    """Read a file written by :func:`quadswarm.io.results.write_json`, infinities decoded."""
    return decode(json.loads(Path(path).read_text(encoding="utf-8")))


def as_float(v: Any) -> float:
    """One metric value as a float, from either form: ``None`` -> NaN, ``"inf"`` -> inf, numbers as-is.

    Raises
    ------
    ValueError
        For any other string (not a metric value).
    """
    if v is None:
        return math.nan
    if isinstance(v, str):
        if v == INF:
            return math.inf
        if v == NEG_INF:
            return -math.inf
        raise ValueError(f"not a metric value: {v!r}")
    return float(v)
