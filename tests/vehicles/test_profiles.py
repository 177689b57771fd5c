"""Vehicle profiles (quadswarm.vehicles.profiles): loading, overriding, refusing, hover, and RotorPy.

The RotorPy checks compare our rigid body (eq. (3) of paper 002) and rotor chain with RotorPy's
``Multirotor`` given the same profile and the same rotor-speed commands, rotors placed in our "+" layout,
aerodynamics off (the profiles have no drag coefficients) and, separately, on (RotorPy's rotor drag,
induced inflow, translational lift, flapping and parasitic drag, with its Hummingbird coefficients):

* the state derivative at random states and commands: the same to rounding (the two evaluate the same
  physics in different orders: tolerance 1e-13 relative, 100x the ~1e-15 seen);
* a 1 s open-loop flight under piecewise-constant commands: our RK4 against RotorPy stepped with
  DOP853 at rtol = atol = 1e-12.  The difference is RK4's error: it must shrink ~16x when the step is
  halved (order 4; accepted 12-20x) and be below 1e-8 m at 1 ms (seen 7e-12 - 1.3e-9 m).
"""

import numpy as np
import pytest
import yaml

from quadswarm.cli import main
from quadswarm.errors import ConfigError
from quadswarm.scenarios.loader import load_scenario, parse_scenario, with_overrides
from quadswarm.vehicles import rigid_body as B
from quadswarm.vehicles.motors import RotorParams
from quadswarm.vehicles.profiles import PROFILES, RAD_S_PER_RPM

BASE = "paper-002-open"


def _rows(p):
    rp = RotorParams(kF=p.kF, kM=p.kM, arm_length=p.arm_length, time_constant=p.motor_time_constant,
                     rpm_min=p.rpm_min, rpm_max=p.rpm_max)
    bp = B.RigidBodyParams(mass=p.mass, g=9.81, inertia=tuple(map(tuple, np.diag(p.inertia))), rotor=rp)
    return bp.row(), rp.row()


def _derivative(x, wc, bp, rp):
    out = np.zeros(B.N_STATE)
    B.derivative(x, 0.0, 0.0, 0.0, 0.0, wc[0], wc[1], wc[2], wc[3], bp, rp, out)
    return out


@pytest.mark.parametrize("name", list(PROFILES))
def test_every_value_has_a_source_and_the_profile_can_hover(name):
    p = PROFILES[name]
    fields = ("mass", "inertia", "arm_length", "kF", "kM", "motor_time_constant", "rpm_min", "rpm_max")
    assert set(p.sources) == set(fields) and all(len(p.sources[f]) > 10 for f in fields)
    w = p.hover_rpm()
    assert p.rpm_min < w < p.rpm_max                       # the rotors can carry the weight, with margin
    bp, rp = _rows(p)
    x = np.zeros(B.N_STATE)
    x[B.S_ROT:B.S_ROT + 9] = np.eye(3).ravel()
    x[B.S_ROTOR:B.S_ROTOR + 4] = w
    d = _derivative(x, [w] * 4, bp, rp)
    assert np.abs(d).max() < 1e-12                         # hover is an equilibrium of eq. (3) and the lag


def test_the_converted_constants_are_the_published_ones():
    """Per-(rad/s)^2 and rad/s figures of the sources, converted by hand: 1 rad/s = 9.5493 rpm."""
    hb, cf = PROFILES["asctec-hummingbird"], PROFILES["crazyflie-2.x"]
    assert hb.kF == pytest.approx(8.54858e-6 / 9.5492966**2, rel=1e-7)          # 9.3746e-8 N/rpm^2
    assert hb.kM == pytest.approx(0.016 * 8.54858e-6 / 9.5492966**2, rel=1e-7)
    assert hb.rpm_max == pytest.approx(838.0 * 9.5492966, rel=1e-7)             # 8002.3 rpm
    # cf2x.urdf's thrust-to-weight 2.25 at full speed: rpm_max = 1.5 x the hover speed
    assert cf.rpm_max == pytest.approx(1.5 * cf.hover_rpm(), rel=1e-12)
    assert (cf.mass, cf.kF, cf.kM, cf.arm_length) == (0.027, 3.16e-10, 7.94e-12, 0.0397)


