"""The communication network between neighbours: transport delay, packet loss, message rate, range.

Both papers assume that every agent reads its neighbours' states instantly.  With a ``network``
section, the coupled law of a composition (the consensus neighbour terms, paper 000 eqs. (7)-(8),
(34), linear) reads them from **packets** instead (docs/robustness.md):

* every ``every`` steps (``message_rate_hz``, default every step) each agent sends a packet: the
  columns its neighbours' pair terms read (its virtual state and formation offset), stamped with its
  index ``k``;
* on each directed link ``j -> i`` packet ``k`` is lost with probability ``loss`` (Bernoulli), or by a
  two-state Gilbert-Elliott chain advanced once per packet (``burst``: ``P(good -> bad)``,
  ``P(bad -> good)``, the loss probability in each state), or when the link is out of range
  (``range_m``) at the send time;
* a packet that is not lost arrives ``delay_s`` later plus a uniform random jitter in
  ``[0, jitter_s]`` (rounded to steps); the receiver keeps the **newest** packet it has (by send index:
  a packet overtaken by a newer one is discarded) and holds it until a newer one arrives;
* the pair term of link ``j -> i`` reads ``j``'s columns from that packet and ``i``'s own either now
  (``own_state: current``) or from the same send time (``same-time``: both sides delayed alike, the model
  of Olfati-Saber & Murray 2004 under which the first-order consensus ``x' = -k H x(t - tau)`` is
  stable iff ``tau < pi / (2 k lambda_max(H))``);
* a link whose agents are farther apart than ``range_m`` (real positions, now) has weight 0: the graph
  follows the distances.

Random draws come from a counter-based hash (quadswarm.counter_rng) of ``(seed, receiver, sender, packet, kind)``,
so a run's network is the same whatever the batch it shares, the chunks or the threads.  Every agent
knows its neighbours' initial states (packet 0 is delivered at t = 0).  An ideal network (no delay,
no loss, no rate, no range) is switched off: the composition runs exactly as without the section.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from ._jit import njit, njit_borrowed, njit_inline
from .config import PositiveFloat, Strict
from .counter_rng import uniform
from .errors import ConfigError

__all__ = ["NetworkConfig", "BurstLoss", "network_row", "state_width", "N_NET", "network_step",
           "network_init", "check_memory", "net_offsets",
           "network_lanes", "MAX_LANES_NETWORK"]

# columns of the network row (one per run set)
NT_ON = 0          # 1.0: the network is simulated
NT_DELAY = 1       # transport delay, steps
NT_JITTER = 2      # largest random extra delay, steps
NT_EVERY = 3       # message period, steps
NT_LOSS = 4        # Bernoulli loss probability (Gilbert-Elliott: in the good state)
NT_GE = 5          # 1.0: Gilbert-Elliott losses
NT_P_GB = 6        # P(good -> bad) per packet
NT_P_BG = 7        # P(bad -> good) per packet
NT_LOSS_BAD = 8    # loss probability in the bad state
NT_SAME = 9        # 1.0: the own state from the packet's send time
NT_RANGE = 10      # link range, m (1e300: none)
NT_DEPTH = 11      # packets kept per agent (the ring of sent packets)
N_NET = 12

#: lanes per group with a network (the packet rings are ~600 floats per lane at 50 ms: a smaller group keeps
#: a step's working set in L2; measured in benchmarks/throughput.py --cases paper-000-network)
MAX_LANES_NETWORK = 256
_SALT_LOSS, _SALT_GE, _SALT_JITTER = 1, 2, 3


class BurstLoss(Strict):
    """Gilbert-Elliott bursty loss: a good/bad chain per directed link, advanced once per packet."""

    p_good_to_bad: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
    p_bad_to_good: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)]
    loss_good: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 0.0
    loss_bad: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 1.0

    @property
    def mean_loss(self) -> float:
        """The stationary loss fraction ``pi_good loss_good + pi_bad loss_bad``."""
        pb = self.p_good_to_bad / (self.p_good_to_bad + self.p_bad_to_good)
        return (1.0 - pb) * self.loss_good + pb * self.loss_bad


class NetworkConfig(Strict):
    """Imperfect communication between neighbours (module docstring)."""

    delay_s: Annotated[float, Field(ge=0, le=10, allow_inf_nan=False)] = 0.0
    jitter_s: Annotated[float, Field(ge=0, le=10, allow_inf_nan=False)] = 0.0
    loss: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = 0.0
    burst: BurstLoss | None = None
    message_rate_hz: PositiveFloat | None = None
    own_state: Literal["current", "same-time"] = "current"
    range_m: PositiveFloat | None = None
    seed: Annotated[int, Field(ge=0, lt=2**62)] = 0

    @model_validator(mode="after")
    def _one_loss(self) -> NetworkConfig:
        if self.burst is not None and self.loss != 0.0:
            raise ValueError("loss: set either a Bernoulli loss or a burst model, not both")
        return self

    @property
    def ideal(self) -> bool:
        """No delay, no loss, no rate limit, no range: the network is switched off."""
        return (self.delay_s == 0.0 and self.jitter_s == 0.0 and self.loss == 0.0 and self.burst is None
                and self.message_rate_hz is None and self.range_m is None)


def _steps(seconds: float, dt: float) -> int:
    return int(round(seconds / dt))


def network_row(net: NetworkConfig | None, dt: float) -> np.ndarray:
    """The network row ``(N_NET,)`` of a run set (``NT_ON = 0`` for no or an ideal network)."""
    row = np.zeros(N_NET)
    row[NT_EVERY] = 1.0
    row[NT_RANGE] = 1e300
    row[NT_DEPTH] = 1.0
    if net is None or net.ideal:
        return row
    every = 1
    if net.message_rate_hz is not None:
        if net.message_rate_hz * dt > 1.0 + 1e-9:
            raise ConfigError("network.message_rate_hz", "must not exceed the integration rate 1/dt")
        every = max(1, _steps(1.0 / net.message_rate_hz, dt))
    delay, jitter = _steps(net.delay_s, dt), _steps(net.jitter_s, dt)
    row[NT_ON] = 1.0
    row[NT_DELAY] = delay
    row[NT_JITTER] = jitter
    row[NT_EVERY] = every
    if net.burst is not None:
        b = net.burst
        row[NT_GE] = 1.0
        row[NT_LOSS], row[NT_P_GB], row[NT_P_BG], row[NT_LOSS_BAD] = b.loss_good, b.p_good_to_bad, b.p_bad_to_good, \
            b.loss_bad
    else:
        row[NT_LOSS] = net.loss
    row[NT_SAME] = 1.0 if net.own_state == "same-time" else 0.0
    row[NT_RANGE] = net.range_m if net.range_m is not None else 1e300
    row[NT_DEPTH] = (delay + jitter) // every + 4
    return row


def state_width(row: np.ndarray, n_slots: int, n_cols: int) -> int:
    """Floats of network state per lane (1 when the network is off)."""
    if row[NT_ON] == 0.0:
        return 1
    return int(_layout_k(row, n_slots, n_cols)[-1])


def check_memory(row: np.ndarray, n_runs: int, n_agents: int, n_slots: int, n_cols: int) -> None:
    """Refuse a network state that cannot fit in memory (the ring of sent packets is per agent)."""
    w = state_width(row, n_slots, n_cols)
    need = 8.0 * w * n_runs * n_agents
    if need > 8e9:
        raise ConfigError("network.delay_s", f"the packet buffers need {need / 1e9:.3g} GB "
                          f"({int(row[NT_DEPTH])} packets in flight per agent); lower the delay or the message "
                          "rate, or split the batch")


# ----------------------------------------------------------------------------- the kernel's network pass
@njit_inline
def _layout_k(NET, n_slots, nc):
    depth = int(NET[NT_DEPTH])
    s = max(n_slots, 1)
    rx = depth * nc
    rxo = rx + s * nc
    rxk = rxo + s * nc
    ge = rxk + s
    arr = ge + s
    return 0, rx, rxo, rxk, ge, arr, arr + s * depth + 2


@njit_borrowed
def network_init(XS, PL, NS, NBR, n_slots, nl, row, cols_arr, cols_row, NET):
    """Packet 0 (the initial states) sent and delivered on every link; the Gilbert-Elliott chains good."""
    nc = cols_arr.size
    h0, rx0, rxo0, rxk0, ge0, arr0, width = _layout_k(NET, n_slots, nc)
    for q in range(nl):
        for c in range(width):
            NS[c * row + q] = 0.0
        for g in range(nc):
            src = XS if cols_arr[g] == 0 else PL
            NS[(h0 + g) * row + q] = src[cols_row[g] * row + q]
    for sl in range(n_slots):
        for q in range(nl):
            j = NBR[sl * row + q]
            for g in range(nc):
                NS[(rx0 + sl * nc + g) * row + q] = NS[(h0 + g) * row + j]
                NS[(rxo0 + sl * nc + g) * row + q] = NS[(h0 + g) * row + q]


@njit_borrowed
def network_lanes(runs, seeds, m, n1, AG, SEED):
    """Per lane: its agent index ``AG`` and its run's network seed ``SEED`` (no divisions in the step)."""
    for i in range(n1):
        for k in range(m):
            AG[i * m + k] = i
            SEED[i * m + k] = seeds[runs[k]]


