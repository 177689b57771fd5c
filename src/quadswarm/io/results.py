"""Result files: one NetCDF-4 file per run set, written atomically.

A result is written to a temporary file in the target directory and renamed over the
final name only when complete, so a crash or Ctrl-C never leaves a partial ``result.nc``.
``metrics.json`` is written the same way.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

__all__ = ["write_result", "read_result", "write_json", "atomic_write"]


def atomic_write(path: str | Path, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp_path)`` and rename ``tmp_path`` to ``path`` only if it succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        writer(tmp_path)
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path


def write_result(ds: xr.Dataset, path: str | Path, *, compress: bool = True) -> Path:
    """Write a result dataset to ``path`` (NetCDF-4 via h5netcdf), atomically."""
    enc: dict[str, dict[str, Any]] = {}
    if compress:
        for name, var in ds.data_vars.items():
            if var.ndim >= 3 and np.issubdtype(var.dtype, np.floating):
                enc[name] = {"zlib": True, "complevel": 1}

    def _w(tmp: Path) -> None:
        ds.to_netcdf(tmp, engine="h5netcdf", encoding=enc)

    return atomic_write(path, _w)


def read_result(path: str | Path) -> xr.Dataset:
    """Open a result file written by :func:`write_result` (loaded into memory)."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def write_json(obj: Any, path: str | Path, *, keep_nonfinite: bool = False) -> Path:
    """Write ``obj`` as pretty JSON, atomically.

    Non-finite floats become ``null`` (standard JSON), or with ``keep_nonfinite`` stay
    ``Infinity``/``NaN`` (Python's JSON extension; for internal files that are read back).
    """
    def clean(o: Any) -> Any:
        if isinstance(o, dict):
            return {str(k): clean(v) for k, v in o.items()}
        if isinstance(o, list | tuple):
            return [clean(v) for v in o]
        if isinstance(o, np.generic):
            o = o.item()
        if isinstance(o, float) and not np.isfinite(o) and not keep_nonfinite:
            return None
        return o

    text = json.dumps(clean(obj), indent=2)
    return atomic_write(path, lambda tmp: tmp.write_text(text + "\n"))
