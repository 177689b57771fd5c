"""Every registered component -- the package's own and the templates -- against the contract of
:mod:`quadswarm.components`: it declares its signals, state, units and equation; its parameter
row is a finite vector of fixed size; its lane function writes only what it declares (signals and
its own state derivatives) and reads nothing it has not declared (perturbing every undeclared bus
column leaves its outputs bit-identical); a plan component's reference is finite to order 4.
"""

import importlib

import numpy as np
import pytest

import quadswarm as qs
from quadswarm.components import DISCRIMINATORS, N_WORK, SECTIONS, STAGES, components
from quadswarm.errors import ConfigError
from quadswarm.scenarios.build import STATE_ORDER
from quadswarm.signals import N_BUS, SIGNALS
from quadswarm.sim.composed import plan_row, yaw_rows

TEMPLATES = ("quadswarm.coordination._template", "quadswarm.control._template", "quadswarm.control._template_attitude",
             "quadswarm.vehicles._template", "quadswarm.vehicles._template_actuator", "quadswarm.planning._template")
for _m in TEMPLATES:
    importlib.import_module(_m)

ALL = [(st, name) for st in STAGES for name in components(st)]
LANE = [(st, name) for st, name in ALL if st != "plan"]


def _bases():
    rigid = qs.load("methods-on-rigid-body", {"batch": None, "simulation.duration": 1.0})
    euler = qs.load("paper-000-feasibility", {"simulation.duration": 1.0})
    point = qs.load(euler, {"vehicle": {"model": "point-mass"}, "position_law": {"law": "se3-tracking"},
                            "attitude_law": {"law": "none"}, "actuation": {"model": "none"}})
    return euler, rigid, point


def _scenario_with(stage: str, name: str):
    """A valid scenario in which ``stage`` runs component ``name`` (its defaults)."""
    bases = _bases()
    if stage == "plan" and name == "minco":
        bases = (qs.load("fixed-time-through-forest", {"simulation.duration": 1.0,
                                                       "simulation.extend_to_plan_s": None}),)
    errors = []
    for base in bases:
        try:
            return qs.load(base, {SECTIONS[stage]: {DISCRIMINATORS[stage]: name}})
        except ConfigError as e:
            errors.append(str(e))
    pytest.fail(f"no base scenario accepts {stage} {name!r}: {errors}")


def _cols(names) -> set[int]:
    out = set()
    for n in names:
        sg = SIGNALS[n]
        out.update(range(sg.offset, sg.offset + sg.width))
    return out


@pytest.mark.parametrize("stage,name", ALL)
def test_declarations(stage, name):
    c = components(stage)[name]
    assert c.equations.strip(), "cite the equation it implements"
    cfg = c.config()
    assert getattr(cfg, DISCRIMINATORS[stage]) == name                # the discriminator selects it
    for b in c.state:
        assert b.width in (1, 3, 4, 9) and b.unit.strip() and b.name.isidentifier()
    if stage != "plan":
        assert (c.fn.py_func.__doc__ or "").strip(), "the lane function documents its law"
    assert set(c.channels.values()) <= set(c.writes)


@pytest.mark.parametrize("stage,name", ALL)
def test_parameter_row(stage, name):
    s = _scenario_with(stage, name)
    rs = qs.build(s).groups[0]
    row = rs.params[stage][0] if stage != "plan" else np.zeros(1)
    assert row.ndim == 1 and row.size >= 1
    assert not np.isnan(row).any()                                    # inf marks a disabled safeguard, never NaN


@pytest.mark.parametrize("stage,name", [a for a in ALL if a[0] == "plan"])
def test_plan_reference_is_finite_to_order_4(stage, name):
    s = _scenario_with(stage, name)
    rs = qs.build(s).groups[0]
    t = np.linspace(0.0, max(rs.simulation.duration, 1.0), 97)
    d = rs.leader(t, order=4)
    assert d.shape == (5, t.size, 3) and np.isfinite(d).all()