@njit_borrowed
def network_step(s, XS, PL, NS, NBR, NW, WEFF, n_slots, nl, row, AG, SEED, cols_arr, cols_row, NET):
    """The network at the start of global step ``s`` (module docstring): send, decide each packet's fate
    on each link (lost, or its arrival step), deliver the newest arrived packet of every link, and the
    links' weights ``WEFF`` (``NW`` while in range).

    ``XS (S * row,)``, ``PL`` the lane rows at the step's start (the leader prescribed); ``NS`` the
    lanes' network state (``width * row``, :func:`state_width`); ``NBR``/``NW`` the neighbour slots;
    ``AG``/``SEED`` from :func:`network_lanes`; ``cols_arr``/``cols_row`` the pair term's columns
    (0: state, 1: plan; row).  A packet's random draws (loss, Gilbert-Elliott transition, jitter) are
    made once, when it is sent, keyed by ``(seed, receiver, sender, packet)``.
    """
    every = int(NET[NT_EVERY])
    delay = int(NET[NT_DELAY])
    jit = int(NET[NT_JITTER])
    ge_on = NET[NT_GE] > 0.5
    p_loss = NET[NT_LOSS]
    p_gb, p_bg, p_bad = NET[NT_P_GB], NET[NT_P_BG], NET[NT_LOSS_BAD]
    draw_loss = ge_on or p_loss > 0.0
    rng2 = NET[NT_RANGE] * NET[NT_RANGE]
    same = NET[NT_SAME] > 0.5
    nc = cols_arr.size
    h0, rx0, rxo0, rxk0, ge0, arr0, width = _layout_k(NET, n_slots, nc)
    depth = int(NET[NT_DEPTH])
    sent_c, got_c = width - 2, width - 1
    newest = s // every                       # the newest packet sent by now (this step's, when s % every == 0)
    if s % every == 0 and s > 0:
        slot = newest % depth
        for g in range(nc):
            src = XS if cols_arr[g] == 0 else PL
            o = (h0 + slot * nc + g) * row
            r = cols_row[g] * row
            for q in range(nl):
                NS[o + q] = src[r + q]
        for sl in range(n_slots):
            for q in range(nl):
                j = NBR[sl * row + q]
                seed = SEED[q]
                link = AG[q] * 1048576 + AG[j]
                bad = NS[(ge0 + sl) * row + q] > 0.5
                if ge_on:
                    u = uniform(seed, link, newest, _SALT_GE)
                    bad = (u < p_gb) if not bad else not (u < p_bg)
                    NS[(ge0 + sl) * row + q] = 1.0 if bad else 0.0
                lost = False
                if draw_loss:
                    lost = uniform(seed, link, newest, _SALT_LOSS) < (p_bad if bad else p_loss)
                d = 0.0
                for a in range(3):
                    e = XS[a * row + q] - XS[a * row + j]
                    d += e * e
                lost = lost or d > rng2
                jt = 0
                if jit > 0:
                    jt = int(uniform(seed, link, newest, _SALT_JITTER) * (jit + 1))
                NS[(arr0 + sl * depth + slot) * row + q] = -1.0 if lost else float(newest * every + delay + jt)
                if NW[sl * row + q] != 0.0:
                    NS[sent_c * row + q] += 1.0
    kmax = (s - delay) // every if s >= delay else -1
    span = jit // every + 1
    for sl in range(n_slots):
        for q in range(nl):
            j = NBR[sl * row + q]
            have = int(NS[(rxk0 + sl) * row + q])
            kmin = max(have + 1, kmax - span, newest - depth + 1)
            take = -1
            for kk in range(kmax, kmin - 1, -1):
                at = NS[(arr0 + sl * depth + kk % depth) * row + q]
                if at >= 0.0 and at <= s:
                    take = kk
                    break
            if take > have:
                hs = take % depth
                for g in range(nc):
                    NS[(rx0 + sl * nc + g) * row + q] = NS[(h0 + hs * nc + g) * row + j]
                if same:                  # the own columns of the same send time (read only then)
                    for g in range(nc):
                        NS[(rxo0 + sl * nc + g) * row + q] = NS[(h0 + hs * nc + g) * row + q]
                NS[(rxk0 + sl) * row + q] = float(take)
                if NW[sl * row + q] != 0.0:
                    NS[got_c * row + q] += 1.0
            d = 0.0
            for a in range(3):
                e = XS[a * row + q] - XS[a * row + j]
                d += e * e
            WEFF[sl * row + q] = NW[sl * row + q] if d <= rng2 else 0.0


def net_offsets(NET, n_slots, nc):
    """``(rx, rx_own)``: the first columns of the received packets' blocks in the per-lane network state."""
    lay = _layout_k(NET, n_slots, nc)
    return lay[1], lay[2]


net_offsets = njit(net_offsets)
