"""Colours shared by the visual exports (Rerun, animation), so an agent looks the same in both."""

from __future__ import annotations

import numpy as np

__all__ = ["agent_colors"]


def agent_colors(n: int) -> np.ndarray:
    """RGBA ``(n, 4)`` uint8 per agent: the leader red, the followers from matplotlib's tab10 (without red)."""
    from matplotlib import colormaps
    tab = colormaps["tab10"].colors
    follow = [c for k, c in enumerate(tab) if k != 3]
    rgb = [(0.84, 0.15, 0.16)] + [follow[(i - 1) % len(follow)] for i in range(1, n)]
    return (np.column_stack([np.asarray(rgb), np.ones(n)]) * 255).round().astype(np.uint8)
