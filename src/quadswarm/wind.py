"""Wind: a constant wind and Dryden turbulence (MIL-F-8785C), seen by the vehicles' drag.

The wind enters every vehicle through the bus signal ``plan.wind`` (m/s, per agent): paper 000's
translational drag ``K_i (v_i - w_i)`` (eq. (3) with the air-relative velocity) and the rigid body's
drag on ``u = v - w`` (its sphere-drag option and the parasitic drag ``parasitic_drag``; a rigid body
with neither feels no wind).  ``plan.wind`` is the constant ``wind.velocity`` plus, with
``wind.turbulence``, a Dryden gust per agent (docs/robustness.md):

* the longitudinal (along the horizontal mean wind), lateral and vertical gust components are the
  outputs of the MIL-F-8785C forming filters driven by unit white noise, with one-sided spectra
  (per rad/s, ``integral_0^inf Phi = sigma^2``)::

      Phi_u(w) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u w / V)^2)
      Phi_v(w) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v w / V)^2) / (1 + (L_v w / V)^2)^2     (and w alike)

  ``V`` the airspeed (default the mean wind speed), ``L`` the scale lengths, ``sigma`` the intensities:
  given, or from the low-altitude model of MIL-F-8785C for a wind speed ``W20`` at 20 ft and an
  altitude ``h`` (ft inside the formulas): ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2``,
  ``sigma_w = 0.1 W20``, ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``;
* each filter is sampled exactly at the integration steps (the zero-order-hold discretisation of its
  state and noise covariance, Van Loan), starts in its stationary distribution, and the gust is held
  over a step (the RK4 stages of a step see one value);
* the noise is a counter-based normal (quadswarm.counter_rng: ziggurat) of ``(seed, agent, step,
  axis)``, so a run's gusts do not depend on its batch, chunks or threads.  Every agent has its own
  realisation (no spatial correlation between agents).

Constant wind runs on every backend; turbulence on the generated backend (continuous controller).
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field, model_validator

from ._jit import njit_borrowed, njit_inline
from .config import NonNegFloat, PositiveFloat, Strict, Vec3
from .counter_rng import normal

__all__ = ["WindConfig", "DrydenConfig", "dryden_parameters", "turbulence_row", "N_TURB", "turbulence_step",
           "turbulence_init", "dryden_psd"]

# turbulence row: per axis (u, v, w) Ad (4), Ld lower Cholesky of Qd (3), C (2), P0 lower Cholesky (3);
# then the unit vectors of the u and v axes (world frame, 3 each), the on flag
T_AXIS = 12
T_EU = 3 * T_AXIS
T_EV = T_EU + 3
T_ON = T_EV + 3
N_TURB = T_ON + 1
_FT = 0.3048


class DrydenConfig(Strict):
    """Dryden turbulence: MIL-F-8785C low altitude from ``w20_m_s`` and ``altitude_m``, or explicit
    ``sigma_m_s`` and ``length_m`` (u, v, w); ``airspeed_m_s`` default: the mean wind speed."""

    w20_m_s: NonNegFloat | None = None
    altitude_m: Annotated[float, Field(gt=0, le=304.8, allow_inf_nan=False)] = 10.0
    sigma_m_s: tuple[NonNegFloat, NonNegFloat, NonNegFloat] | None = None
    length_m: tuple[PositiveFloat, PositiveFloat, PositiveFloat] | None = None
    airspeed_m_s: PositiveFloat | None = None
    seed: Annotated[int, Field(ge=0, lt=2**62)] = 0

    @model_validator(mode="after")
    def _source(self) -> DrydenConfig:
        if (self.w20_m_s is None) == (self.sigma_m_s is None):
            raise ValueError("w20_m_s: give either w20_m_s (MIL-F-8785C low altitude) or sigma_m_s")
        return self

    def intensities(self) -> tuple[np.ndarray, np.ndarray]:
        """``(sigma (3,) m/s, L (3,) m)`` of the u, v, w components (module docstring)."""
        h = self.altitude_m / _FT
        if self.sigma_m_s is not None:
            sig = np.asarray(self.sigma_m_s, float)
        else:
            sw = 0.1 * self.w20_m_s
            su = sw / (0.177 + 0.000823 * h) ** 0.4
            sig = np.array([su, su, sw])
        if self.length_m is not None:
            L = np.asarray(self.length_m, float)
        else:
            lu = h / (0.177 + 0.000823 * h) ** 1.2 * _FT
            L = np.array([lu, lu, self.altitude_m])
        return sig, L


class WindConfig(Strict):
    """The wind the vehicles fly in (module docstring)."""

    velocity: Vec3 = (0.0, 0.0, 0.0)          # m/s, world frame
    turbulence: DrydenConfig | None = None


def dryden_psd(omega: np.ndarray, sigma: float, L: float, V: float, axis: str) -> np.ndarray:
    """The one-sided Dryden spectrum (m^2/s^2 per rad/s) of component ``axis`` (``"u"``, ``"v"``, ``"w"``)."""
    x = L * np.asarray(omega, float) / V
    if axis == "u":
        return sigma ** 2 * 2.0 * L / (math.pi * V) / (1.0 + x * x)
    return sigma ** 2 * L / (math.pi * V) * (1.0 + 3.0 * x * x) / (1.0 + x * x) ** 2


def _filter(sigma: float, L: float, V: float, axis: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous forming filter ``(A, B, C)`` of one component, driven by unit white noise (PSD 1)."""
    T = L / V
    if axis == "u":
        return (np.array([[-1.0 / T, 0.0], [0.0, -1.0]]), np.array([1.0, 0.0]),
                np.array([sigma * math.sqrt(2.0 * T) / T, 0.0]))
    k = sigma * math.sqrt(T)
    return (np.array([[0.0, 1.0], [-1.0 / T ** 2, -2.0 / T]]), np.array([0.0, 1.0]),
            np.array([k / T ** 2, k * math.sqrt(3.0) / T]))


