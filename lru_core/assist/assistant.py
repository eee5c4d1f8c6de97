"""The landing assist, per output: solution, margins, prediction, states, park advice, sea.

One short orchestrator over the stage modules::

    pose ──► gangway.solve ──► states (margins, rules) ──► verdict
      │            ▲                    ▲
      └► PoseHistory ──► prediction ────┘       park (1 Hz) · sea_state (1 Hz)

:meth:`LandingAssist.update` takes one output (the pipeline's :class:`~lru_core.types.Pose`,
e.g. decoded from an ``lru.state`` dict by
:func:`~lru_core.telegrams.json_state.pose_from_json_state`, and the output gate) and returns
a :class:`LandingSolution`
whose :meth:`~LandingSolution.to_json` is what the API and the panel show (degrees at that
edge). No I/O here; the console feeds it from its output listener.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..config.assist import AssistConfig
from ..types import Pose, PoseStatus
from .gangway import (
    JOINT_UNITS,
    JOINTS,
    GangwayModel,
    forward_kinematics,
    inverse_kinematics_batch,
    pivot_in_l,
    solve,
)
from .park import ParkAdvice, park_assist
from .prediction import PoseHistory, predict_extremes
from .sea_state import SeaState, SeaStateEstimator
from .states import (
    AMBER,
    MARGINAL,
    POSSIBLE,
    JointAssessment,
    StateTracker,
    overall_verdict,
    raw_joint_state,
)

GangwayMode = Literal["stowed", "manoeuvring", "landed"]
GANGWAY_MODES = ("stowed", "manoeuvring", "landed")
_TO_EDGE = np.array([1.0, 180.0 / math.pi, 180.0 / math.pi, 180.0 / math.pi])


@dataclass(frozen=True)
class GangwayReport:
    """The gangway's actual joints and mode, as reported by its control system."""

    t: float
    """Time of the report on the output clock, s."""
    joints: NDArray[np.float64]
    """(4,) telescope m, luff, slew, roll rad."""
    mode: GangwayMode

    def __post_init__(self) -> None:
        if self.mode not in GANGWAY_MODES:
            raise ValueError(f"gangway mode must be one of {GANGWAY_MODES}, got {self.mode!r}")
        if np.shape(self.joints) != (4,) or not np.isfinite(self.joints).all():
            raise ValueError("gangway joints must be four finite numbers")


@dataclass(frozen=True)
class ActualGangway:
    mode: str
    joints: NDArray[np.float64]
    difference: NDArray[np.float64]
    """Actual minus required, per joint."""
    tip_l: NDArray[np.float64]
    tip_distance_m: float
    """Distance from the actual tip to the landing point, m."""
    tip_along_boom_m: float
    """The same along the boom (+ = the point is beyond the tip): the tip-force lever."""
    age_s: float
    stale: bool


@dataclass(frozen=True)
class LandingSolution:
    t: float
    status: str
    landing_point: NDArray[np.float64] | None
    joints: tuple[JointAssessment, ...]
    verdict: str
    state: str
    reasons: tuple[str, ...]
    instant_events: tuple[str, ...]
    sudden: tuple[str, ...]
    """Joints that turned red without amber first and without an instant event."""
    prediction_span_s: float
    distance_m: float | None
    """Luff pivot to landing point (= the required telescope), m."""
    horizontal_distance_m: float | None
    park: ParkAdvice | None
    sea: SeaState
    actual: ActualGangway | None
    output_enabled: bool | None

    def to_json(self) -> dict[str, Any]:
        """The API / panel shape: metres and degrees, nan as None."""
        return {
            "t": _num(self.t),
            "status": self.status,
            "output_enabled": self.output_enabled,
            "landing_point": (
                None if self.landing_point is None else [float(v) for v in self.landing_point]
            ),
            "verdict": self.verdict,
            "state": self.state,
            "reasons": list(self.reasons),
            "instant_events": list(self.instant_events),
            "sudden": list(self.sudden),
            "prediction_span_s": _num(self.prediction_span_s),
            "distance_m": _num(self.distance_m),
            "horizontal_distance_m": _num(self.horizontal_distance_m),
            "joints": [self._joint_json(i, a) for i, a in enumerate(self.joints)],
            "park": None if self.park is None else _park_json(self.park),
            "sea_state": self.sea.to_json(),
            "gangway": None if self.actual is None else _actual_json(self.actual),
        }

    def _joint_json(self, i: int, a: Any) -> dict[str, Any]:
        s = _TO_EDGE[i]
        return {
            "name": a.name,
            "unit": JOINT_UNITS[i],
            "value": _num(a.value, s),
            "rate": _num(a.rate, s),
            "sigma": _num(a.sigma, s),
            "lower": _num(a.lower, s),
            "upper": _num(a.upper, s),
            "amber_zone": _num(a.amber_zone, s),
            "margin": _num(a.margin, s),
            "predicted_low": _num(a.predicted_low, s),
            "predicted_high": _num(a.predicted_high, s),
            "state": a.state,
            "raw_state": a.raw_state,
            "reasons": list(a.reasons),
            "actual": _num(self.actual.joints[i], s) if self.actual is not None else None,
        }


