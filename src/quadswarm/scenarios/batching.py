"""Editing a scenario's batch: keep some values of an axis, change the number of Monte-Carlo draws.

``restrict(s, protocol=["fixed-time"], range=["(0,2)"])`` keeps, in every block that has the axis,
only the values with those labels; ``with_draws(s, 20)`` sets the draws of every Monte-Carlo block
(0 drops the blocks).  The result is re-validated like any scenario.
"""

from __future__ import annotations

from typing import Any

from ..errors import ConfigError
from .build import _axis_items
from .loader import with_overrides

__all__ = ["restrict", "with_draws", "deterministic_only"]


def _blocks(s) -> list[dict[str, Any]]:
    return [b.model_dump(mode="json") for b in (s.batch or [])]


def restrict(s, **axes: list[str]):
    """``s`` with only the labelled values of the named batch axes.

    In every block that has the axis, the values whose labels are listed are kept (a block left with
    none of them is dropped); a label that no block has is an error naming the axis.
    """
    seen: dict[str, set[str]] = {}
    for b in s.batch or []:
        for ax in b.axes:
            seen.setdefault(ax.name, set()).update(lab for lab, _ in _axis_items(ax))
    unknown = set(axes) - set(seen)
    if unknown:
        raise ConfigError("batch", f"no axis named {sorted(unknown)}; axes: {sorted(seen)}")
    for name, keep in axes.items():
        missing = [str(k) for k in keep if str(k) not in seen[name]]
        if missing:
            raise ConfigError(f"batch axis {name}", f"has no value labelled {missing}; it has {sorted(seen[name])}")
    blocks = []
    for bm, b in zip(_blocks(s), s.batch or [], strict=True):
        empty = False
        for am, ax in zip(bm["axes"], b.axes, strict=True):
            if ax.name not in axes:
                continue
            keep = [str(v) for v in axes[ax.name]]
            labels = [lab for lab, _ in _axis_items(ax)]
            if isinstance(ax.values, dict):
                am["values"] = {k: v for k, v in am["values"].items() if str(k) in keep}
            else:
                idx = [i for i, lab in enumerate(labels) if lab in keep]
                am["values"] = [am["values"][i] for i in idx]
                if am.get("labels") is not None:
                    am["labels"] = [am["labels"][i] for i in idx]
            empty = empty or not am["values"]
        if not empty:
            blocks.append(bm)
    if not blocks:
        raise ConfigError("batch", "the restriction leaves no run")
    return with_overrides(s, {"batch": blocks})


def with_draws(s, draws: int):
    """``s`` with ``draws`` Monte-Carlo draws in every block that has draws (0: those blocks are dropped)."""
    blocks = []
    for b in _blocks(s):
        if b.get("draws") is not None:
            if int(draws) == 0:
                continue
            b["draws"]["count"] = int(draws)
        blocks.append(b)
    return with_overrides(s, {"batch": blocks})


def deterministic_only(s):
    """``s`` without its Monte-Carlo blocks."""
    return with_draws(s, 0)
