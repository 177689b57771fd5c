"""The signal bus: the named per-agent signals through which pipeline stages talk.

Every stage of a composed closed loop (``docs/architecture.md``, "Stages and signals") reads
and writes these signals, one row per agent, in the per-run bus array ``sg (N+1, N_BUS)``
(float64; agent 0 is the leader).  A signal occupies ``width`` consecutive columns from its
offset (module constants below).  The layout is fixed, so compiled stage functions address
signals by constant offsets; a composition records only the signals its components write.

=====================  =====  =========  ==========================================================
signal                 width  unit       meaning (written by)
=====================  =====  =========  ==========================================================
plan.position          3      m          ``p0*(t) + h_i*(t)``: the agent's formation target (plan)
plan.velocity          3      m/s        its derivative
plan.acceleration      3      m/s^2      second derivative
plan.jerk              3      m/s^3      third derivative
plan.snap              3      m/s^4      fourth derivative
plan.offset            3      m          ``h_i*(t)`` (``r_i`` of paper 000), 0 for the leader
plan.offset_velocity   3      m/s        ``h_i*'(t)``
plan.offset_accel      3      m/s^2      ``h_i*''(t)``
plan.yaw               3      rad, /s..  ``psi_i*, psi_i*', psi_i*''``
plan.leader_velocity   3      m/s        ``p0*'(t)`` (the same in every row)
plan.yaw_trig          2      1          ``cos psi_i*, sin psi_i*`` (evaluated once, not per law)
plan.leader_accel      3      m/s^2      ``p0*''(t)`` (the same in every row)
plan.wind              3      m/s        the wind at the agent (constant + Dryden turbulence), 0 without one
reference.position     3      m          what the agent's position law tracks (coordinate)
reference.velocity     3      m/s        its velocity (coordinate)
reference.acceleration 3      m/s^2      feed-forward acceleration (coordinate)
reference.jerk         3      m/s^3      feed-forward jerk (coordinate; 0 when unknown)
reference.snap         3      m/s^4      feed-forward snap (coordinate; 0 when unknown)
command.acceleration   3      m/s^2      commanded acceleration ``U`` (position law)
command.thrust_vector  3      m/s^2      desired mass-normalised thrust vector ``A`` (position law)
command.position_error 3      m          the law's position error (position law, diagnostic)
command.velocity_error 3      m/s        the law's velocity error (position law, diagnostic)
command.thrust         1      N          total thrust command (attitude law)
command.torque         3      N m        body torque command (attitude law; eq. (4) units on
                                         the Euler-angle vehicle)
command.attitude       3      rad        desired Euler angles (Euler-angle attitude law)
command.thrust_accel   1      m/s^2      ``c = A . z_B`` (geometric attitude law)
attitude.error         3      1          ``e_R`` (geometric attitude law)
attitude.rate_error    3      rad/s      ``e_omega`` (geometric attitude law)
attitude.psi           1      1          ``Psi = 1/2 tr(I - R*^T R)`` (geometric attitude law)
attitude.guard         1      1          Assumption-4 guard flag (geometric attitude law)
actuator.thrust        1      N          thrust acting on the body (actuate)
actuator.torque        3      N m        torque acting on the body (actuate)
actuator.rotor_raw     4      rpm        unclamped rotor-speed commands (rotor actuator)
actuator.force         3      N          force besides the thrust, body axes (rotor drag; rotor actuator)
=====================  =====  =========  ==========================================================
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Signal", "SIGNALS", "N_BUS", "signal"]


@dataclass(frozen=True)
class Signal:
    """One named per-agent signal of the bus.

    Attributes
    ----------
    name
        Dotted name (``stage.quantity``).
    offset
        First column in the bus row.
    width
        Number of columns.
    unit
        SI unit (per column).
    doc
        One-line meaning.
    """

    name: str
    offset: int
    width: int
    unit: str
    doc: str


_SPEC = (
    ("plan.position", 3, "m", "formation target p0*(t) + h_i*(t)"),
    ("plan.velocity", 3, "m/s", "formation target velocity"),
    ("plan.acceleration", 3, "m/s^2", "formation target acceleration"),
    ("plan.jerk", 3, "m/s^3", "formation target jerk"),
    ("plan.snap", 3, "m/s^4", "formation target snap"),
    ("plan.offset", 3, "m", "formation offset h_i*(t) (r_i of paper 000)"),
    ("plan.offset_velocity", 3, "m/s", "formation offset velocity"),
    ("plan.offset_accel", 3, "m/s^2", "formation offset acceleration"),
    ("plan.yaw", 3, "rad, rad/s, rad/s^2", "yaw reference psi_i* and its derivatives"),
    ("plan.leader_velocity", 3, "m/s", "leader plan velocity p0*'(t)"),
    ("plan.yaw_trig", 2, "1", "cos and sin of the yaw reference psi_i*"),
    ("plan.leader_accel", 3, "m/s^2", "leader plan acceleration p0*''(t)"),
    ("plan.wind", 3, "m/s", "wind velocity at the agent: constant + turbulence (docs/robustness.md)"),
    ("reference.position", 3, "m", "position tracked by the position law"),
    ("reference.velocity", 3, "m/s", "velocity tracked by the position law"),
    ("reference.acceleration", 3, "m/s^2", "feed-forward acceleration"),
    ("reference.jerk", 3, "m/s^3", "feed-forward jerk"),
    ("reference.snap", 3, "m/s^4", "feed-forward snap"),
    ("command.acceleration", 3, "m/s^2", "commanded acceleration U"),
    ("command.thrust_vector", 3, "m/s^2", "desired mass-normalised thrust vector A"),
    ("command.position_error", 3, "m", "position error of the position law"),
    ("command.velocity_error", 3, "m/s", "velocity error of the position law"),
    ("command.thrust", 1, "N", "thrust command"),
    ("command.torque", 3, "N m", "torque command"),
    ("command.attitude", 3, "rad", "desired Euler angles"),
    ("command.thrust_accel", 1, "m/s^2", "mass-normalised thrust c = A . z_B"),
    ("attitude.error", 3, "1", "attitude error e_R"),
    ("attitude.rate_error", 3, "rad/s", "angular-velocity error e_omega"),
    ("attitude.psi", 1, "1", "attitude error function Psi"),
    ("attitude.guard", 1, "1", "Assumption-4 guard: 0 none, 1 thrust-direction fallback, 2 y_C construction"),
    ("actuator.thrust", 1, "N", "thrust acting on the body"),
    ("actuator.torque", 3, "N m", "torque acting on the body"),
    ("actuator.rotor_raw", 4, "rpm", "unclamped rotor-speed commands"),
    ("actuator.force", 3, "N", "force on the body besides the thrust, body axes (rotor drag)"),
)


def _build() -> dict[str, Signal]:
    out: dict[str, Signal] = {}
    off = 0
    for name, width, unit, doc in _SPEC:
        out[name] = Signal(name, off, width, unit, doc)
        off += width
    return out


#: every signal of the bus, by name
SIGNALS: dict[str, Signal] = _build()
#: signals that read as 0 when no stage writes them (a stage may read them without a writer): the force
#: besides the thrust is zero for an actuator that models none (every actuator but the rotor chain)
ZERO_WHEN_UNWRITTEN = frozenset({"actuator.force"})
#: columns of a bus row
N_BUS = sum(s.width for s in SIGNALS.values())


def signal(name: str) -> Signal:
    """The :class:`Signal` called ``name`` (KeyError names the known ones)."""
    try:
        return SIGNALS[name]
    except KeyError:
        raise KeyError(f"unknown signal {name!r}; known: {sorted(SIGNALS)}") from None


# offsets as module constants, for compiled stage functions (numba folds them)
PLAN_POS = SIGNALS["plan.position"].offset
PLAN_VEL = SIGNALS["plan.velocity"].offset
PLAN_ACC = SIGNALS["plan.acceleration"].offset
PLAN_JERK = SIGNALS["plan.jerk"].offset
PLAN_SNAP = SIGNALS["plan.snap"].offset
PLAN_OFF = SIGNALS["plan.offset"].offset
PLAN_OFF_VEL = SIGNALS["plan.offset_velocity"].offset
PLAN_OFF_ACC = SIGNALS["plan.offset_accel"].offset
PLAN_YAW = SIGNALS["plan.yaw"].offset
PLAN_LEAD_VEL = SIGNALS["plan.leader_velocity"].offset
PLAN_YAW_TRIG = SIGNALS["plan.yaw_trig"].offset
PLAN_LEAD_ACC = SIGNALS["plan.leader_accel"].offset
PLAN_WIND = SIGNALS["plan.wind"].offset
REF_POS = SIGNALS["reference.position"].offset
REF_VEL = SIGNALS["reference.velocity"].offset
REF_ACC = SIGNALS["reference.acceleration"].offset
REF_JERK = SIGNALS["reference.jerk"].offset
REF_SNAP = SIGNALS["reference.snap"].offset
CMD_ACC = SIGNALS["command.acceleration"].offset
CMD_A = SIGNALS["command.thrust_vector"].offset
CMD_EP = SIGNALS["command.position_error"].offset
CMD_EV = SIGNALS["command.velocity_error"].offset
CMD_THRUST = SIGNALS["command.thrust"].offset
CMD_TORQUE = SIGNALS["command.torque"].offset
CMD_ATT = SIGNALS["command.attitude"].offset
CMD_C = SIGNALS["command.thrust_accel"].offset
ATT_ER = SIGNALS["attitude.error"].offset
ATT_EW = SIGNALS["attitude.rate_error"].offset
ATT_PSI = SIGNALS["attitude.psi"].offset
ATT_GUARD = SIGNALS["attitude.guard"].offset
ACT_THRUST = SIGNALS["actuator.thrust"].offset
ACT_TORQUE = SIGNALS["actuator.torque"].offset
ACT_ROTOR_RAW = SIGNALS["actuator.rotor_raw"].offset
ACT_FORCE = SIGNALS["actuator.force"].offset