def test_a_profile_fills_the_blocks_and_written_fields_win():
    data = yaml.safe_load(yaml.safe_dump(load_scenario(BASE).model_dump(mode="json")))
    data["vehicle"] = {"profile": "crazyflie-2.x", "mass": 0.032}
    data["actuation"] = {"model": "rotors", "motor_time_constant": 0.02}
    s = parse_scenario(data)
    cf = PROFILES["crazyflie-2.x"]
    assert s.vehicle.model == "rigid-body" and s.vehicle.profile == "crazyflie-2.x"
    assert s.vehicle.mass == 0.032 and list(s.vehicle.inertia) == list(cf.inertia)
    assert s.vehicle.arm_length == cf.arm_length
    assert (s.actuation.kF, s.actuation.kM, s.actuation.rpm_max) == (cf.kF, cf.kM, cf.rpm_max)
    assert s.actuation.motor_time_constant == 0.02
    # the resolved scenario re-reads to itself
    assert parse_scenario(s.model_dump(mode="json")) == s


def test_setting_a_profile_by_override_writes_its_values_and_later_keys_win():
    s = load_scenario(BASE)
    hb = PROFILES["asctec-hummingbird"]
    t = with_overrides(s, {"vehicle.profile": "asctec-hummingbird", "vehicle.mass": 0.7})
    assert t.vehicle.profile == hb.name and t.vehicle.mass == 0.7
    assert list(t.vehicle.inertia) == list(hb.inertia) and t.actuation.kF == hb.kF
    assert t.actuation.rpm_max == pytest.approx(838.0 * 60 / (2 * np.pi), rel=1e-15)
    # and back: the values follow the profile, not what was there before
    u = with_overrides(t, {"vehicle.profile": "paper-002"})
    assert u.vehicle.mass == 0.98 and u.actuation.kF == 8.98e-9
    # the overlay's other keys win whatever their order
    w = with_overrides(s, {"vehicle.mass": 0.05, "actuation.rpm_max": 30000.0, "vehicle.profile": "crazyflie-2.x"})
    assert (w.vehicle.mass, w.actuation.rpm_max, w.actuation.kF) == (0.05, 30000.0, PROFILES["crazyflie-2.x"].kF)
    # a whole new vehicle section naming a profile brings the profile's rotors too
    v = with_overrides(s, {"vehicle": {"profile": "crazyflie-2.x", "mass": 0.03}})
    assert v.vehicle.mass == 0.03 and v.actuation.kF == PROFILES["crazyflie-2.x"].kF
    assert v.actuation.rpm_max == PROFILES["crazyflie-2.x"].rpm_max


def test_a_batch_over_profiles_keeps_the_blocks_set():
    """A block's ``set`` applies to every run of a profile axis (the profile's values first)."""
    from quadswarm.scenarios.build import expand_batch
    s = load_scenario("vehicle-profiles")
    blocks = [b.model_dump(mode="json") for b in s.batch]
    blocks[0]["set"] = {"vehicle.mass": 0.05}
    runs = expand_batch(with_overrides(s, {"batch": blocks}), lambda d, src: parse_scenario(d, source=src))
    assert sorted(r.scenario.vehicle.profile for r in runs) == sorted(PROFILES)
    assert all(r.scenario.vehicle.mass == 0.05 for r in runs)
    inertia = {r.scenario.vehicle.profile: list(r.scenario.vehicle.inertia) for r in runs}
    assert inertia == {n: list(p.inertia) for n, p in PROFILES.items()}


