"""Wind (quadswarm.wind): the drag sees the air-relative velocity, and the Dryden gusts have the MIL-F-8785C
spectra.  The runs use the paper-000 composition on the generated kernel (the network tests' kernel)."""

import math

import numpy as np
import pytest
from ring_scenario import ring
from scipy.signal import welch

from quadswarm.errors import ConfigError
from quadswarm.scenarios import build_run_set
from quadswarm.sim.runner import simulate
from quadswarm.vehicles import rigid_body as B
from quadswarm.vehicles.euler_drag import EulerDragParams, derivative_air_t
from quadswarm.wind import DrydenConfig, dryden_psd


def base(**over):
    return ring(["position", "wind"], **over)


def test_paper000_drag_acts_on_the_air_relative_velocity():
    """Eq. (3) at rest, level, thrust m g, in a wind w: the acceleration is K w / m exactly."""
    p = EulerDragParams(mass=2.0, g=9.8, inertia=(1.25, 1.25, 2.5), drag_translational=(0.01, 0.02, 0.03),
                        drag_rotational=(0.012, 0.012, 0.012), arm_length=0.2, yaw_torque_coefficient=1.0)
    vp = p.row()
    d = derivative_air_t(np.zeros(12), 2.0 * 9.8, (0.0, 0.0, 0.0), (3.0, -4.0, 1.0), vp)
    np.testing.assert_allclose(d[3:6], [0.01 * 3.0 / 2.0, 0.02 * -4.0 / 2.0, 0.03 * 1.0 / 2.0], rtol=1e-14,
                               atol=1e-16)


def test_rigid_body_parasitic_drag_is_rotorpy_s_quadratic_law_in_body_axes():
    """At rest in a wind w, yawed by 90 deg: u = -w, body velocity R^T u, force R (-|u| diag(c) R^T u)."""
    c = (0.5e-2, 1.0e-2, 2.0e-2)
    bp = B.RigidBodyParams(mass=0.5, parasitic_drag=c, motors=False).row()
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    x = np.zeros(18)
    x[6:15] = R.ravel()
    w = np.array([2.0, 1.0, -0.5])
    d = B.body_derivative_air_t(x, 0.5 * 9.81, 0.0, 0.0, 0.0, (w[0], w[1], w[2]), 0.2, bp)
    u = -w
    f = R @ (-np.linalg.norm(u) * np.asarray(c) * (R.T @ u))
    np.testing.assert_allclose(np.asarray(d[3:6]), f / 0.5, rtol=1e-13, atol=1e-15)


def test_no_wind_and_zero_wind_are_the_same_run():
    a = simulate(build_run_set(base()))
    b = simulate(build_run_set(base(wind={"velocity": [0.0, 0.0, 0.0]})))
    np.testing.assert_array_equal(a.position.values, b.position.values)
    c = simulate(build_run_set(base(wind={"velocity": [5.0, 0.0, 0.0]})))
    assert np.nanmax(np.abs(c.position.values - a.position.values)) > 1e-4
    np.testing.assert_array_equal(c.wind.values[:, 0, 1:, 0], 5.0)


def test_dryden_gusts_have_the_mil_f_8785c_spectra():
    """600 s of gusts at 100 Hz on 5 agents (the filters sampled exactly, held over a step): Welch spectra
    averaged over the agents and over octave bands from 0.05 to 5 Hz against the one-sided Dryden PSD (2 pi
    Phi(2 pi f) per Hz).  Each band averages >= 4 frequency bins x 5 agents x ~58 half-overlapping segments:
    relative standard error <= 4 %, so 15 % is > 3.5 sigma; aliasing at 5 Hz with fs = 100 Hz is < 1 %."""
    cfg = {"sigma_m_s": [1.5, 1.0, 0.7], "length_m": [8.0, 5.0, 3.0], "airspeed_m_s": 10.0, "seed": 4}
    s = base(**{"wind": {"velocity": [10.0, 0.0, 0.0], "turbulence": cfg}, "simulation.duration": 600.0,
                "simulation.dt": 0.01, "leader": {"kind": "hover", "mode": "prescribed", "position": [0, 0, 1]}})
    ds = simulate(build_run_set(s))
    assert (ds.status.values == 0).all()
    g = ds.wind.values[:, 0, :, :] - np.array([10.0, 0.0, 0.0])     # (T, agents, axis): u along x, v along y
    fs = 100.0
    sig, L = DrydenConfig(**cfg).intensities()
    for a, axis in enumerate("uvw"):
        f, P = welch(g[:, :, a], fs=fs, nperseg=4096, axis=0)
        P = P.mean(axis=1)
        model = 2.0 * math.pi * dryden_psd(2.0 * math.pi * f, sig[a], L[a], 10.0, axis)
        lo = 0.05
        while lo < 5.0:
            band = (f >= lo) & (f < 2 * lo)
            ratio = P[band].mean() / model[band].mean()
            assert abs(ratio - 1.0) < 0.15, (axis, lo, ratio)
            lo *= 2
        assert abs(g[:, :, a].std() / sig[a] - 1.0) < 0.1, (axis, g[:, :, a].std(), sig[a])


