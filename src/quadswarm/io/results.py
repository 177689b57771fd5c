"""Result files: one NetCDF-4 file per run set, written atomically.

A result is written to a temporary file in the target directory and renamed over the
final name only when complete, so a crash or Ctrl-C never leaves a partial ``result.nc``.
``metrics.json`` is written the same way, as standard JSON in which ``"inf"`` (not converged)
and ``null`` (NaN, undefined) differ (:mod:`quadswarm.io.jsonfmt`).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .jsonfmt import dumps, read_json

__all__ = ["write_result", "read_result", "write_json", "read_json", "atomic_write"]


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp_path)`` and rename ``tmp_path`` to ``path`` only if it succeeds.

    The file gets the permissions of a file created with ``open`` (``0o666`` less the umask), not the
    owner-only mode of the temporary file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        writer(tmp_path)
        os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path


def write_result(ds: xr.Dataset, path: str | Path, *, compress: bool = True) -> Path:
    """Write a result dataset to ``path`` (NetCDF-4 via h5netcdf), atomically.

    ``compress``: the time series (floating variables of 3 or more dimensions) with HDF5's byte shuffle and
    zlib level 1, both standard netCDF-4 filters.  The shuffle groups the floats' bytes by significance
    before deflating: paper 000's Table-2 batch (211 MB with zlib alone) wrote in 6.8 s instead of 10.2 s
    and took 175 MB (2026-12-21)."""
    enc: dict[str, dict[str, Any]] = {}
    if compress:
        for name, var in ds.data_vars.items():
            if var.ndim >= 3 and np.issubdtype(var.dtype, np.floating):
                enc[name] = {"zlib": True, "complevel": 1, "shuffle": True}

    def _w(tmp: Path) -> None:
        ds.to_netcdf(tmp, engine="h5netcdf", encoding=enc)

    return atomic_write(path, _w)


def read_result(path: str | Path) -> xr.Dataset:
    """Open a result file written by :func:`write_result` (loaded into memory)."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def write_json(obj: Any, path: str | Path) -> Path:
    """Write ``obj`` as pretty standard JSON, atomically.

    ``+inf`` (e.g. not converged) is written as the string ``"inf"``, ``-inf`` as ``"-inf"``,
    NaN (undefined) as ``null`` (:mod:`quadswarm.io.jsonfmt`); read it back with
    :func:`quadswarm.io.jsonfmt.read_json`.
    """
    text = dumps(obj, indent=2)
    return atomic_write(path, lambda tmp: tmp.write_text(text + "\n", encoding="utf-8"))