@pytest.mark.parametrize("over,needle", [
    ({"vehicle.profile": "crazyflie"}, "unknown vehicle profile 'crazyflie'; known: crazyflie-2.x"),
    ({"vehicle": {"profile": 3}}, "vehicle.profile: unknown vehicle profile 3"),
    ({"vehicle": {"model": "euler-drag", "profile": "crazyflie-2.x"}}, "vehicle.model is 'euler-drag'"),
])
def test_bad_profiles_are_refused_naming_the_field(over, needle):
    with pytest.raises(ConfigError) as e:
        with_overrides(load_scenario(BASE), over)
    assert needle in str(e.value) and "vehicle.profile" in str(e.value)


def test_the_cli_refuses_an_unknown_profile_with_exit_2(tmp_path, capsys):
    p = tmp_path / "bad.yaml"
    data = load_scenario(BASE).model_dump(mode="json")
    data["vehicle"] = {"profile": "tello"}
    p.write_text(yaml.safe_dump(data))
    assert main(["run", str(p), "--out", str(tmp_path / "o"), "--quiet", "--no-figures"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "vehicle.profile" in err[0] and "'tello'" in err[0]


def test_the_builtin_batch_flies_every_profile():
    """Paper 002's formation on the three vehicles (scenario vehicle-profiles): each settles."""
    from quadswarm.scenarios import build_run_set
    from quadswarm.sim.runner import simulate
    s = load_scenario("vehicle-profiles")
    rs = build_run_set(s)
    names = []
    for g in rs.groups:
        r = simulate(g)
        assert (r.status.values == 0).all()
        p = r.position.values                                      # (time, run, agent, 3)
        h = np.asarray(s.formation.offsets)
        err = np.linalg.norm(p[:, :, 1:] - p[:, :, :1] - h, axis=-1).max(-1)   # (time, run)
        t = r.time.values
        assert (err[0] > 1.0).all()                                 # from a start metres away ...
        for k in range(err.shape[1]):                               # ... below 0.05 m within 8 s (seen 3.86-4.03 s)
            assert t[np.nonzero(err[:, k] > 0.05)[0].max()] < 8.0
        assert (err[-1] < 0.01).all()                               # and staying there (seen 2e-5 - 2.2e-3 m)
        names += [r.labels["vehicle"] for r in g.runs]
    assert sorted(names) == sorted(PROFILES)


# --------------------------------------------------------------------------- against RotorPy
def _rotorpy(p, aero=None, **kw):
    """RotorPy's Multirotor with profile ``p`` in our layout; ``aero``: RotorPy's drag coefficients (per rad/s)."""
    mr = pytest.importorskip("rotorpy.vehicles.multirotor", reason="RotorPy is in the test extra")
    d = p.arm_length
    per = 1.0 / RAD_S_PER_RPM ** 2                                  # N/rpm^2 -> N/(rad/s)^2
    params = {"mass": p.mass, "Ixx": p.inertia[0], "Iyy": p.inertia[1], "Izz": p.inertia[2],
              "Ixy": 0.0, "Ixz": 0.0, "Iyz": 0.0, "num_rotors": 4,
              # our "+" layout and yaw signs: M_z = kM (w0^2 + w1^2 - w2^2 - w3^2) (vehicles/motors.py)
              "rotor_pos": {"r1": np.array([d, 0.0, 0.0]), "r2": np.array([-d, 0.0, 0.0]),
                            "r3": np.array([0.0, d, 0.0]), "r4": np.array([0.0, -d, 0.0])},
              "rotor_directions": np.array([1, 1, -1, -1]), "rI": np.zeros(3),
              "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0, "k_eta": p.kF * per, "k_m": p.kM * per,
              "k_d": 0.0, "k_z": 0.0, "k_h": 0.0, "k_flap": 0.0, "tau_m": p.motor_time_constant,
              "rotor_speed_min": p.rpm_min * RAD_S_PER_RPM, "rotor_speed_max": p.rpm_max * RAD_S_PER_RPM,
              "motor_noise_std": 0.0, "k_w": 1.0, "k_v": 10.0, "kp_att": 1.0, "kd_att": 1.0}
    params.update(aero or {})
    return mr.Multirotor(params, aero=aero is not None, **kw)


def _rotation_of(q):
    """Rotation matrix of a quaternion [x, y, z, w] (no normalisation) and its derivative along dq."""
    def mat(v, w):
        vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        return vx
    v, w = q[:3], q[3]
    return (w * w - v @ v) * np.eye(3) + 2 * np.outer(v, v) + 2 * w * mat(v, w), \
        lambda dq: (2 * (w * dq[3] - v @ dq[:3]) * np.eye(3) + 2 * (np.outer(dq[:3], v) + np.outer(v, dq[:3]))
                    + 2 * dq[3] * mat(v, w) + 2 * w * mat(dq[:3], w))


@pytest.mark.parametrize("name", list(PROFILES))
def test_the_state_derivative_equals_rotorpys(name):
    from scipy.spatial.transform import Rotation
    p = PROFILES[name]
    mr = _rotorpy(p)
    bp, rp = _rows(p)
    rng = np.random.default_rng(0)
    w_h = p.hover_rpm()
    for _ in range(25):
        q = Rotation.random(random_state=int(rng.integers(1 << 30))).as_quat()
        R, dR = _rotation_of(q)
        x = np.zeros(B.N_STATE)
        x[0:3], x[3:6] = rng.normal(size=3), rng.normal(size=3)
        x[B.S_ROT:B.S_ROT + 9] = R.ravel()
        x[B.S_OMEGA:B.S_OMEGA + 3] = 3.0 * rng.normal(size=3)
        x[B.S_ROTOR:B.S_ROTOR + 4] = w_h * rng.uniform(0.7, 1.3, 4)
        wc = w_h * rng.uniform(0.7, 1.3, 4)
        ours = _derivative(x, wc, bp, rp)
        s = np.zeros(20)
        s[0:3], s[3:6], s[6:10], s[10:13] = x[0:3], x[3:6], q, x[B.S_OMEGA:B.S_OMEGA + 3]
        s[16:20] = x[B.S_ROTOR:B.S_ROTOR + 4] * RAD_S_PER_RPM
        theirs = mr._s_dot_fn(0.0, s, wc * RAD_S_PER_RPM)
        pairs = [(ours[0:3], theirs[0:3]), (ours[3:6], theirs[3:6]),
                 (ours[B.S_OMEGA:B.S_OMEGA + 3], theirs[10:13]),
                 (ours[B.S_ROTOR:B.S_ROTOR + 4] * RAD_S_PER_RPM, theirs[16:20]),
                 (ours[B.S_ROT:B.S_ROT + 9], dR(theirs[6:10]).ravel())]    # R_dot = R hat(omega) <-> q_dot
        for a, b in pairs:
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * np.abs(b).max())


@pytest.mark.parametrize("name", list(PROFILES))
def test_an_open_loop_flight_converges_to_rotorpys_at_fourth_order(name):
    from scipy.spatial.transform import Rotation
    p = PROFILES[name]
    mr = _rotorpy(p, integrator_kwargs={"method": "DOP853", "rtol": 1e-12, "atol": 1e-12})
    bp, rp = _rows(p)
    w_h = p.hover_rpm()
    commands = w_h * (1.0 + 0.02 * np.random.default_rng(1).normal(size=(100, 4)))  # a new one every 10 ms
    state = {"x": np.array([0.0, 0.0, 1.0]), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]),
             "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.full(4, w_h * RAD_S_PER_RPM)}
    for wc in commands:
        state = mr.step(state, {"cmd_motor_speeds": wc * RAD_S_PER_RPM}, 0.01)
    ref = np.concatenate([state["x"], Rotation.from_quat(state["q"]).as_matrix().ravel()])

    def ours(h):
        x = np.zeros(B.N_STATE)
        x[2] = 1.0
        x[B.S_ROT:B.S_ROT + 9] = np.eye(3).ravel()
        x[B.S_ROTOR:B.S_ROTOR + 4] = w_h
        for wc in commands:
            for _ in range(round(0.01 / h)):
                k1 = _derivative(x, wc, bp, rp)
                k2 = _derivative(x + 0.5 * h * k1, wc, bp, rp)
                k3 = _derivative(x + 0.5 * h * k2, wc, bp, rp)
                k4 = _derivative(x + h * k3, wc, bp, rp)
                x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                B.orthonormalize_inplace(x)
        return np.abs(np.concatenate([x[0:3], x[B.S_ROT:B.S_ROT + 9]]) - ref)

    e1, e2 = ours(1e-3), ours(5e-4)
    assert np.abs(ref[:3] - [0.0, 0.0, 1.0]).max() > 1e-2           # it flew somewhere (seen 1.8-8.5 cm)
    assert e1.max() < 1e-8
    assert 12.0 < e1.max() / e2.max() < 20.0