def test_the_same_turbulence_seed_gives_the_same_gusts_whatever_the_chunks():
    cfg = {"velocity": [4.0, 3.0, 0.0], "turbulence": {"w20_m_s": 5.0, "altitude_m": 10.0, "seed": 2}}
    s = base(wind=cfg)
    a = simulate(build_run_set(s))
    b = simulate(build_run_set(s), chunks=7)
    np.testing.assert_array_equal(a.wind.values, b.wind.values)
    np.testing.assert_array_equal(a.position.values, b.position.values)
    c = simulate(build_run_set(base(wind={**cfg, "turbulence": {**cfg["turbulence"], "seed": 3}})))
    assert not np.array_equal(a.wind.values, c.wind.values)


def test_mil_f_8785c_low_altitude_intensities():
    """h = 10 m = 32.8 ft, W20 = 10 m/s: sigma_w = 1 m/s, L_w = h; L_u = h / (0.177 + 0.000823 h)^1.2 (ft)."""
    sig, L = DrydenConfig(w20_m_s=10.0, altitude_m=10.0).intensities()
    h = 10.0 / 0.3048
    k = 0.177 + 0.000823 * h
    np.testing.assert_allclose(sig, [1.0 / k ** 0.4, 1.0 / k ** 0.4, 1.0])
    np.testing.assert_allclose(L, [h / k ** 1.2 * 0.3048, h / k ** 1.2 * 0.3048, 10.0])


@pytest.mark.parametrize("over, field", [
    ({"wind": {"velocity": [math.inf, 0, 0]}}, "wind.velocity"),
    ({"wind": {"turbulence": {"w20_m_s": 5.0}}}, "wind.turbulence.airspeed_m_s"),
    ({"wind": {"turbulence": {"sigma_m_s": [1, 1, 1], "w20_m_s": 2.0}}}, "wind.turbulence"),
    ({"wind": {"turbulence": {"w20_m_s": 5.0, "airspeed_m_s": 3.0}}, "simulation.backend": "reference"},
     "wind.turbulence")])
def test_bad_wind_is_refused_naming_the_field(over, field):
    with pytest.raises(ConfigError) as e:
        simulate(build_run_set(base(**over)))
    assert e.value.field.startswith(field), e.value.field


# ----------------------------------------------------------------------------- sensors (quadswarm.sensors)
def test_perfect_sensors_are_the_unperturbed_run_and_noise_moves_it():
    a = simulate(build_run_set(base()))
    b = simulate(build_run_set(base(sensors={"position_noise_m": 0.0, "seed": 3})))
    np.testing.assert_array_equal(a.position.values, b.position.values)
    c = simulate(build_run_set(base(sensors={"position_noise_m": 0.01, "velocity_noise_m_s": 0.01})))
    assert 1e-4 < np.nanmax(np.abs(c.position.values - a.position.values)) < 0.2


def test_a_position_bias_shifts_the_hover_by_minus_the_bias():
    """A hovering follower whose position sensor reads ``p + b`` settles where its measurement is its
    target: at ``target - b``.  The biases are drawn per agent, ``N(0, 0.05^2)``; they are recovered from the
    final positions of two runs, one with the bias and one without, and must be the same for the same seed
    and differ between agents (independent draws)."""
    hover = {"leader": {"kind": "hover", "mode": "prescribed", "position": [0.0, 0.0, 1.0]},
             "simulation.duration": 15.0, "initial.positions": [[0.5, 0.5, 1.0], [-0.5, 0.5, 1.0],
                                                                [-0.5, -0.5, 1.0], [0.5, -0.5, 1.0]]}
    a = simulate(build_run_set(base(**hover)))
    s = base(**hover, sensors={"position_bias_m": 0.05, "seed": 1})
    b = simulate(build_run_set(s))
    shift = b.position.values[-1, 0, 1:] - a.position.values[-1, 0, 1:]          # (4, 3) = -bias
    assert np.abs(shift).max() > 1e-3 and np.abs(shift).max() < 0.25
    b2 = simulate(build_run_set(s), chunks=5)
    np.testing.assert_array_equal(b.position.values, b2.position.values)
    assert len({round(float(v), 9) for v in shift[:, 0]}) == 4
