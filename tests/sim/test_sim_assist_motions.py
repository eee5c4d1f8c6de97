"""Motion extensions for the assist scenarios: steady drift, a growing sea, surface heave."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.sim import ScenarioError, load_scenario, scenario_from_dict, simulate
from lru_core.sim.motions import GrowingMotion, SteadyDrift, jonswap_motion


def _check_derivatives(motion, t):
    h = 1e-4
    s0, sp, sm = motion.state(t), motion.state(t + h), motion.state(t - h)
    for q, dq, ddq in (
        ("position", "velocity", "acceleration"),
        ("rpy", "rpy_rate", "rpy_acceleration"),
    ):
        num_d = (getattr(sp, q) - getattr(sm, q)) / (2 * h)
        num_dd = (getattr(sp, dq) - getattr(sm, dq)) / (2 * h)
        np.testing.assert_allclose(getattr(s0, dq), num_d, atol=1e-6)
        np.testing.assert_allclose(getattr(s0, ddq), num_dd, atol=1e-5)


def test_steady_drift_starts_smoothly_and_keeps_its_speed():
    drift = SteadyDrift(np.array([-0.06, 0.02, 0.0]), np.deg2rad(0.8), 10.0, 5.0)
    t = np.array([0.0, 9.0, 11.0, 12.5, 14.9, 15.1, 40.0])
    _check_derivatives(drift, t)
    s = drift.state(np.array([5.0, 15.0, 45.0]))
    np.testing.assert_allclose(s.position[0], 0.0)
    np.testing.assert_allclose(s.velocity[2], [-0.06, 0.02, 0.0])
    # Half the ramp is lost to the smooth start: 30 s at full speed plus 2.5 s.
    np.testing.assert_allclose(s.position[2], np.array([-0.06, 0.02, 0.0]) * 32.5)
    assert np.rad2deg(s.rpy[2, 2]) == pytest.approx(0.8 * 32.5)


def test_growing_sea_scales_the_motion_with_consistent_derivatives():
    sea = jonswap_motion(np.random.default_rng(3), hs_m=1.0)
    grow = GrowingMotion(sea, 60.0, 840.0, 1.0, 3.0)
    _check_derivatives(grow, np.array([10.0, 100.0, 450.0, 839.0, 850.0]))
    t = np.array([30.0, 870.0])
    np.testing.assert_allclose(grow.state(t).position[0], sea.state(t).position[0])
    np.testing.assert_allclose(grow.state(t).position[1], 3.0 * sea.state(t).position[1])


def test_surface_heave_is_the_wave_elevation():
    sea = jonswap_motion(np.random.default_rng(5), hs_m=2.0, heave_response="surface")
    # σ² of Σ a_k sin(...) is Σ a_k²/2: 4σ is Hs up to the discrete spectrum's quadrature.
    sigma = np.sqrt(np.sum(sea.sin_gain[:, 2] ** 2 + sea.cos_gain[:, 2] ** 2) / 2)
    assert 4 * sigma == pytest.approx(2.0, rel=0.02)
    with pytest.raises(ScenarioError):
        jonswap_motion(np.random.default_rng(5), heave_response="bathtub")


def test_scenario_tables_for_drift_and_growth_are_validated():
    base = {"platform": "jacket", "motion": {"type": "jonswap", "hs_m": 1.0}}
    with pytest.raises(ScenarioError, match="end_s"):
        scenario_from_dict(
            base | {"motion": base["motion"] | {"growth": {"hs_end_m": 3, "start_s": 5, "end_s": 5}}}
        )
    with pytest.raises(ScenarioError, match="velocity_m_s"):
        scenario_from_dict(
            base | {"motion": base["motion"] | {"steady": {"velocity_m_s": [9.0, 0.0]}}}
        )


@pytest.mark.parametrize("name", ["assist_drift_away", "assist_yaw_drift"])
def test_drift_scenarios_keep_the_target_in_view_until_the_limit(name):
    # Just before the gangway's limit (~52 s and ~49 s in) both planes still see the jacket,
    # so the live LRU can follow the drift that far.
    start = {"assist_drift_away": 51.0, "assist_yaw_drift": 48.0}[name]
    run = simulate(load_scenario(name), duration_s=0.2, seed=1, start_s=start, reference_time=0.0)
    for scanner in ("horizontal", "vertical"):
        scans = [s for s in run.scans if s.scanner == scanner]
        hits = [int((s.ranges > 0).sum()) for s in scans]
        assert min(hits) >= 100, f"{name}/{scanner}: {min(hits)} returns"
