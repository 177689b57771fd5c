"""The agreement check of two backends' results (tests/sim/test_generated.py, test_sampled.py)."""

import numpy as np


def assert_agree(a, r) -> None:
    """Two results of the same runs agree: the statuses, where each channel is recorded, and its values to 1e-9
    of the channel's largest magnitude (at least 1)."""
    assert (a.status.values == r.status.values).all()
    for v in r.data_vars:
        if r[v].dtype.kind != "f" or v.startswith(("plan_", "formation_")):
            continue
        x, y = a[v].values, r[v].values
        assert (np.isnan(x) == np.isnan(y)).all(), v
        ok = ~np.isnan(y)
        # relative to the channel's scale, not element-wise: a small value that is the difference of large
        # ones (a rotor command near its floor: sqrt of a mixer sum that nearly cancels) carries the large
        # ones' rounding (seen 1.5e-9 relative at 905 of ~16 000 rpm)
        scale = max(1.0, float(np.abs(y[ok]).max())) if ok.any() else 1.0
        np.testing.assert_allclose(x[ok], y[ok], rtol=0, atol=1e-9 * scale, err_msg=v)