def _num(v: float | None, scale: float = 1.0) -> float | None:
    """A finite number at the edge's scale, else None (JSON has no nan)."""
    if v is None or not math.isfinite(v):
        return None
    return float(v) * scale


def _per_joint(values: Any) -> dict[str, float | None]:
    return {j: _num(values[i], _TO_EDGE[i]) for i, j in enumerate(JOINTS)}


def _park_json(p: ParkAdvice) -> dict[str, Any]:
    return {
        "target_x": _num(p.target_position_l[0]),
        "target_y": _num(p.target_position_l[1]),
        "target_yaw_deg": _num(p.target_yaw, _TO_EDGE[1]),
        "dx": _num(p.offset_l[0]),
        "dy": _num(p.offset_l[1]),
        "surge_m": _num(p.surge_m),
        "sway_m": _num(p.sway_m),
        "yaw_deg": _num(p.yaw_rad, _TO_EDGE[1]),
        "distance_now_m": _num(p.distance_now_m),
        "distance_parked_m": _num(p.distance_parked_m),
        "joints_parked": _per_joint(p.joints_parked),
    }


def _actual_json(a: ActualGangway) -> dict[str, Any]:
    return {
        "mode": a.mode,
        "joints": _per_joint(a.joints),
        "difference": _per_joint(a.difference),
        "tip_distance_m": _num(a.tip_distance_m),
        "tip_along_boom_m": _num(a.tip_along_boom_m),
        "age_s": _num(a.age_s),
        "stale": a.stale,
    }