# RotorPy's hummingbird_params drag coefficients (per rad/s), and a flapping coefficient of the same order
# (RotorPy ships 0 for it) so that every term of the rotor model is exercised
AERO = {"c_Dx": 0.5e-2, "c_Dy": 0.5e-2, "c_Dz": 1e-2, "k_d": 1.19e-4, "k_z": 2.32e-4, "k_h": 3.39e-3,
        "k_flap": 1.0e-4}


def _aero_rows(p, aero):
    """Our body and rotor rows with RotorPy's coefficients ``aero``: per rad/s -> per rpm (x 2 pi / 60)."""
    from quadswarm.vehicles.motors import RotorParams
    rp = RotorParams(kF=p.kF, kM=p.kM, arm_length=p.arm_length, time_constant=p.motor_time_constant,
                     rpm_min=p.rpm_min, rpm_max=p.rpm_max, k_d=aero["k_d"] * RAD_S_PER_RPM,
                     k_z=aero["k_z"] * RAD_S_PER_RPM, k_h=aero["k_h"], k_flap=aero["k_flap"] * RAD_S_PER_RPM)
    bp = B.RigidBodyParams(mass=p.mass, g=9.81, inertia=tuple(map(tuple, np.diag(p.inertia))), rotor=rp,
                           parasitic_drag=(aero["c_Dx"], aero["c_Dy"], aero["c_Dz"]))
    return bp.row(), rp.row()


