"""Shared figure style: colours per agent and per protocol, figure creation and saving.

Figures are built on :class:`matplotlib.figure.Figure` directly (no :mod:`matplotlib.pyplot`,
no global state, no GUI backend): saving a PNG goes through the Agg renderer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

__all__ = ["LEADER_COLOR", "FOLLOWER_COLORS", "PAIR_COLORS", "PROTOCOL_COLORS", "PROTOCOL_LABELS",
           "PRESET_ALPHA", "agent_color", "pair_color", "protocol_color", "protocol_label",
           "new_figure", "save_figure", "fix_layout", "finite_or_nan"]

#: The virtual leader is always drawn in red.
LEADER_COLOR = "#d62728"
#: Followers 1, 2, 3, ... (tab10 without its red, so no follower is confused with the leader).
FOLLOWER_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
#: Monitored pairs (adjacent distances); distinct from the follower colours.
PAIR_COLORS = ("#17becf", "#bcbd22", "#e377c2", "#7f7f7f", "#8c564b", "#1f77b4")
PROTOCOL_COLORS = {"fixed-time": "#1f77b4", "finite-time": "#ff7f0e", "linear": "#7f7f7f"}
PROTOCOL_LABELS = {"fixed-time": "fixed-time (8), proposed", "finite-time": "finite-time (34)",
                   "linear": "linear baseline"}
#: Face opacity per tracking preset (the colour says the protocol).
PRESET_ALPHA = {"repro": 0.95, "paper-literal": 0.45}
_EXTRA = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf")


def agent_color(i: int) -> str:
    """Colour of agent ``i`` (0 = leader, red; 1.. = followers)."""
    return LEADER_COLOR if i == 0 else FOLLOWER_COLORS[(i - 1) % len(FOLLOWER_COLORS)]


def pair_color(k: int) -> str:
    """Colour of the ``k``-th monitored pair."""
    return PAIR_COLORS[k % len(PAIR_COLORS)]


def protocol_color(p: str) -> str:
    """Colour of a coordination protocol (stable for unknown names too)."""
    if p in PROTOCOL_COLORS:
        return PROTOCOL_COLORS[p]
    return _EXTRA[sum(map(ord, p)) % len(_EXTRA)]


def protocol_label(p: str) -> str:
    """Legend label of a protocol."""
    return PROTOCOL_LABELS.get(p, p)


def new_figure(width: float, height: float) -> Figure:
    """A detached figure (Agg when saved) with constrained layout."""
    return Figure(figsize=(width, height), layout="constrained")


def save_figure(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` as PNG to ``path`` (parent directories created) and return the path.

    The constrained layout is computed once, at the saving resolution, and then fixed: ``savefig`` of a figure
    with a layout engine draws it twice (a layout pass without rendering, then the image), and the engine runs
    in both (the tick and text extents of every axes).  Once: paper 002's 19 figures 5.9 -> 5.0 s, the same
    pixels."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fix_layout(fig, dpi)
    fig.savefig(path, dpi=dpi, format="png")
    return path


def fix_layout(fig: Figure, dpi: float) -> None:
    """Run ``fig``'s layout engine once at ``dpi`` and remove it, so that later draws keep the positions."""
    engine = fig.get_layout_engine()
    if engine is None or not fig.axes:
        return
    keep = fig.dpi
    fig.dpi = dpi
    try:
        engine.execute(fig)
    finally:
        fig.dpi = keep
    fig.set_layout_engine(None)


def finite_or_nan(a) -> np.ndarray:
    """``a`` as a float array with every non-finite value replaced by NaN (gaps in a line)."""
    a = np.array(a, dtype=float)
    a[~np.isfinite(a)] = np.nan
    return a