@pytest.mark.parametrize("stage,name", LANE)
def test_lane_function_writes_and_reads_only_what_it_declares(stage, name):
    s = _scenario_with(stage, name)
    rs = qs.build(s).groups[0]
    comp = rs.composition
    c = comp.components[stage]
    rng = np.random.default_rng(0)
    x = rs.x0[0].copy()
    x[1:, 0:6] += rng.uniform(-0.3, 0.3, (x.shape[0] - 1, 6))         # followers off their references
    n1 = x.shape[0]
    sg = np.zeros((n1, N_BUS))
    dx = np.zeros_like(x)
    t = 1.0
    lead = rs.leader(t, order=4)[:, :]
    h = np.zeros((5, 3))
    for i in range(n1):
        plan_row(t, sg[i], i, np.ascontiguousarray(lead), rs.h_breaks, rs.h_coeffs, yaw_rows(rs.yaw[0]), h)
    indptr, indices, weights = rs.topology.csr()
    off = comp.offsets
    vp = np.ascontiguousarray(rs.params["vehicle"][0])
    wk = np.zeros(N_WORK)
    i = 1

    def call(st, sg_, dx_):
        cc = comp.components[st]
        cc.fn(i, t, x, dx_, sg_, np.ascontiguousarray(rs.params[st][0]), off[st], indptr, indices, weights, vp, wk)

    for st in STATE_ORDER[1:] + ("vehicle",):
        if st != stage:
            call(st, sg, dx)
            continue
        sg0, dx0 = sg.copy(), dx.copy()
        call(st, sg, dx)
        own = set(range(off[st], off[st] + c.n_state))
        changed_sig = {int(k) for k in np.flatnonzero((sg != sg0).any(axis=0))}
        changed_dx = {int(k) for k in np.flatnonzero((dx != dx0).any(axis=0))}
        assert changed_sig <= _cols(c.writes), f"writes undeclared signals {sorted(changed_sig - _cols(c.writes))}"
        assert changed_dx <= own, f"writes derivatives of other components' state {sorted(changed_dx - own)}"
        assert np.isfinite(sg[:, sorted(_cols(c.writes))]).all() and np.isfinite(dx[:, sorted(own)]).all()
        # perturb every bus column it neither reads nor writes: its outputs must not move
        free = sorted(set(range(N_BUS)) - _cols(c.reads) - _cols(c.writes))
        sg1, dx1 = sg0.copy(), dx0.copy()
        sg1[:, free] += rng.uniform(0.5, 2.0, (n1, len(free)))
        call(st, sg1, dx1)
        w = sorted(_cols(c.writes))
        np.testing.assert_array_equal(sg1[:, w], sg[:, w], err_msg="it reads an undeclared signal")
        np.testing.assert_array_equal(dx1[:, sorted(own)], dx[:, sorted(own)], err_msg="it reads an undeclared signal")
        break


def test_a_template_composition_flies():
    """The templates together (saturated consensus, bounded tracking, SE(3) without feed-forward,
    thrust lag, rigid body with linear drag, waypoint leader) form a closed loop that converges."""
    s = qs.load("methods-on-rigid-body", {
        "batch": None, "simulation.duration": 12.0,
        "leader": {"kind": "waypoints", "waypoints": [[-15, 0, 1], [-10, 0, 1.5]], "segment_duration": 6.0},
        "coordination": {"protocol": "saturated-linear"}, "position_law": {"law": "saturated-tracking"},
        "attitude_law": {"law": "se3-no-feedforward", "kR": 1.0, "kw": 0.1},
        "actuation": {"model": "thrust-lag"}, "vehicle": {"model": "rigid-body-linear-drag"}})
    ds = qs.simulate(qs.build(s))
    m = qs.analyse(ds, s)["runs"][0]
    assert m["status"] == 0 and m["final_formation_error_m"] < 0.05, m


def test_a_component_that_writes_a_plan_signal_is_refused():
    """The composed loop evaluates ``plan.*`` once per stage time: a component may not write them."""
    from dataclasses import replace

    from quadswarm.components import register
    base = components("position")["se3-tracking"]
    rogue = replace(base, name="rogue-plan-writer", writes=base.writes + ("plan.position",))
    with pytest.raises(ValueError, match=r"writes plan\.position: plan\.\* signals are written by the plan stage only"):
        register(rogue)
    assert "rogue-plan-writer" not in components("position")


@pytest.mark.parametrize("change,match", [
    ({"prescribe_inputs": ("state", "plan.no_such")}, r"prescribe input 'plan.no_such' is not a signal"),
    ({"prescribe_outputs": ("dstate",)}, r"prescribe output 'dstate' is not a signal or 'state'"),
])
def test_a_lane_prescribe_law_names_known_inputs_and_outputs(change, match):
    from dataclasses import replace

    from quadswarm.components import register
    base = components("vehicle")["euler-drag"]
    with pytest.raises(ValueError, match=match):                 # refused when the component is declared
        register(replace(base, name="rogue-prescribe", lane=replace(base.lane, **change)))
    with pytest.raises(ValueError, match=r"needs the prescribe hook"):
        register(replace(base, name="rogue-prescribe", prescribe=None))
    assert "rogue-prescribe" not in components("vehicle")


def test_yaw_rows_append_the_cosine_and_sine_and_the_wind():
    yaw = np.array([[[0.3, 0.1, 0.0], [-2.0, 0.0, 0.5]]])
    out = yaw_rows(yaw)
    assert out.shape == (1, 2, 8)
    np.testing.assert_array_equal(out[..., :3], yaw)
    np.testing.assert_allclose(out[..., 3], np.cos(yaw[..., 0]), rtol=0, atol=1e-16)
    np.testing.assert_allclose(out[..., 4], np.sin(yaw[..., 0]), rtol=0, atol=1e-16)
    np.testing.assert_array_equal(out[..., 5:], 0.0)                  # still air
    w = yaw_rows(yaw, np.array([[[1.0, -2.0, 0.5]]]))
    np.testing.assert_array_equal(w[..., 5:], np.broadcast_to([1.0, -2.0, 0.5], (1, 2, 3)))
