"""The scenario the real-conditions tests share (network, wind, faults, sensors): paper 000's composition
(Euler-angle vehicle, PID, linear consensus) on its ring of four followers, the leader linked to 1, with one
batch-free run recorded in float64 -- one compiled kernel for all of them."""

from quadswarm.scenarios import load_scenario, with_overrides
from quadswarm.scenarios.loader import parse_scenario

SQUARE = [[0.5, 0.5, 0.0], [-0.5, 0.5, 0.0], [-0.5, -0.5, 0.0], [0.5, -0.5, 0.0]]      # at their offsets
SPREAD = [[3.8, 4.6, 0.0], [4.4, 4.0, 0.0], [3.2, 3.2, 0.0], [4.8, 3.6, 0.0]]          # the (3, 5) m start


def ring(record: list[str], positions=SQUARE, duration: float = 2.0, **over):
    """The ring scenario recording ``record`` from ``positions``, with the dotted-path overrides ``over``."""
    d = load_scenario("paper-000-comparison").model_dump(mode="json")
    d["batch"] = None
    d["initial"] = {"positions": positions}
    d["coordination"] = {"protocol": "linear", "kv": 3.6, "kp": 4.2}
    d["simulation"].update({"dt": 0.002, "duration": duration, "record": record, "record_dtype": "float64",
                            "record_rate_hz": 100.0})
    s = parse_scenario(d, source="test")
    return with_overrides(s, over) if over else s
