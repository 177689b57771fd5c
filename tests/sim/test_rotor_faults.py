"""Rotor faults (faults.rotors, quadswarm.faults): efficiency loss and stuck rotors on the rotor actuator.

The scenario: paper 002's quadrotor (profile paper-002) under the distributed formation law and SE(3)
attitude control (the composition of the built-in ``vehicle-profiles``: one compiled kernel), the leader
prescribed at rest at (0, 0, 1) m and the three followers starting at their slots, at rest at hover.
"""

import numpy as np
import pytest

from quadswarm.cli import main
from quadswarm.errors import ConfigError
from quadswarm.scenarios import build_run_set, load_scenario, with_overrides
from quadswarm.sim.runner import simulate
from quadswarm.sim.status import DIVERGED_ATTITUDE
from quadswarm.vehicles.profiles import PROFILES

OFFSETS = [[-1.0, 0.0, 0.0], [0.5, 0.866, 0.0], [0.5, -0.866, 0.0]]
W_HOVER = PROFILES["paper-002"].hover_rpm()          # 16 360 rpm
TAU = PROFILES["paper-002"].motor_time_constant       # 0.033 s


def hover(duration=4.0, **over):
    s = load_scenario("vehicle-profiles")
    s = with_overrides(s, {"batch": None, "leader.start": [0.0, 0.0, 1.0], "leader.goal": [0.0, 0.0, 1.0],
                           "initial.positions": [[x, y, 1.0 + z] for x, y, z in OFFSETS],
                           "simulation.duration": duration, "simulation.record": ["position", "rotor_speed"]})
    return with_overrides(s, over) if over else s


def run(s):
    return simulate(build_run_set(s))


def test_a_fault_that_changes_nothing_is_the_unperturbed_run_bit_for_bit():
    """Efficiency 1 and not stuck at 1 s: a second phase with the same rotor values -- the same bits."""
    a = run(hover())
    b = run(hover(faults={"rotors": [{"agent": 2, "rotor": 1, "at_s": 1.0, "efficiency": 1.0}]}))
    np.testing.assert_array_equal(a.position.values, b.position.values)
    np.testing.assert_array_equal(a.rotor_speed.values, b.rotor_speed.values)


def test_an_efficiency_loss_is_compensated_at_the_exact_equilibrium_speeds():
    """Rotor 0 of agent 1 keeps 70 % of its thrust and torque from 0.5 s on.  A hover needs zero torque and
    thrust m g from the rotors as they are, ``kF d (s2 - s3) = kF d (s1 - e s0) = kM (e s0 + s1 - s2 - s3)
    = 0`` and ``kF (e s0 + s1 + s2 + s3) = m g`` (s = w^2): the faulty rotor at ``w_h / sqrt(e)``, the
    others at the hover speed ``w_h``, whatever the controller.  The closed loop settles there (to 1e-3
    relative after 12 s: its slowest mode, the position loop, decays as ~exp(-t)), at rest; the other agents'
    rotors at ``w_h``.  The laws have no integral action: the torque bias the mixer needs is held by a steady
    attitude error, hence a tilted thrust command, hence a position offset (seen 0.79 m from its slot)."""
    e = 0.7
    ds = run(hover(12.0, faults={"rotors": [{"agent": 1, "rotor": 0, "at_s": 0.5, "efficiency": e}]}))
    assert int(ds.status.values[0]) == 0
    import json
    assert json.loads(ds.attrs["connectivity"])[1]["rotor_faults"] == [[1, 0, e, "free"]]
    w = ds.rotor_speed.values[:, 0]                               # (time, agent, rotor)
    np.testing.assert_allclose(w[-1, 1], [W_HOVER / np.sqrt(e), W_HOVER, W_HOVER, W_HOVER], rtol=1e-3)
    np.testing.assert_allclose(w[-1, 2:], W_HOVER, rtol=1e-3)
    t = ds.time.values
    before = t < 0.5
    np.testing.assert_allclose(w[before, 1], W_HOVER, rtol=1e-6)  # at hover until the fault
    p = ds.position.values[:, 0]
    at_rest = t > t[-1] - 1.0
    assert np.ptp(p[at_rest], axis=0).max() < 1e-3                # nobody moves in the last second


def test_a_stuck_rotor_holds_its_speed_and_a_driven_one_follows_the_motor_lag():
    """Agent 1's rotor 3 seizes at 1 s (stuck, no speed: it keeps the speed it had, exactly, at every later
    record); agent 2's rotor 0 is driven to 20 000 rpm from 1 s: through the first-order lag its speed is
    ``r + (w_f - r) exp(-(t - t_f) / tau)`` (RK4 on a linear ODE at dt / tau = 0.03: relative error ~1e-8;
    tolerance 0.05 rpm, float32 records: ~2e-3 rpm)."""
    faults = {"rotors": [{"agent": 1, "rotor": 3, "at_s": 1.0, "stuck": True},
                         {"agent": 2, "rotor": 0, "at_s": 1.0, "stuck": True, "stuck_rpm": 20000.0}]}
    ds = run(hover(1.5, faults=faults))
    t = ds.time.values
    w = ds.rotor_speed.values[:, 0].astype(float)
    k = int(np.argmin(np.abs(t - 1.0)))
    assert t[k] == pytest.approx(1.0)
    np.testing.assert_array_equal(w[k:, 1, 3], np.full(t.size - k, w[k, 1, 3]))
    assert np.ptp(w[k:, 1, 0]) > 1.0                              # ... while its other rotors respond
    r, wf = 20000.0, w[k, 2, 0]
    np.testing.assert_allclose(w[k:, 2, 0], r + (wf - r) * np.exp(-(t[k:] - 1.0) / TAU), rtol=0, atol=0.05)