def _derivative_aero(x, wc, wind, bp, rp):
    """Our composed right-hand side: the rotor actuator's wrench and drag force (rotors_t, no fault) into the
    rigid body (rigid_lane_t), the motor lag towards the commanded speeds ``wc`` (rpm)."""
    from quadswarm.vehicles.actuators import rotors_t
    from quadswarm.vehicles.models import rigid_lane_t
    from quadswarm.vehicles.motors import M_TAU, NO_FAULT
    w = tuple(x[B.S_ROTOR:B.S_ROTOR + 4])
    a = rotors_t(w, tuple(x), 0.0, (0.0, 0.0, 0.0), tuple(wind), NO_FAULT, tuple(rp))
    d = rigid_lane_t(tuple(x), a[4], (a[5], a[6], a[7]), (a[8], a[9], a[10]), tuple(wind), tuple(bp))
    return np.concatenate([d, (np.asarray(wc) - x[B.S_ROTOR:B.S_ROTOR + 4]) / rp[M_TAU]])


@pytest.mark.parametrize("name", ["crazyflie-2.x", "asctec-hummingbird"])
def test_the_rotor_aerodynamics_equal_rotorpys(name):
    """Rotor drag (H-force), induced inflow, translational lift, flapping and parasitic drag on: the state
    derivative at random states, winds and rotor speeds equals RotorPy's with ``aero=True`` (1e-12 relative:
    the same physics summed in other orders; seen ~1e-15), and the aerodynamic terms are not negligible
    there (they move v_dot or omega_dot by > 1 % of its size, so an error in them could not hide)."""
    from scipy.spatial.transform import Rotation
    p = PROFILES[name]
    mr = _rotorpy(p, aero=AERO)
    bp, rp = _aero_rows(p, AERO)
    bp0, rp0 = _aero_rows(p, dict.fromkeys(AERO, 0.0))
    rng = np.random.default_rng(2)
    w_h = p.hover_rpm()
    effect = 0.0
    for _ in range(25):
        q = Rotation.random(random_state=int(rng.integers(1 << 30))).as_quat()
        R, dR = _rotation_of(q)
        x = np.zeros(B.N_STATE)
        x[0:3], x[3:6] = rng.normal(size=3), 4.0 * rng.normal(size=3)
        x[B.S_ROT:B.S_ROT + 9] = R.ravel()
        x[B.S_OMEGA:B.S_OMEGA + 3] = 3.0 * rng.normal(size=3)
        x[B.S_ROTOR:B.S_ROTOR + 4] = w_h * rng.uniform(0.7, 1.3, 4)
        wind = 3.0 * rng.normal(size=3)
        wc = w_h * rng.uniform(0.7, 1.3, 4)
        ours = _derivative_aero(x, wc, wind, bp, rp)
        plain = _derivative_aero(x, wc, wind, bp0, rp0)
        s = np.zeros(20)
        s[0:3], s[3:6], s[6:10], s[10:13] = x[0:3], x[3:6], q, x[B.S_OMEGA:B.S_OMEGA + 3]
        s[13:16] = wind
        s[16:20] = x[B.S_ROTOR:B.S_ROTOR + 4] * RAD_S_PER_RPM
        theirs = mr._s_dot_fn(0.0, s, wc * RAD_S_PER_RPM)
        pairs = [(ours[0:3], theirs[0:3]), (ours[3:6], theirs[3:6]),
                 (ours[B.S_OMEGA:B.S_OMEGA + 3], theirs[10:13]),
                 (ours[B.S_ROTOR:B.S_ROTOR + 4] * RAD_S_PER_RPM, theirs[16:20]),
                 (ours[B.S_ROT:B.S_ROT + 9], dR(theirs[6:10]).ravel())]
        for a, b in pairs:
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())
        for sl in (slice(3, 6), slice(B.S_OMEGA, B.S_OMEGA + 3)):
            effect = max(effect, np.abs(ours[sl] - plain[sl]).max() / np.abs(ours[sl]).max())
    assert effect > 0.01, effect


def test_zero_rotor_drag_coefficients_add_exact_zeros():
    """With every aerodynamic coefficient 0 the composed derivative is the plain chain's bit for bit
    (B.derivative: the wrench of rotor_wrench, no drag force), in still air."""
    p = PROFILES["paper-002"]
    bp, rp = _rows(p)
    bpa, rpa = _aero_rows(p, dict.fromkeys(AERO, 0.0))
    rng = np.random.default_rng(3)
    from scipy.spatial.transform import Rotation
    for _ in range(10):
        x = np.zeros(B.N_STATE)
        x[3:6] = rng.normal(size=3)
        x[B.S_ROT:B.S_ROT + 9] = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix().ravel()
        x[B.S_OMEGA:B.S_OMEGA + 3] = rng.normal(size=3)
        x[B.S_ROTOR:B.S_ROTOR + 4] = p.hover_rpm() * rng.uniform(0.8, 1.2, 4)
        wc = p.hover_rpm() * rng.uniform(0.8, 1.2, 4)
        np.testing.assert_array_equal(_derivative_aero(x, wc, np.zeros(3), bpa, rpa),
                                      _derivative(x, wc, bp, rp))
