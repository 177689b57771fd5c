"""The pair laws that declare ``pair_antisymmetric``: ``pair(b, a) == -pair(a, b)`` exactly.

The generated kernel's edge pass (quadswarm.sim.generated) evaluates such a law once per edge and gives
the second endpoint the negated value; the sums are then the slot pass's bit for bit only if the property
holds exactly (not to rounding), so it is checked on inputs that stress it: disagreements of every
magnitude from 1e-300 to 1e3, exact zeros, equal lanes, and every protocol's exponents.  Signed zeros
count as equal: a sum that starts at ``0.0`` gives ``+0`` for either sign of a zero term.
"""

import numpy as np
import pytest

from quadswarm.components import STAGES, components
from quadswarm.coordination.components import (
    FiniteTimeCoordination,
    FixedTimeCoordination,
    LinearCoordination,
    consensus_row,
)


def _declared():
    return [(st, name, c) for st in STAGES for name, c in components(st).items()
            if c.lane is not None and c.lane.pair_antisymmetric]


def _width(name: str, comp) -> int:
    if name == "state":
        return sum(b.width for b in comp.state)
    return {"pv": 6, "x": 18}.get(name, 3)


def _lane_values(rng, comp, scale):
    vals = []
    for name in comp.lane.pair_inputs:
        w = _width(name, comp)
        v = rng.uniform(-1, 1, w) * scale
        v[rng.random(w) < 0.2] = 0.0
        vals.append(v)
    return vals


def _rows(stage: str, name: str) -> list[np.ndarray]:
    if stage == "coordinate":
        cfgs = [FixedTimeCoordination(alpha1=3.0, beta1=0.6, alpha2=3.5, beta2=0.7, p=4, q=5),
                FixedTimeCoordination(alpha1=1.0, beta1=2.0, alpha2=1.5, beta2=0.5, p=2, q=7,
                                      mapping="M3"),
                FiniteTimeCoordination(k1=1.0, k2=2.0, gamma1=0.6),
                FiniteTimeCoordination(k1=1.0, k2=2.0, gamma1=0.3, variant="34-B"),
                LinearCoordination(kp=1.0, kv=2.0)]
        return [consensus_row(c) for c in cfgs if c.protocol == name]
    return [np.array([1.3, 0.7])]


def test_some_laws_declare_it():
    names = {(st, name) for st, name, _ in _declared()}
    assert {("coordinate", "fixed-time"), ("coordinate", "finite-time"), ("coordinate", "linear"),
            ("position", "distributed-formation")} <= names


def _asymmetric_pairs(pair, comp, rows, rng) -> tuple[int, int]:
    """(pairs checked, pairs with ``pair(b, a) != -pair(a, b)``) over random lanes of every magnitude."""
    checked = bad = 0
    for row in rows:
        par = tuple(row)
        for scale in (1e-300, 1e-12, 1e-3, 1.0, 37.0, 1e3):
            for _ in range(40):
                a = _lane_values(rng, comp, scale)
                b = _lane_values(rng, comp, scale)
                if rng.random() < 0.2:                   # two equal lanes: every disagreement exactly 0
                    b = [v.copy() for v in a]
                ab = np.array(pair(*[tuple(v) for v in a], *[tuple(v) for v in b], par))
                ba = np.array(pair(*[tuple(v) for v in b], *[tuple(v) for v in a], par))
                assert ab.shape == (comp.lane.pair_width,)
                assert np.isfinite(ab).all()
                bad += int(not np.array_equal(ba, -ab))  # exact: == compares values (signed zeros equal)
                checked += 1
    return checked, bad


@pytest.mark.parametrize("stage,name,comp", _declared(), ids=lambda v: v if isinstance(v, str) else "")
def test_the_pair_term_is_exactly_antisymmetric(stage, name, comp):
    rows = _rows(stage, name)
    assert rows
    checked, bad = _asymmetric_pairs(comp.lane.pair, comp, rows, np.random.default_rng(11))
    assert checked >= 240 and bad == 0


def test_the_check_finds_a_law_antisymmetric_only_to_rounding():
    """(d_a - d_b)^3 expanded (a^3 - 3 a^2 b + 3 a b^2 - b^3) is antisymmetric in exact arithmetic, not in
    floating point: the check above must see it."""
    comp = components("position")["distributed-formation"]

    def cubed(xi, hpi, hvi, xj, hpj, hvj, par):
        out = []
        for k in range(6):
            a, b = xi[k] - (hpi[k] if k < 3 else hvi[k - 3]), xj[k] - (hpj[k] if k < 3 else hvj[k - 3])
            out.append(a ** 3 - 3 * a * a * b + 3 * a * b * b - b ** 3)
        return tuple(out)

    checked, bad = _asymmetric_pairs(cubed, comp, _rows("position", "distributed-formation"),
                                     np.random.default_rng(11))
    assert bad > checked // 10
