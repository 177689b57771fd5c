"""Atomic outputs for the exporters: complete files or directories, never half-written ones.

Like :func:`quadswarm.io.results.atomic_write`, but the temporary keeps the final suffix
(video writers and Pillow choose the container from it) and a directory (a rosbag2 bag)
can be produced the same way.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["atomic_file", "atomic_dir", "ExportResult"]


def atomic_file(path: str | Path, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp)`` with a temporary in ``path``'s directory, then rename it to ``path``.

    The temporary is ``.NAME.XXXX.SUFFIX`` (same suffix as ``path``); it is removed if the
    writer raises (or is interrupted).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix or ".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        writer(tmp_path)
        os.chmod(tmp_path, 0o666 & ~_umask())   # mkstemp makes it private; give the usual mode
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_dir(path: str | Path, writer: Callable[[Path], None], *, replaceable: Callable[[Path], bool]) -> Path:
    """Call ``writer(tmp)`` with a not-yet-existing temporary directory beside ``path``, then move it there.

    An existing ``path`` is replaced only if ``replaceable(path)`` says it is an earlier output
    of the same kind (it is moved aside first and deleted after the swap); otherwise
    :class:`FileExistsError` is raised before anything is written.
    """
    path = Path(path)
    if path.exists() and not (path.is_dir() and replaceable(path)):
        raise FileExistsError(str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    holder = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    tmp = holder / path.name          # the writer creates this directory itself
    old = None
    try:
        writer(tmp)
        if path.exists():
            old = holder / (path.name + ".old")
            os.replace(path, old)
        os.replace(tmp, path)
    except BaseException:
        if old is not None and old.exists() and not path.exists():
            os.replace(old, path)     # put the earlier output back
        raise
    finally:
        shutil.rmtree(holder, ignore_errors=True)
    return path


@dataclass(frozen=True)
class ExportResult:
    """What an exporter wrote: the paths (files or directories) and one-line notes for the user."""

    paths: list[Path]
    notes: list[str] = field(default_factory=list)
