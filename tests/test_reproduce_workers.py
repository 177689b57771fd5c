"""`quadswarm reproduce` runs its sections side by side in worker processes (quadswarm.reproduce.run_side_by_side):
the parts come back in the sections' order whatever order the workers finish in, each from its own process, and a
section's error reaches the caller."""
import os
import time
from pathlib import Path

import pytest

from quadswarm.errors import ConfigError
from quadswarm.reproduce import reproduce, run_side_by_side


def _part(name: str, meet: str | None = None) -> str:
    """A stand-in section; with ``meet`` (a directory) it waits until its partner has started too: the two
    can only finish if they run at the same time, in two processes."""
    if name == "bad":
        raise ValueError("section bad failed")
    if meet is not None:
        d = Path(meet)
        (d / name).touch()
        partner = d / ("b" if name == "a" else "a")
        deadline = time.monotonic() + 120
        while not partner.exists():
            if time.monotonic() > deadline:
                raise TimeoutError(f"{name}: its partner never started")
            time.sleep(0.01)
        if name == "a":
            time.sleep(0.5)             # a finishes after b
    return f"{name}:{os.getpid()}"


def test_parts_come_back_in_order_from_two_processes(tmp_path):
    parts = run_side_by_side(_part, [("a", str(tmp_path)), ("b", str(tmp_path)), ("c", None)], 2)
    names = [p.split(":")[0] for p in parts]
    pids = {int(p.split(":")[1]) for p in parts}
    assert names == ["a", "b", "c"] and len(pids) == 2 and os.getpid() not in pids


def test_one_worker_runs_here():
    assert run_side_by_side(_part, [("a",), ("b",)], 1) == [f"a:{os.getpid()}", f"b:{os.getpid()}"]


def test_a_failing_section_raises_in_the_caller():
    with pytest.raises(ValueError, match="section bad failed"):
        run_side_by_side(_part, [("c",), ("bad",)], 2)


def test_bad_workers_and_sections_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="--workers"):
        reproduce(tmp_path, ["methods"], workers=0)
    with pytest.raises(ConfigError, match="SECTION"):
        reproduce(tmp_path, ["paper-001"], workers=2)


_RAN: list[str] = []


def _record(name: str) -> str:
    _RAN.append(name)
    return name.upper()


def test_parts_are_handed_out_heaviest_first_and_come_back_by_key():
    from quadswarm.reproduce.parts import Part, run_parts
    _RAN.clear()
    parts = [Part("s1", "light", _record, {"name": "light"}, 1.0), Part("s1", "heavy", _record, {"name": "heavy"}, 5.0),
             Part("s2", "mid", _record, {"name": "mid"}, 3.0)]
    results, seconds = run_parts(parts, 1)
    assert _RAN == ["heavy", "mid", "light"]
    assert results == {("s1", "light"): "LIGHT", ("s1", "heavy"): "HEAVY", ("s2", "mid"): "MID"}
    assert set(seconds) == set(results) and all(v >= 0.0 for v in seconds.values())
    with pytest.raises(ValueError, match="share"):
        run_parts([parts[0], parts[0]], 1)


def test_parts_run_in_two_processes(tmp_path):
    from quadswarm.reproduce.parts import Part, run_parts
    parts = [Part("x", n, _part, {"name": n, "meet": str(tmp_path)}, w) for n, w in (("a", 2.0), ("b", 1.0))]
    results, _ = run_parts(parts, 2)
    assert {k: v.split(":")[0] for k, v in results.items()} == {("x", "a"): "a", ("x", "b"): "b"}
    assert len({v.split(":")[1] for v in results.values()}) == 2


def test_a_section_named_twice_runs_once(monkeypatch, tmp_path):
    import quadswarm.reproduce as R
    calls = []

    class Fake:
        @staticmethod
        def parts(out, *, draws, progress, quiet):
            calls.append("parts")
            return [R.Part("methods", "all", _record, {"name": "m"}, 1.0)]

        @staticmethod
        def compose(out, results, seconds):
            return results["all"]

    monkeypatch.setattr(R, "_module", lambda name: Fake)
    R.reproduce(tmp_path, ["methods", "methods"], quiet=True, workers=1)
    assert calls == ["parts"] and "M" in (tmp_path / "report.md").read_text()


def test_workers_use_one_blas_thread_unless_the_user_says_otherwise(monkeypatch):
    """The workers start with one BLAS thread (quadswarm._workers: OpenBLAS's spinning threads took CPU from the
    other worker), a user's own setting wins, and this process's environment is left as it was."""
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "3")
    got = run_side_by_side(os.getenv, [("OPENBLAS_NUM_THREADS",), ("MKL_NUM_THREADS",)], 2)
    assert got == ["1", "3"]
    assert "OPENBLAS_NUM_THREADS" not in os.environ and os.environ["MKL_NUM_THREADS"] == "3"
