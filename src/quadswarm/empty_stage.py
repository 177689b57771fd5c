"""The empty stage law: a stage that reads, writes and owns nothing.

``attitude_law: {law: none}`` and ``actuation: {model: none}`` (registered in
:mod:`quadswarm.control.attitude_laws` and :mod:`quadswarm.vehicles.actuators`) use it for a vehicle that needs
neither stage: the point mass (:mod:`quadswarm.vehicles.point_mass`) flies the position law's acceleration.
"""

from __future__ import annotations

from ._jit import njit, njit_inline

__all__ = ["empty_t", "empty_lane"]


@njit_inline
def empty_t():
    """No inputs, no outputs (lane form)."""
    return ()


@njit
def empty_lane(i, t, x, dx, sg, par, s0, indptr, indices, weights, vp, wk):
    """Nothing to evaluate."""
    return
