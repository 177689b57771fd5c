"""The built-in tuning studies: a space file each, and the scenario it searches.

* ``paper-000-headline``: paper 000's claim that the real formation settles in about the same time
  from every initial range (Table 2), searched within Table 1's ranges (docs/tuning.md);
* ``paper-002-gains``: paper 002's gains on the rotor model, fastest formation without saturation.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["BUILTIN_SPACES", "builtin_space_path"]

#: built-in space -> the built-in scenario it searches
BUILTIN_SPACES = {"paper-000-headline": "paper-000-comparison", "paper-002-gains": "paper-002-open"}


def builtin_space_path(name: str) -> Path:
    """The file of a built-in space."""
    return Path(str(resources.files("quadswarm.tuning") / "builtin" / f"{name}.yaml"))