def _chol2(M: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor of a 2x2 covariance that may be singular (the u filter's unused state)."""
    a = math.sqrt(max(M[0, 0], 0.0))
    b = M[1, 0] / a if a > 0 else 0.0
    c = math.sqrt(max(M[1, 1] - b * b, 0.0))
    return np.array([[a, 0.0], [b, c]])


def dryden_parameters(cfg: DrydenConfig, mean_wind: np.ndarray, dt: float) -> np.ndarray:
    """The turbulence row ``(N_TURB,)``: each component's exact discretisation at step ``dt``."""
    from scipy.linalg import expm, solve_continuous_lyapunov

    from .errors import ConfigError
    sig, L = cfg.intensities()
    w = np.asarray(mean_wind, float)
    V = cfg.airspeed_m_s if cfg.airspeed_m_s is not None else float(np.linalg.norm(w))
    if V <= 0.0:
        raise ConfigError("wind.turbulence.airspeed_m_s", "turbulence needs an airspeed: set it, or a nonzero "
                          "wind.velocity")
    row = np.zeros(N_TURB)
    for a, axis in enumerate("uvw"):
        A, B, C = _filter(float(sig[a]), float(L[a]), V, axis)
        # Van Loan: expm([[-A, B B^T], [0, A^T]] dt) gives Ad and Qd = int_0^dt e^{A s} B B^T e^{A^T s} ds
        M = np.zeros((4, 4))
        M[:2, :2] = -A
        M[:2, 2:] = np.outer(B, B)
        M[2:, 2:] = A.T
        E = expm(M * dt)
        Ad = E[2:, 2:].T
        Qd = Ad @ E[:2, 2:]
        Qd = 0.5 * (Qd + Qd.T)
        P = solve_continuous_lyapunov(A, -np.outer(B, B))
        Lq, Lp = _chol2(Qd), _chol2(0.5 * (P + P.T))
        o = a * T_AXIS
        row[o:o + 4] = Ad.ravel()
        row[o + 4:o + 7] = (Lq[0, 0], Lq[1, 0], Lq[1, 1])
        row[o + 7:o + 9] = C
        row[o + 9:o + 12] = (Lp[0, 0], Lp[1, 0], Lp[1, 1])
    h = np.array([w[0], w[1], 0.0])
    eu = h / np.linalg.norm(h) if np.linalg.norm(h) > 0 else np.array([1.0, 0.0, 0.0])
    row[T_EU:T_EU + 3] = eu
    row[T_EV:T_EV + 3] = (-eu[1], eu[0], 0.0)
    row[T_ON] = 1.0
    return row


def turbulence_row(wind: WindConfig | None, dt: float) -> np.ndarray:
    """The turbulence row of a run set (``T_ON = 0`` without turbulence)."""
    if wind is None or wind.turbulence is None:
        return np.zeros(N_TURB)
    return dryden_parameters(wind.turbulence, np.asarray(wind.velocity, float), dt)


@njit_inline
def _normal2(seed, lane_key, step, axis):
    """Two independent standard normals of an axis's filter (quadswarm.counter_rng.normal, salts 16 + 2 axis
    and 17 + 2 axis)."""
    return normal(seed, lane_key, step, 16 + 2 * axis), normal(seed, lane_key, step, 17 + 2 * axis)


@njit_borrowed
def turbulence_init(GS, nl, row, AG, SEED, TB):
    """Each lane's filter states drawn from their stationary distribution (step index -1)."""
    for q in range(nl):
        for a in range(3):
            o = a * T_AXIS
            n0, n1 = _normal2(SEED[q], AG[q], -1 + (1 << 40), a)
            GS[(2 * a) * row + q] = TB[o + 9] * n0
            GS[(2 * a + 1) * row + q] = TB[o + 10] * n0 + TB[o + 11] * n1


@njit_borrowed
def turbulence_step(s, PL, GS, nl, row, AG, SEED, TB, WIND0, plan_wind):
    """The gust of global step ``s`` into the ``plan.wind`` rows of ``PL``: ``constant + sum_a (C_a x_a) e_a``,
    then every filter advanced to step ``s + 1`` (``x <- Ad x + Ld n``).  ``GS (6 * row)`` the lanes' filter
    states, ``WIND0 (3 * row)`` the constant wind rows."""
    for q in range(nl):
        g0 = 0.0
        g1 = 0.0
        g2 = 0.0
        for a in range(3):
            o = a * T_AXIS
            x0 = GS[(2 * a) * row + q]
            x1 = GS[(2 * a + 1) * row + q]
            y = TB[o + 7] * x0 + TB[o + 8] * x1
            if a == 0:
                e0, e1, e2 = TB[T_EU], TB[T_EU + 1], TB[T_EU + 2]
            elif a == 1:
                e0, e1, e2 = TB[T_EV], TB[T_EV + 1], TB[T_EV + 2]
            else:
                e0, e1, e2 = 0.0, 0.0, 1.0
            g0 += y * e0
            g1 += y * e1
            g2 += y * e2
            n0, n1 = _normal2(SEED[q], AG[q], s, a)
            GS[(2 * a) * row + q] = TB[o] * x0 + TB[o + 1] * x1 + TB[o + 4] * n0
            GS[(2 * a + 1) * row + q] = TB[o + 2] * x0 + TB[o + 3] * x1 + TB[o + 5] * n0 + TB[o + 6] * n1
        PL[plan_wind * row + q] = WIND0[q] + g0
        PL[(plan_wind + 1) * row + q] = WIND0[row + q] + g1
        PL[(plan_wind + 2) * row + q] = WIND0[2 * row + q] + g2
