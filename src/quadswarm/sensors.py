"""Sensor noise and bias: the position and attitude laws see a measured state, not the true one.

With a ``sensors`` section, the state that the position law and the attitude law of every follower
read is the vehicle's measurement (docs/robustness.md)::

    p_meas = p + b_p + n_p,     v_meas = v + b_v + n_v,     attitude_meas = attitude (+) (b_a + n_a)

with white Gaussian noise ``n`` (standard deviations ``position_noise_m``, ``velocity_noise_m_s``,
``attitude_noise_rad`` per axis, a new sample every integration step, held over the step's RK4 stages)
and a constant bias ``b`` per agent and axis drawn once, ``N(0, bias^2)``.  The attitude error is added
by the vehicle: to the Euler angles (paper 000's vehicle) or as a rotation ``R Exp(delta)`` of the body
frame (the rigid body, Rodrigues' formula).  The dynamics, the coordinating layer's virtual states and
the states the neighbours exchange stay true (the exchanged states can be delayed and lost by the
``network`` instead).  The random numbers are counter-based normals (quadswarm.counter_rng: ziggurat)
of ``(seed, agent, step, axis)``.
Sensor noise runs on the generated backend only.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from ._jit import njit_borrowed
from .config import NonNegFloat, Strict
from .counter_rng import normal

__all__ = ["SensorConfig", "sensor_row", "N_SENSOR", "noise_step", "noise_init"]

# the sensor row: noise standard deviations (position, velocity, attitude), bias standard deviations, on flag
S_NOISE = 0      # 3: sigma of position (m), velocity (m/s), attitude (rad) noise
S_BIAS = 3       # 3: sigma of the per-agent biases
S_ON = 6
N_SENSOR = 7
N_NOISE = 9      # noise rows per lane: position (3), velocity (3), attitude (3)


class SensorConfig(Strict):
    """Noise and bias of the measured state (module docstring)."""

    position_noise_m: NonNegFloat = 0.0
    velocity_noise_m_s: NonNegFloat = 0.0
    attitude_noise_rad: Annotated[float, Field(ge=0, le=0.5, allow_inf_nan=False)] = 0.0
    position_bias_m: NonNegFloat = 0.0
    velocity_bias_m_s: NonNegFloat = 0.0
    attitude_bias_rad: Annotated[float, Field(ge=0, le=0.5, allow_inf_nan=False)] = 0.0
    seed: Annotated[int, Field(ge=0, lt=2**62)] = 0

    @property
    def ideal(self) -> bool:
        return (self.position_noise_m == self.velocity_noise_m_s == self.attitude_noise_rad == 0.0
                and self.position_bias_m == self.velocity_bias_m_s == self.attitude_bias_rad == 0.0)


def sensor_row(cfg: SensorConfig | None) -> np.ndarray:
    """The sensor row ``(N_SENSOR,)`` of a run set (``S_ON = 0``: perfect sensors)."""
    row = np.zeros(N_SENSOR)
    if cfg is None or cfg.ideal:
        return row
    row[S_NOISE:S_NOISE + 3] = (cfg.position_noise_m, cfg.velocity_noise_m_s, cfg.attitude_noise_rad)
    row[S_BIAS:S_BIAS + 3] = (cfg.position_bias_m, cfg.velocity_bias_m_s, cfg.attitude_bias_rad)
    row[S_ON] = 1.0
    return row


@njit_borrowed
def noise_init(BIAS, nl, row, AG, SEED, SR):
    """Each lane's constant biases ``BIAS (9 * row)`` (drawn once, step key -1)."""
    key = np.int64(-1 + (1 << 40))      # an int64, not a literal: the rare path of normal is compiled once
    for q in range(nl):
        for c in range(N_NOISE):
            BIAS[c * row + q] = SR[S_BIAS + c // 3] * normal(SEED[q], AG[q], key, 64 + c)


@njit_borrowed
def noise_step(s, NZ, BIAS, nl, row, AG, SEED, SR):
    """The measurement errors of global step ``s`` into ``NZ (9 * row)``: bias + a fresh noise sample (a
    quantity without noise, sigma 0, is its bias: its samples are not drawn)."""
    for b in range(3):
        sigma = SR[S_NOISE + b]
        for c in range(3 * b, 3 * b + 3):
            if sigma == 0.0:
                for q in range(nl):
                    NZ[c * row + q] = BIAS[c * row + q]
            else:
                for q in range(nl):
                    NZ[c * row + q] = BIAS[c * row + q] + sigma * normal(SEED[q], AG[q], s, 32 + c)
