"""A protocol registered from outside the package runs in a batch: the worked example of
docs/architecture.md, executed as written, then checked against an independent integration."""

import re
from pathlib import Path

import numpy as np
import pytest

DOC = Path(__file__).parents[1] / "docs" / "architecture.md"


def _example() -> str:
    text = DOC.read_text()
    m = re.search(r"<!-- example: register-protocol -->\s*```python\n(.*?)```", text, re.S)
    assert m, "docs/architecture.md lost its worked example"
    return m.group(1)


@pytest.fixture(scope="module")
def example():
    ns: dict = {}
    exec(compile(_example(), str(DOC), "exec"), ns)   # noqa: S102 - the documentation's own code
    return ns


def test_the_worked_example_runs_a_batch_of_100(example):
    ds, summary = example["ds"], example["summary"]
    assert ds.sizes["run"] == 100 and len(summary["runs"]) == 100
    # it ran on the composed engine: the paper-000 kernels, which know only their own protocols, were not used
    assert set(ds.kernel.values) == {"composed"}
    assert all("coordinate=normalized" in c for c in ds.composition.values)
    assert (ds.status.values == 0).all()
    # a bounded law: corrections saturate, so the settling time grows with the initial spread; every draw
    # of the three smaller ranges settles inside the 15 s horizon, and the mean grows from range to range
    by = {}
    for m in summary["runs"]:
        by.setdefault(m["range"], []).append(m["convergence_time_s@0.05"])
    assert all(np.isfinite(by[r]).all() for r in ("(0,2)", "(3,5)", "(5,10)"))
    means = [np.mean(np.minimum(by[r], 15.0)) for r in ("(0,2)", "(3,5)", "(5,10)", "(10,20)")]
    assert all(a < b for a, b in zip(means, means[1:], strict=False)), means


def test_the_registered_law_is_the_one_that_ran(example):
    """The virtual layer depends only on the virtual states and the leader's plan: integrate the
    documented ODE with numpy RK4 for run 0 and compare the recorded virtual positions after 1 s.
    The comparison scenario records float32: tolerance 2 float32 ulps of the ~1-2 m positions
    (float32 eps 1.2e-7, relative); the integrations themselves agree to rounding."""
    ds, s = example["ds"], example["s"]
    rs = example["qs"].build(s).groups[0]
    a = rs.topology.adjacency
    off = rs.h_coeffs[:, 0, :, 0]
    kv, kp = 3.0, 3.0
    x = np.concatenate([rs.x0[0, :, 12:15], rs.x0[0, :, 15:18]], axis=1)   # (N+1, 6): p_hat, v_hat

    def f(t, y):
        d = rs.leader(t, order=2)
        y = y.copy()
        y[0, :3], y[0, 3:] = d[0], d[1]
        p, v = y[:, :3] - off, y[:, 3:]
        dp = p[:, None, :] - p[None, :, :]
        dv = v[:, None, :] - v[None, :, :]
        n = lambda z: z / np.sqrt(1.0 + z * z)  # noqa: E731
        out = np.zeros_like(y)
        out[:, :3] = v - kp * np.einsum("ij,ijk->ik", a, n(dp))
        out[:, 3:] = d[2] - kv * np.einsum("ij,ijk->ik", a, n(dv))
        out[0] = 0.0
        return out

    dt = s.simulation.dt
    t = 0.0
    for _ in range(int(round(1.0 / dt))):
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * (k2 + k3) + k4)
        t += dt
    got = ds.virtual_position.sel(time=1.0, method="nearest").values[0, 1:]
    assert ds.virtual_position.dtype == np.float32
    np.testing.assert_allclose(got, x[1:, :3], rtol=2 * np.finfo(np.float32).eps, atol=1e-9)
