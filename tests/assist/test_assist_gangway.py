"""Gangway kinematics: the IK round trip over the envelope, rates, covariance, Euler rates."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lru_core.assist.gangway import (
    GangwayModel,
    euler_rates,
    forward_kinematics,
    inverse_kinematics,
    inverse_kinematics_batch,
    solve,
    walkway_cross_slope,
    walkway_rotation,
)
from lru_core.config.assist import AssistGangwayConfig
from lru_core.sim.motions import jonswap_motion, SteadyDrift, SumMotion

MODEL = GangwayModel.from_config(AssistGangwayConfig())


def _deg(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    x=_deg(-3, 3), y=_deg(-3, 3), z=_deg(-2.5, 2.5),
    roll=_deg(-15, 15), pitch=_deg(-10, 10), yaw=_deg(-40, 40),
    telescope=_deg(6.5, 11.5), luff=_deg(-30, 30), slew=_deg(-45, 45),
)
def test_ik_round_trip_over_the_envelope(x, y, z, roll, pitch, yaw, telescope, luff, slew):
    position = np.array([x, y, z])
    rpy = np.deg2rad([roll, pitch, yaw])
    joints = np.array([telescope, np.deg2rad(luff), np.deg2rad(slew), 0.0])
    tip = forward_kinematics(MODEL, position, rpy, joints)

    solved = inverse_kinematics(MODEL, position, rpy, tip)

    assert abs(solved[0] - telescope) <= 1e-3
    assert np.all(np.abs(np.rad2deg(solved[1:3] - joints[1:3])) <= 0.01)
    # The solved joints put the tip back on the point, and the roll levels the walkway.
    assert np.linalg.norm(forward_kinematics(MODEL, position, rpy, solved) - tip) <= 1e-3
    assert abs(np.rad2deg(walkway_cross_slope(rpy, solved))) <= 0.01
    assert walkway_rotation(rpy, solved)[2, 2] > 0.0  # walkway right side up


@settings(max_examples=100, deadline=None, derandomize=True)
@given(roll=_deg(-15, 15), pitch=_deg(-10, 10), yaw=_deg(-40, 40), joint_roll=_deg(-20, 20))
def test_roll_is_the_tip_roll_that_levels_the_walkway(roll, pitch, yaw, joint_roll):
    rpy = np.deg2rad([roll, pitch, yaw])
    point = np.array([8.0, 1.0, 3.0])
    q = inverse_kinematics(MODEL, np.zeros(3), rpy, point)
    other = q.copy()
    other[3] = np.deg2rad(joint_roll)
    # Any other roll tilts the walkway across; the solved one does not.
    if abs(other[3] - q[3]) > np.deg2rad(0.05):
        assert abs(walkway_cross_slope(rpy, other)) > np.deg2rad(0.01)
    assert abs(walkway_cross_slope(rpy, q)) < 1e-9


def test_level_vessel_needs_no_roll_and_points_along_x():
    q = inverse_kinematics(MODEL, np.zeros(3), np.zeros(3), MODEL.pivot_b + [9.0, 0.0, 0.0])
    np.testing.assert_allclose(q, [9.0, 0.0, 0.0, 0.0], atol=1e-12)
    # Tip to the left (B's +y) is a positive slew; above the pivot a positive luff.
    q = inverse_kinematics(MODEL, np.zeros(3), np.zeros(3), MODEL.pivot_b + [8.0, 1.0, 1.0])
    assert q[1] > 0 and q[2] > 0
    # A vessel rolled to starboard-down (+roll lifts B's y side) needs the opposite roll.
    q = inverse_kinematics(MODEL, np.zeros(3), np.deg2rad([5.0, 0, 0]), [8.0, 0.0, 1.0])
    assert np.rad2deg(q[3]) < -4.0


def test_rates_match_the_time_derivative_along_a_moving_vessel():
    motion = SumMotion(
        (
            jonswap_motion(np.random.default_rng(4), hs_m=2.5),
            SteadyDrift(np.array([-0.1, 0.05, 0.0]), np.deg2rad(0.5), 1.0, 3.0),
        )
    )
    point = np.array([7.8, 1.2, 3.0])
    t = np.linspace(2.0, 20.0, 25)
    h = 1e-4
    for ti in t:
        s = motion.state(np.array([ti - h, ti, ti + h]))
        sol = solve(
            MODEL, s.position[1], s.rpy[1], point,
            velocity_l=s.velocity[1], body_rate=s.body_rate()[1],
        )
        q = inverse_kinematics_batch(MODEL, s.position, s.rpy, point)
        numeric = (q[2] - q[0]) / (2 * h)
        np.testing.assert_allclose(sol.rates, numeric, rtol=1e-4, atol=1e-6)


def test_joint_sigma_matches_monte_carlo_over_the_pose_covariance():
    rng = np.random.default_rng(7)
    a = rng.normal(size=(6, 6))
    cov = a @ a.T * 1e-4 + np.diag([4e-4, 4e-4, 1e-3, 1e-5, 1e-5, 4e-5])
    position, rpy = np.array([0.3, -0.2, 0.4]), np.deg2rad([2.0, -1.0, 5.0])
    point = np.array([7.8, -1.2, 3.0])
    sol = solve(MODEL, position, rpy, point, covariance=cov)
    draws = rng.multivariate_normal(np.concatenate([position, rpy]), cov, size=20_000)
    q = inverse_kinematics_batch(MODEL, draws[:, :3], draws[:, 3:], point)
    np.testing.assert_allclose(sol.sigma, q.std(axis=0), rtol=0.03)
    # Without a usable covariance the uncertainty is unknown, not zero.
    assert np.isnan(solve(MODEL, position, rpy, point, covariance=np.full((6, 6), np.nan)).sigma).all()


def test_euler_rates_invert_the_body_rate():
    motion = jonswap_motion(np.random.default_rng(1), hs_m=3.0)
    s = motion.state(np.linspace(0, 30, 40))
    w = s.body_rate()
    for i in range(len(w)):
        np.testing.assert_allclose(euler_rates(s.rpy[i], w[i]), s.rpy_rate[i], atol=1e-12)
