"""``planning_time_s`` of ``planning.components.plan_minco`` measures the planner, not numba.

A cold start is forced cheaply: the planner's compiled functions are replaced by fresh
dispatchers without an on-disk cache, so they compile on their first call.  Nothing may compile
inside the timed part (corridor construction and the MINCO optimisation); the warm-up before it
is reported as ``compile_time_s``.
"""

from __future__ import annotations

import numba
import pytest
from numba.core import event
from numba.core.registry import CPUDispatcher

from quadswarm import _jit
from quadswarm.planning import corridor as corridor_mod
from quadswarm.planning import leader as leader_mod
from quadswarm.planning import minco as minco_mod
from quadswarm.planning import polynomial as polynomial_mod
from quadswarm.planning.components import plan_minco
from quadswarm.scenarios.loader import load_scenario, with_overrides

#: the penalty kernel (and its helper) was already compiled before the timer, and compiling it
#: afresh costs ~3 s: it keeps its cache; every other compiled planning function starts cold
_KEEP = {"_penalty_kernel", "_sl1"}


def _small_forest():
    return with_overrides(load_scenario("paper-002-forest"), {
        "obstacles.count": 6, "leader.corridor.resolution": 0.25, "leader.planner.max_iter": 10})


def _force_cold(monkeypatch) -> list[str]:
    names = []
    for mod in (leader_mod, minco_mod, polynomial_mod, corridor_mod):
        for name, obj in list(vars(mod).items()):
            if isinstance(obj, CPUDispatcher) and name not in _KEEP and obj.py_func.__module__ == mod.__name__:
                fresh = numba.njit(cache=False, fastmath=_jit.FASTMATH, error_model="numpy")(obj.py_func)
                monkeypatch.setattr(mod, name, fresh)
                names.append(f"{mod.__name__}.{name}")
    return names


class _Compiles(event.Listener):
    """Names of the functions numba compiles while ``active``."""

    def __init__(self):
        self.active = False
        self.seen: list[str] = []

    def on_start(self, ev):
        if self.active:
            d = ev.data.get("dispatcher")
            self.seen.append(getattr(getattr(d, "py_func", None), "__qualname__", str(d)))

    def on_end(self, ev):
        pass


def test_nothing_compiles_inside_the_timed_planning(monkeypatch):
    forced = _force_cold(monkeypatch)
    assert any(n.endswith("_beta_all_kernel") for n in forced)
    rec = _Compiles()
    # the timed part of plan_minco: the corridor and the optimisation, called through these modules
    for mod, name in ((corridor_mod, "build_corridor"), (leader_mod, "plan_leader")):
        orig = getattr(mod, name)

        def timed(*a, _orig=orig, **k):
            rec.active = True
            try:
                return _orig(*a, **k)
            finally:
                rec.active = False

        monkeypatch.setattr(mod, name, timed)
    event.register("numba:compile", rec)
    try:
        first = plan_minco(_small_forest()).result
        second = plan_minco(_small_forest()).result
    finally:
        event.unregister("numba:compile", rec)
    assert rec.seen == [], f"compiled inside the timed planning: {rec.seen}"
    # both times are reported; the first warm-up compiled the forced-cold functions (>= tens of ms
    # each), the second only re-ran the warm-up plan
    assert first.compile_time_s > second.compile_time_s > 0.0
    assert first.planning_time_s > 0.0 and second.planning_time_s > 0.0
    # same work in both calls: the planning times agree within a factor (loose: a shared machine)
    assert first.planning_time_s < 3.0 * second.planning_time_s + 0.05
    assert first.iterations == second.iterations


def test_compile_time_is_in_the_metrics_and_the_plan_attribute(tmp_path):
    import json

    from quadswarm import pipeline

    s = with_overrides(_small_forest(), {"simulation.duration": 0.05, "simulation.extend_to_plan_s": None,
                                         "batch": None})
    ds, summary = pipeline.run(s, tmp_path, figures=False)
    plan = summary["plan"]
    assert plan["planning_time_s"] > 0.0 and plan["compile_time_s"] >= 0.0
    attr = json.loads(ds.attrs["plan"])
    assert attr["planning_time_s"] == pytest.approx(plan["planning_time_s"])
    assert attr["compile_time_s"] == pytest.approx(plan["compile_time_s"])