@dataclass
class LandingAssist:
    """Stateful assist: keeps the pose history, the shown states and the slow stages' cache."""

    config: AssistConfig
    model: GangwayModel = field(init=False)
    landing_point: NDArray[np.float64] | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        cfg = self.config
        self.model = GangwayModel.from_config(cfg.gangway)
        self._history = PoseHistory(cfg.envelope_window_s, cfg.history_rate_hz)
        self._tracker = StateTracker(cfg.clear_hold_s)
        self.sea = SeaStateEstimator(cfg.sea_window_s, cfg.sea_sample_rate_hz)
        self._report: GangwayReport | None = None
        self._prediction: tuple[NDArray, NDArray] | None = None
        self._park: ParkAdvice | None = None
        self._sea_state: SeaState = self.sea.estimate()
        self._next_slow_t = -math.inf
        self._fresh = True
        self._last_t = -math.inf

    # --- inputs -------------------------------------------------------------------------

    def set_landing_point(self, point_l: ArrayLike | None) -> None:
        """A new landing point (L, m), or None to clear it. The shown states start afresh."""
        if point_l is None:
            self.landing_point = None
        else:
            p = np.asarray(point_l, dtype=float).reshape(3)
            if not np.isfinite(p).all():
                raise ValueError("the landing point must be three finite numbers")
            self.landing_point = p
        self._tracker.reset()
        self._prediction = None
        self._park = None
        self._next_slow_t = -math.inf
        self._fresh = True

    def report_gangway(self, report: GangwayReport) -> None:
        self._report = report

    # --- the step -----------------------------------------------------------------------

    def update(
        self,
        pose: Pose,
        *,
        output_enabled: bool | None = None,
        link: str | None = None,
        instant: tuple[str, ...] = (),
    ) -> LandingSolution:
        """Assess one output. ``output_enabled`` is the output gate (None: not known, e.g.
        outside the console); ``link`` is the console's link to the real-time side;
        ``instant`` names further instant events the caller knows of (e.g. a stale output)."""
        cfg = self.config
        status = PoseStatus(pose.status).value
        if pose.t < self._last_t - 1.0:
            self._forget_the_past()
        self._last_t = pose.t
        finite = np.isfinite(pose.position).all() and np.isfinite(pose.rpy).all()
        ok = status == PoseStatus.OK.value and finite
        if ok:
            if self._history.add(pose.t, pose.position, pose.rpy):
                self._prediction = None
            self.sea.add(pose.t, float(pose.position[2]), float(pose.rpy[0]), float(pose.rpy[1]))
        events = [*self._instant_events(pose, output_enabled, link), *instant]
        point = self.landing_point
        slow_due = pose.t >= self._next_slow_t
        if slow_due:
            self._sea_state = self.sea.estimate()
        if point is None:
            if slow_due:
                self._next_slow_t = pose.t + cfg.summary_period_s
            return self._solution(pose, output_enabled, events, (), (), None, None, no_point=True)

        solution = solve(
            self.model,
            pose.position,
            pose.rpy,
            point,
            velocity_l=pose.velocity,
            body_rate=pose.angular_rate,
            covariance=pose.covariance,
        )
        low, high = self._predicted(pose.t)
        widen = cfg.uncertainty_sigmas * np.nan_to_num(solution.sigma, nan=0.0)
        low = np.minimum(low - widen, solution.joints)
        high = np.maximum(high + widen, solution.joints)

        assessments, sudden = self._assess_joints(solution, low, high, events, pose.t)
        if ok:
            self._fresh = False
        if slow_due and ok:
            self._park = self._park_advice(point)
        if slow_due:
            self._next_slow_t = pose.t + cfg.summary_period_s
        return self._solution(
            pose, output_enabled, events, assessments, sudden, solution, point
        )

    # --- parts --------------------------------------------------------------------------

    def _forget_the_past(self) -> None:
        """The clock went back (a replay seeking or looping): the past no longer precedes."""
        self._history.clear()
        self.sea.clear()
        self._tracker.reset()
        self._prediction = None
        self._next_slow_t = -math.inf
        self._fresh = True

    def _assess_joints(self, solution, low, high, events: list[str], t: float):
        """Each joint's raw and shown state (amber held before red), with its reasons."""
        instant = events[0] if events else None
        treat_as_instant = instant is not None or self._fresh
        assessments, sudden = [], []
        for j, name in enumerate(JOINTS):
            raw, reasons = raw_joint_state(
                self.model, j, solution.joints[j], solution.rates[j], low[j], high[j], instant
            )
            shown, was_sudden = self._tracker.update(name, raw, t, treat_as_instant)
            if was_sudden:
                sudden.append(name)
                reasons = [*reasons, f"{name} turned red without warning (faster than the prediction)"]
            value = solution.joints[j]
            assessments.append(
                JointAssessment(
                    name=name,
                    value=float(value),
                    rate=float(solution.rates[j]),
                    sigma=float(solution.sigma[j]),
                    lower=float(self.model.lower[j]),
                    upper=float(self.model.upper[j]),
                    amber_zone=float(self.model.amber[j]),
                    margin=float(min(value - self.model.lower[j], self.model.upper[j] - value)),
                    predicted_low=float(low[j]),
                    predicted_high=float(high[j]),
                    raw_state=raw,
                    state=shown,
                    reasons=tuple(reasons),
                )
            )
        return tuple(assessments), tuple(sudden)

    def _instant_events(
        self, pose: Pose, output_enabled: bool | None, link: str | None
    ) -> list[str]:
        events = []
        if link is not None and link != "ATTACHED":
            events.append(f"console link {link}")
        status = PoseStatus(pose.status)
        if status is not PoseStatus.OK:
            events.append(f"pose status {status.value}")
        elif not (np.isfinite(pose.position).all() and np.isfinite(pose.rpy).all()):
            events.append("pose not finite")
        if output_enabled is False:
            events.append("output gate off")
        return events

    def _predicted(self, t_now: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Predicted (low, high) per joint from the pose window, recomputed per history tick."""
        if self._prediction is None:
            t, position, rpy = self._history.arrays()
            if len(t) == 0:
                return np.full(4, np.inf), np.full(4, -np.inf)
            q = inverse_kinematics_batch(self.model, position, rpy, self.landing_point)
            method = self.config.predictor
            if method == "envelope_trend" and t[-1] - t[0] < 0.5 * self.config.envelope_window_s:
                # A line through a fraction of one wave is the wave's own slope, not a drift.
                method = "envelope"
            self._prediction = predict_extremes(
                t, q, float(t[-1]), self.config.warn_s + (t_now - float(t[-1])), method
            )
        return self._prediction

    def _park_advice(self, point: NDArray[np.float64]) -> ParkAdvice | None:
        t, position, rpy = self._history.arrays()
        if len(t) < 2:
            return None
        mean_rpy = np.array(
            [
                rpy[:, 0].mean(),
                rpy[:, 1].mean(),
                math.atan2(np.sin(rpy[:, 2]).mean(), np.cos(rpy[:, 2]).mean()),
            ]
        )
        return park_assist(self.model, position.mean(axis=0), mean_rpy, point)

    def _actual(self, pose: Pose, required: NDArray[np.float64] | None) -> ActualGangway | None:
        r = self._report
        if r is None or self.landing_point is None or not np.isfinite(pose.position).all():
            return None
        tip = forward_kinematics(self.model, pose.position, pose.rpy, r.joints)
        to_point = self.landing_point - tip
        boom = tip - pivot_in_l(self.model, pose.position, pose.rpy)
        boom /= max(float(np.linalg.norm(boom)), 1e-9)
        age = pose.t - r.t
        diff = r.joints - required if required is not None else np.full(4, np.nan)
        return ActualGangway(
            mode=r.mode,
            joints=r.joints,
            difference=diff,
            tip_l=tip,
            tip_distance_m=float(np.linalg.norm(to_point)),
            tip_along_boom_m=float(to_point @ boom),
            age_s=float(age),
            stale=bool(age > self.config.gangway_report_timeout_s),
        )

    def _solution(
        self, pose, output_enabled, events, assessments, sudden, solution, point, no_point=False
    ):
        verdict = overall_verdict(list(assessments), events, no_point)
        reasons = list(verdict.reasons)
        verdict_text, state = verdict.verdict, verdict.state
        span = self._history.span_s
        if (
            not no_point
            and verdict_text == POSSIBLE
            and span < 0.5 * self.config.envelope_window_s
        ):
            # No false calm: a few seconds of motion do not show the wave envelope yet.
            verdict_text, state = MARGINAL, AMBER
            reasons.append(
                f"prediction warming up: {span:.0f} of {self.config.envelope_window_s:.0f} s "
                "of motion seen"
            )
        distance = horizontal = None
        if solution is not None and point is not None:
            distance = float(solution.joints[0])
            d = point - pivot_in_l(self.model, pose.position, pose.rpy)
            horizontal = float(np.hypot(d[0], d[1]))
        return LandingSolution(
            t=pose.t,
            status=PoseStatus(pose.status).value,
            landing_point=None if point is None else point.copy(),
            joints=assessments,
            verdict=verdict_text,
            state=state,
            reasons=tuple(reasons),
            instant_events=tuple(events),
            sudden=sudden,
            prediction_span_s=span,
            distance_m=distance,
            horizontal_distance_m=horizontal,
            park=self._park,
            sea=self._sea_state,
            actual=self._actual(pose, None if solution is None else solution.joints),
            output_enabled=output_enabled,
        )
