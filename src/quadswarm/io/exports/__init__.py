"""Export a result file to other tools: Crazyflie trajectories, ROS 2 bags, Rerun recordings, videos.

============  ==========================  ===============================================
format        output                      module (optional packages: ``quadswarm[export]``)
============  ==========================  ===============================================
crazyflie     directory of CSV + YAML     :mod:`.crazyflie` (numpy, scipy, PyYAML)
mcap          rosbag2 directory (MCAP)    :mod:`.mcap_bag` (``rosbags``)
rerun         ``.rrd`` file               :mod:`.rerun_rrd` (``rerun-sdk``)
mp4, gif      video file                  :mod:`.animation` (matplotlib; ``imageio-ffmpeg``
                                          for mp4, Pillow for gif)
============  ==========================  ===============================================

Every exporter reads the result through :mod:`._result` only, works from the channels the
file has, and writes its output atomically.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from ...errors import ConfigError
from ._files import ExportResult

__all__ = ["FORMATS", "export", "ExportResult", "require_module"]

#: format -> (module, function)
FORMATS: dict[str, tuple[str, str]] = {
    "crazyflie": ("crazyflie", "export_crazyflie"),
    "mcap": ("mcap_bag", "export_mcap"),
    "rerun": ("rerun_rrd", "export_rerun"),
    "mp4": ("animation", "export_animation"),
    "gif": ("animation", "export_animation"),
}

INSTALL_HINT = "pip install 'quadswarm[export]'"


def require_module(module: str, package: str, what: str, field: str = "--format") -> Any:
    """Import an optional dependency, or ``ConfigError`` (on ``field``) saying what to install."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ConfigError(field, f"{what} needs the optional package {package!r}: {INSTALL_HINT}") from None


def export(result: Any, fmt: str, out: str | Path, **options: Any) -> ExportResult:
    """Export a result (a path or an :class:`xarray.Dataset`) as ``fmt`` to ``out``.

    ``options`` are passed to the format's exporter (``run``, and e.g. ``tolerance`` for
    ``crazyflie`` or ``fps`` for ``mp4``); see the modules for each.
    """
    if fmt not in FORMATS:
        raise ConfigError("--format", f"unknown format {fmt!r}; choose from {', '.join(FORMATS)}")
    from . import _result
    ds = _result.load(result) if isinstance(result, str | Path) else result
    mod_name, fn_name = FORMATS[fmt]
    mod = importlib.import_module(f"{__name__}.{mod_name}")
    fn = getattr(mod, fn_name)
    if fmt in ("mp4", "gif"):
        options["fmt"] = fmt
    return fn(ds, out, **options)
