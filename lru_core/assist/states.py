"""Per-joint states (green / amber / red), the overall verdict and its reasons.

Rules (issue 10), per joint:

* **red**: the required value is outside the joint's limits now, or the pose is not usable
  (status not OK, output gate off, console link lost: an *instant event*);
* **amber**: the margin to a limit is inside the amber zone, or the predicted extreme over
  ``warn_s`` (widened by ``uncertainty_sigmas``·σ) leaves the limits, or the required rate is
  above the joint's rate limit. The predicted extreme entering the amber zone counts too: a
  wave crest that touches the zone once per period would otherwise flash amber and green
  with every wave;
* **green**: otherwise.

A state rises at once and falls back (red → amber → green) only after the lower state has
held for ``clear_hold_s``, so a wave trough does not flash green between two amber crests.
A joint that turns red straight from green with no instant event moved faster than the
prediction could see; it is still red (no false calm) and its reason says it came without
warning. Overall: ``NOT POSSIBLE`` if any joint is red or an instant event holds, ``MARGINAL``
if any joint is amber, ``LANDING POSSIBLE`` otherwise; reasons are listed worst first.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .gangway import JOINTS, GangwayModel

GREEN, AMBER, RED = "green", "amber", "red"
_RANK = {GREEN: 0, AMBER: 1, RED: 2}
POSSIBLE, MARGINAL, NOT_POSSIBLE = "LANDING POSSIBLE", "MARGINAL", "NOT POSSIBLE"
_SCALE = np.array([1.0, 180.0 / np.pi, 180.0 / np.pi, 180.0 / np.pi])
_UNIT = ("m", "°", "°", "°")
_RATE_UNIT = ("m/s", "°/s", "°/s", "°/s")


def _fmt(joint: int, value: float) -> str:
    digits = 2 if joint == 0 else 1
    return f"{value * _SCALE[joint]:.{digits}f} {_UNIT[joint]}"


@dataclass(frozen=True)
class JointAssessment:
    """One joint's required value, margins, prediction and state (SI inside)."""

    name: str
    value: float
    rate: float
    sigma: float
    lower: float
    upper: float
    amber_zone: float
    margin: float
    """Distance to the nearer limit (negative outside the limits)."""
    predicted_low: float
    predicted_high: float
    raw_state: str
    """The state by the rules at this instant."""
    state: str
    """The state shown (``raw_state`` after the fall-back hold)."""
    reasons: tuple[str, ...]


def raw_joint_state(
    model: GangwayModel,
    joint: int,
    value: float,
    rate: float,
    predicted_low: float,
    predicted_high: float,
    instant_event: str | None,
) -> tuple[str, list[str]]:
    """The rules above for one joint: (state, reasons)."""
    name = JOINTS[joint]
    lo, hi = model.lower[joint], model.upper[joint]
    if instant_event is not None:
        return RED, [f"{name}: {instant_event}"]
    if not np.isfinite(value):
        return RED, [f"{name}: no solution"]
    if value < lo or value > hi:
        limit = lo if value < lo else hi
        return RED, [f"{name} {_fmt(joint, value)} beyond its {_fmt(joint, limit)} limit"]
    reasons: list[str] = []
    margin = min(value - lo, hi - value)
    if margin < model.amber[joint]:
        reasons.append(
            f"{name} {_fmt(joint, margin)} from its limit (amber zone {_fmt(joint, model.amber[joint])})"
        )
    zone = model.amber[joint]
    if predicted_high > hi:
        reasons.append(
            f"{name} predicted to reach {_fmt(joint, predicted_high)} (limit {_fmt(joint, hi)})"
        )
    elif predicted_high > hi - zone and margin >= zone:
        reasons.append(
            f"{name} predicted to reach {_fmt(joint, predicted_high)} "
            f"(amber zone from {_fmt(joint, hi - zone)})"
        )
    if predicted_low < lo:
        reasons.append(
            f"{name} predicted to reach {_fmt(joint, predicted_low)} (limit {_fmt(joint, lo)})"
        )
    elif predicted_low < lo + zone and margin >= zone:
        reasons.append(
            f"{name} predicted to reach {_fmt(joint, predicted_low)} "
            f"(amber zone from {_fmt(joint, lo + zone)})"
        )
    if np.isfinite(rate) and abs(rate) > model.rate_limit[joint]:
        unit = _RATE_UNIT[joint]
        reasons.append(
            f"{name} rate {abs(rate) * _SCALE[joint]:.2f} {unit} above its "
            f"{model.rate_limit[joint] * _SCALE[joint]:.2f} {unit} limit"
        )
    return (AMBER if reasons else GREEN), reasons


@dataclass
class _Hold:
    shown: str = GREEN
    below_since: float | None = None
    was_warned: bool = False


@dataclass
class StateTracker:
    """The shown state per joint: rises at once, falls back after ``clear_hold_s``."""

    clear_hold_s: float
    _holds: dict[str, _Hold] = field(default_factory=lambda: {j: _Hold() for j in JOINTS})

    def reset(self) -> None:
        self._holds = {j: _Hold() for j in JOINTS}

    def update(self, joint: str, raw: str, t: float, instant: bool) -> tuple[str, bool]:
        """(shown state, sudden): ``sudden`` when it turned red from green with no event."""
        hold = self._holds[joint]
        sudden = False
        if _RANK[raw] >= _RANK[hold.shown]:
            if raw == RED and hold.shown == GREEN and not instant:
                sudden = True
            hold.shown = raw
            hold.below_since = None
        else:
            if hold.below_since is None:
                hold.below_since = t
            if t - hold.below_since >= self.clear_hold_s:
                hold.shown = raw
                hold.below_since = t
        return hold.shown, sudden


@dataclass(frozen=True)
class Verdict:
    verdict: str
    state: str
    reasons: tuple[str, ...]


def overall_verdict(
    assessments: list[JointAssessment], instant_events: list[str], no_point: bool
) -> Verdict:
    """Worst joint state plus the instant events, with the reasons worst first."""
    if no_point:
        return Verdict(NOT_POSSIBLE, RED, ("no landing point set",))
    reasons: list[str] = list(instant_events)
    for rank in (RED, AMBER):
        for a in assessments:
            if a.state == rank:
                reasons.extend(r for r in a.reasons if r not in reasons)
    # A joint shown above its raw state by the fall-back hold: say why it is still shown so.
    for a in assessments:
        if _RANK[a.state] > _RANK[a.raw_state]:
            reasons.append(f"{a.name} held {a.state} (cleared less than the hold time ago)")
    worst = max((a.state for a in assessments), key=_RANK.__getitem__, default=GREEN)
    if instant_events:
        worst = RED
    verdict = {GREEN: POSSIBLE, AMBER: MARGINAL, RED: NOT_POSSIBLE}[worst]
    return Verdict(verdict, worst, tuple(reasons))