def test_a_dead_rotor_flips_the_vehicle_and_the_run_says_so():
    """Rotor 0 of agent 1 stops (stuck at 0 rpm) at 1 s: the SE(3) law cannot hold the attitude with three
    rotors of a "+" quadrotor; the run ends with status 'attitude beyond limit' for agent 1, after 1 s."""
    ds = run(hover(4.0, faults={"rotors": [{"agent": 1, "rotor": 0, "at_s": 1.0, "stuck": True,
                                            "stuck_rpm": 0.0}]}))
    assert int(ds.status.values[0]) == DIVERGED_ATTITUDE
    assert int(ds.status_agent.values[0]) == 1 and 1.0 < float(ds.status_time.values[0]) < 4.0


@pytest.mark.parametrize("over, field", [
    ({"faults": {"rotors": [{"agent": 1, "rotor": 4, "at_s": 1.0}]}}, "faults.rotors"),
    ({"faults": {"rotors": [{"agent": 1, "rotor": 0, "at_s": 1.0, "efficiency": 1.5}]}}, "faults.rotors"),
    ({"faults": {"rotors": [{"agent": 9, "rotor": 0, "at_s": 1.0}]}}, "faults.rotors[0].agent"),
    ({"faults": {"rotors": [{"agent": 0, "rotor": 0, "at_s": 1.0}]}}, "faults.rotors[0].agent"),
    ({"faults": {"rotors": [{"agent": 1, "rotor": 0, "at_s": 1.0, "stuck": True, "stuck_rpm": 9e4}]}},
     "faults.rotors[0].stuck_rpm"),
    ({"faults": {"rotors": [{"agent": 1, "rotor": 0, "at_s": 1.0, "stuck_rpm": 100.0}]}},
     "faults.rotors[0].stuck_rpm"),
    ({"faults": {"rotors": [{"agent": 1, "rotor": 0, "at_s": 1.0, "efficiency": 0.5},
                            {"agent": 1, "rotor": 0, "at_s": 1.0, "stuck": True}]}}, "faults.rotors[1]"),
])
def test_bad_rotor_faults_are_refused_naming_the_field(over, field):
    """Refused when the scenario is built (before anything runs), naming the field."""
    with pytest.raises(ConfigError) as e:
        hover(**over)
    assert e.value.field.startswith(field), e.value.field


def test_rotor_faults_need_the_rotor_actuator_exit_2(tmp_path, capsys):
    """Paper 000's vehicle takes its thrust and torque directly (no rotors): the CLI refuses, one line, exit 2."""
    import yaml
    d = load_scenario("paper-000-comparison").model_dump(mode="json")
    d["batch"] = None
    d["faults"] = {"rotors": [{"agent": 1, "rotor": 0, "at_s": 1.0, "efficiency": 0.5}]}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(d))
    assert main(["run", str(p), "--out", str(tmp_path / "o"), "--quiet", "--no-figures"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "faults.rotors" in err[0] and "actuation.model" in err[0]


def test_rotor_drag_on_a_vehicle_that_ignores_the_rotor_force_is_refused():
    """A user vehicle that provides a wrench but does not read ``actuator.force`` would lose the rotors'
    H-force: a nonzero ``actuation.rotor_drag`` is refused naming that field; zero coefficients are accepted."""
    from dataclasses import replace
    from typing import Literal

    from quadswarm import components as C
    from quadswarm.scenarios.loader import parse_scenario
    from quadswarm.vehicles.models import RigidBodyVehicle

    class NoForceVehicle(RigidBodyVehicle):
        model: Literal["rigid-body-no-force"] = "rigid-body-no-force"

    base = C.components("vehicle")["rigid-body"]
    C.register(replace(base, name="rigid-body-no-force", config=NoForceVehicle,
                       reads=("actuator.thrust", "actuator.torque", "plan.wind")), replace=True)
    try:
        d = hover().model_dump(mode="json")
        d["vehicle"]["model"] = "rigid-body-no-force"
        d["vehicle"].pop("profile", None)
        parse_scenario(d, source="test")                               # zero coefficients: fine
        d["actuation"]["rotor_drag"] = {"k_d": 1e-5}
        with pytest.raises(ConfigError) as e:
            parse_scenario(d, source="test")
        assert e.value.field == "actuation.rotor_drag" and "actuator.force" in e.value.message
    finally:                                                           # leave the registry as it was
        del C._REGISTRY["vehicle"]["rigid-body-no-force"]
        C._VERSION[0] += 1
