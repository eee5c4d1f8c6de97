"""Sea state: Hs = 4σ of heave, Tp from the Welch spectrum, max roll/pitch, filling windows."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.assist.sea_state import SeaStateEstimator, peak_period, significant_height
from lru_core.sim.motions import jonswap_motion, tp_from_tz


def _feed(estimator, t, heave, roll=None, pitch=None):
    roll = np.zeros_like(t) if roll is None else roll
    pitch = np.zeros_like(t) if pitch is None else pitch
    for ti, z, r, p in zip(t, heave, roll, pitch):
        estimator.add(float(ti), float(z), float(r), float(p))


def test_a_sine_heave_gives_its_hs_and_period():
    t = np.arange(0.0, 600.0, 0.02)
    heave = 0.8 * np.sin(2 * np.pi * t / 7.3) + 0.01 * t  # a slow trend is not sea
    est = SeaStateEstimator(window_s=600.0, rate_hz=4.0)
    _feed(est, t, heave, roll=np.deg2rad(3.0) * np.sin(t), pitch=np.deg2rad(-2.0) * np.cos(t))
    s = est.estimate()
    assert s.hs_m == pytest.approx(4 * 0.8 / np.sqrt(2), rel=0.01)
    assert s.tp_s == pytest.approx(7.3, rel=0.01)
    assert np.rad2deg(s.max_roll_rad) == pytest.approx(3.0, abs=0.01)
    assert np.rad2deg(s.max_pitch_rad) == pytest.approx(2.0, abs=0.01)
    assert s.filled and s.window_s == pytest.approx(600.0, abs=0.5)


def test_shorter_windows_while_the_window_fills():
    t = np.arange(0.0, 90.0, 0.02)
    est = SeaStateEstimator(window_s=1200.0, rate_hz=4.0)
    _feed(est, t, np.sin(2 * np.pi * t / 6.0))
    s = est.estimate()
    assert not s.filled and s.window_s == pytest.approx(90.0, abs=0.5)
    body = s.to_json()
    assert [w["window_s"] for w in body["windows"]] == [60.0, 300.0, 600.0]
    assert body["windows"][0]["spanned_s"] == pytest.approx(60.0)
    assert body["windows"][1]["spanned_s"] == pytest.approx(90.0, abs=0.5)
    assert s.tp_s is not None  # 90 s is enough for a rough Tp


def test_too_little_data_reports_nothing_rather_than_a_guess():
    est = SeaStateEstimator()
    s = est.estimate()
    assert s.hs_m is None and s.tp_s is None
    _feed(est, np.arange(0.0, 30.0, 0.1), np.zeros(300))
    assert est.estimate().tp_s is None  # under 60 s


def test_samples_are_taken_at_the_sample_rate_whatever_the_output_rate():
    est = SeaStateEstimator(window_s=100.0, rate_hz=4.0)
    _feed(est, np.arange(0.0, 10.0, 0.01), np.zeros(1000))
    assert est.span_s == pytest.approx(10.0, abs=0.25)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_jonswap_surface_heave_over_20_minutes(seed):
    # The estimator's own accuracy on the simulated sea (the benchmark does the LRU's output).
    motion = jonswap_motion(np.random.default_rng(seed), 2.0, 5.5, heave_response="surface")
    t = np.arange(0.0, 1200.0, 0.25)
    heave = motion.state(t).position[:, 2]
    assert significant_height(heave) == pytest.approx(2.0, rel=0.10)
    assert peak_period(heave, 4.0) == pytest.approx(tp_from_tz(5.5), rel=0.10)
