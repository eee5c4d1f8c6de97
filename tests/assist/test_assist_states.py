"""State rules, the fall-back hold, instant events, the verdict and the gangway report."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.assist import (
    AMBER,
    GREEN,
    MARGINAL,
    NOT_POSSIBLE,
    POSSIBLE,
    RED,
    GangwayReport,
    LandingAssist,
    inverse_kinematics,
)
from lru_core.assist.gangway import GangwayModel
from lru_core.assist.states import StateTracker, raw_joint_state
from lru_core.config.assist import AssistConfig, AssistGangwayConfig
from lru_core.telegrams.json_state import json_state, pose_from_json_state
from lru_core.types import Pose, PoseStatus

MODEL = GangwayModel.from_config(AssistGangwayConfig())
POINT = np.array([7.82, 1.25, 3.0])


def _input(t, x=0.0, *, status="OK", yaw=0.0, vx=0.0):
    return Pose(
        t=t,
        position=np.array([x, 0.0, 0.0]),
        rpy=np.array([0.0, 0.0, yaw]),
        velocity=np.array([vx, 0.0, 0.0]),
        angular_rate=np.zeros(3),
        covariance=np.eye(6) * 1e-6,
        status=PoseStatus(status),
    )


def _warmed(cfg=None, seconds=20.0, rate=10.0):
    assist = LandingAssist(cfg or AssistConfig())
    assist.set_landing_point(POINT)
    sol = None
    for t in np.arange(0.0, seconds, 1.0 / rate):
        sol = assist.update(_input(t))
    return assist, sol


def test_rules_per_joint():
    mid, hi, amber = MODEL.mid[0], MODEL.upper[0], MODEL.amber[0]
    assert raw_joint_state(MODEL, 0, mid, 0.0, mid, mid, None) == (GREEN, [])
    state, reasons = raw_joint_state(MODEL, 0, hi - amber / 2, 0.0, mid, hi - amber / 2, None)
    assert state == AMBER and "from its limit" in reasons[0]
    state, reasons = raw_joint_state(MODEL, 0, mid, 0.0, mid, hi + 0.1, None)
    assert state == AMBER and "predicted to reach 11.60 m" in reasons[0]
    state, reasons = raw_joint_state(MODEL, 0, mid, 2.0, mid, mid, None)
    assert state == AMBER and "rate 2.00 m/s above its 1.00 m/s limit" in reasons[0]
    state, reasons = raw_joint_state(MODEL, 0, hi + 0.2, 0.0, mid, hi + 0.2, None)
    assert state == RED and "11.70 m beyond its 11.50 m limit" in reasons[0]
    state, reasons = raw_joint_state(MODEL, 2, 0.0, 0.0, 0.0, 0.0, "pose status LOST")
    assert state == RED and reasons == ["slew: pose status LOST"]


def test_states_rise_at_once_and_fall_back_after_the_hold():
    tracker = StateTracker(clear_hold_s=3.0)
    assert tracker.update("luff", AMBER, 0.0, False) == (AMBER, False)
    assert tracker.update("luff", GREEN, 1.0, False) == (AMBER, False)
    assert tracker.update("luff", AMBER, 2.0, False) == (AMBER, False)  # hold restarts
    assert tracker.update("luff", GREEN, 3.0, False) == (AMBER, False)
    assert tracker.update("luff", GREEN, 5.9, False) == (AMBER, False)
    assert tracker.update("luff", GREEN, 6.0, False) == (GREEN, False)
    # Green straight to red without an instant event is flagged; with one it is not.
    assert tracker.update("luff", RED, 7.0, False) == (RED, True)
    assert tracker.update("slew", RED, 7.0, True) == (RED, False)


def test_calm_pose_is_possible_after_warm_up_and_marginal_before():
    assist = LandingAssist(AssistConfig())
    assist.set_landing_point(POINT)
    first = assist.update(_input(0.0))
    assert first.verdict == MARGINAL
    assert any("warming up" in r for r in first.reasons)
    _, sol = _warmed()
    assert sol.verdict == POSSIBLE and sol.state == GREEN and sol.reasons == ()
    assert [j.state for j in sol.joints] == [GREEN] * 4
    body = sol.to_json()
    assert body["verdict"] == "LANDING POSSIBLE"
    assert [j["name"] for j in body["joints"]] == ["telescope", "luff", "slew", "roll"]
    assert body["joints"][0]["upper"] == 11.5 and body["joints"][2]["upper"] == 45.0
    assert body["park"] is not None and body["distance_m"] == pytest.approx(sol.joints[0].value)


@pytest.mark.parametrize(
    "kwargs, gate, reason",
    [
        ({"status": "LOST"}, True, "pose status LOST"),
        ({"status": "DEGRADED"}, True, "pose status DEGRADED"),
        ({}, False, "output gate off"),
    ],
)
def test_an_instant_event_is_not_possible_at_once_and_named(kwargs, gate, reason):
    assist, _ = _warmed()
    sol = assist.update(_input(20.0, **kwargs), output_enabled=gate)
    assert sol.verdict == NOT_POSSIBLE
    assert sol.reasons[0] == reason and sol.instant_events == (reason,)
    assert sol.sudden == ()
    assert all(j.state == RED for j in sol.joints)


def test_link_lost_is_an_instant_event():
    assist, _ = _warmed()
    sol = assist.update(_input(20.0), link="LOST")
    assert sol.verdict == NOT_POSSIBLE and sol.reasons[0] == "console link LOST"


def test_a_jump_past_a_limit_is_red_and_says_it_came_without_warning():
    assist, _ = _warmed()
    sol = assist.update(_input(20.1, x=-4.0))
    assert sol.verdict == NOT_POSSIBLE
    assert sol.sudden == ("telescope",)
    assert any("without warning" in r for r in sol.reasons)


def test_a_new_landing_point_out_of_reach_is_red_but_not_sudden():
    assist, _ = _warmed()
    assist.set_landing_point([20.0, 0.0, 3.0])
    sol = assist.update(_input(20.1))
    assert sol.verdict == NOT_POSSIBLE and sol.sudden == ()


def test_no_landing_point_is_not_possible():
    assist = LandingAssist(AssistConfig())
    sol = assist.update(_input(0.0))
    assert sol.verdict == NOT_POSSIBLE and sol.reasons == ("no landing point set",)
    assert sol.to_json()["joints"] == []


def test_drift_towards_a_limit_is_predicted_before_the_margin_runs_out():
    # 6 cm/s away: the trend carries the drift 10 s ahead; the envelope alone would not.
    assist = LandingAssist(AssistConfig())
    assist.set_landing_point(POINT)
    for t in np.arange(0.0, 25.0, 0.1):
        sol = assist.update(_input(t, x=-0.06 * t, vx=-0.06))
    tele = sol.joints[0]
    assert tele.value < tele.upper - tele.amber_zone  # outside the amber zone still
    assert tele.predicted_high == pytest.approx(tele.value + 10.0 * tele.rate, abs=0.02)
    # 10.6 m now, 11.2 m in 10 s: inside the 11.5 m limit but into its 0.5 m amber zone.
    assert tele.state == AMBER and "amber zone from 11.00 m" in tele.reasons[0]


def test_reported_gangway_against_the_required_joints():
    assist, sol = _warmed()
    required = np.array([j.value for j in sol.joints])
    assist.report_gangway(GangwayReport(t=19.5, joints=required, mode="landed"))
    sol = assist.update(_input(20.0))
    actual = sol.to_json()["gangway"]
    assert actual["mode"] == "landed" and actual["stale"] is False
    assert actual["tip_distance_m"] == pytest.approx(0.0, abs=1e-9)
    shorter = required - np.array([0.3, 0.0, 0.0, 0.0])
    assist.report_gangway(GangwayReport(t=20.0, joints=shorter, mode="landed"))
    sol = assist.update(_input(25.0))
    actual = sol.to_json()["gangway"]
    assert actual["tip_distance_m"] == pytest.approx(0.3, abs=1e-6)
    assert actual["tip_along_boom_m"] == pytest.approx(0.3, abs=1e-6)
    assert actual["difference"]["telescope"] == pytest.approx(-0.3, abs=1e-6)
    assert actual["stale"] is True  # 5 s old
    with pytest.raises(ValueError):
        GangwayReport(t=0.0, joints=required, mode="flying")  # type: ignore[arg-type]


def test_the_json_state_telegram_feeds_the_assist_its_pose_and_gate():
    pose = Pose(
        t=20.0,
        position=np.array([0.1, -0.2, 0.3]),
        rpy=np.deg2rad([1.0, 2.0, 3.0]),
        velocity=np.array([0.01, 0.02, 0.03]),
        angular_rate=np.deg2rad([0.1, 0.2, 0.3]),
        covariance=np.eye(6) * 1e-4,
        status=PoseStatus.OK,
    )
    state = json_state(pose, seq=5) | {"output_enabled": False}
    seq, decoded = pose_from_json_state(state)
    assert seq == 5 and decoded.status is PoseStatus.OK
    np.testing.assert_allclose(decoded.rpy, pose.rpy)
    np.testing.assert_allclose(decoded.covariance, pose.covariance)
    assist, _ = _warmed()
    sol = assist.update(decoded, output_enabled=state["output_enabled"])
    assert sol.output_enabled is False and sol.instant_events == ("output gate off",)
    np.testing.assert_allclose([j.value for j in sol.joints],
                               inverse_kinematics(MODEL, pose.position, pose.rpy, POINT))
    with pytest.raises(ValueError):
        pose_from_json_state({"x": "north"})


def test_ik_agrees_with_what_the_assist_shows():
    _, sol = _warmed()
    q = inverse_kinematics(MODEL, np.zeros(3), np.zeros(3), POINT)
    np.testing.assert_allclose([j.value for j in sol.joints], q)


def test_a_clock_going_back_starts_the_history_afresh():
    assist, sol = _warmed()
    assert sol.prediction_span_s > 15.0
    sol = assist.update(_input(2.0))
    assert sol.prediction_span_s == 0.0 and sol.sudden == ()
