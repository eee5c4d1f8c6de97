"""Consistency monitoring and re-acquisition after a gate lock-out (issue 11).

The lock-out as issue 11 saw it: two early, slightly wrong yaw measurements with a loose
gyro-bias prior teach the filter a z gyro bias of over 1 °/s within 0.1 s; from then on the
horizontal scanner's correct updates fail the gate, while the vertical scanner keeps the
status OK, so the filter never coasts and the coast's re-localisation never runs.
"""

from __future__ import annotations

import numpy as np

from lru_core.config.fusion import FusionConfig, RecoveryConfig
from lru_core.fusion import Eskf
from lru_core.fusion.consistency import REASON_IN_A_ROW, ConsistencyMonitor
from lru_core.fusion.synthetic import (
    ImuErrorModel,
    horizontal_and_vertical,
    run_filter,
    sine_trajectory,
    synth_imu,
    truth_pose,
)
from lru_core.types import PoseStatus

T_REF = 0.05
LOOSE_PRIOR_DEG_S = 1.0


def _lockout_run(cfg: FusionConfig, duration: float = 5.0, after_event=None):
    rng = np.random.default_rng(3)
    traj = sine_trajectory(
        amplitude_m=(0.5, 0.8, 0.6), frequency_hz=(0.12, 0.1, 0.15),
        yaw_amplitude_rad=np.deg2rad(2.0), yaw_frequency_hz=0.08,
    )
    t = np.arange(0.0, duration, 0.01)
    imu = synth_imu(traj, t, rng, ImuErrorModel(gyro_bias=tuple(np.deg2rad((0.05, -0.03, 0.04)))))
    meas = horizontal_and_vertical(traj, duration - 0.1, rng, t0=T_REF,
                                   angle_sigma_rad=np.deg2rad(0.03))
    horizontal = [m for m in meas if m.source == "horizontal"]
    for m in horizontal[1:3]:  # the two early, slightly wrong yaw measurements
        m.z[2] += np.deg2rad(0.15)
    if after_event is not None:
        after_event([m for m in horizontal if m.t > after_event.t])
    flt = Eskf(cfg)
    run = run_filter(flt, imu, meas, latency_s=0.02)
    return flt, run, truth_pose(traj, run.t, T_REF)


def _horizontal_acceptance(run, start: float) -> float:
    reports = [r for r in run.reports if r.source == "horizontal" and r.t >= start]
    return float(np.mean([r.accepted for r in reports]))


def test_lockout_without_recovery_reproduces_issue_11() -> None:
    cfg = FusionConfig(initial_gyro_bias_sigma_deg_s=LOOSE_PRIOR_DEG_S,
                       recovery=RecoveryConfig(enabled=False))
    flt, run, truth = _lockout_run(cfg)
    assert abs(np.rad2deg(flt.nominal.b_g[2])) > 1.0  # the learned z gyro bias, °/s
    assert _horizontal_acceptance(run, 1.0) < 0.02  # locked out ...
    assert run.status[-1] is PoseStatus.OK  # ... while the vertical scanner keeps it OK
    yaw_error = np.rad2deg(np.abs(run.rpy[:, 2] - truth[:, 5]))
    assert yaw_error[-1] > 5.0
    assert flt.events == ()
    # The monitor sees it: the horizontal yaw rows' NIS is far above 1, x and y are not.
    horizontal = flt.consistency()["horizontal"]
    assert horizontal.rejected_share == 1.0
    assert horizontal.per_axis_nis["yaw"] > 20.0 and horizontal.per_axis_nis["y"] < 3.0


def test_lockout_is_detected_and_the_filter_reacquires_within_a_second() -> None:
    cfg = FusionConfig(initial_gyro_bias_sigma_deg_s=LOOSE_PRIOR_DEG_S)
    flt, run, truth = _lockout_run(cfg)
    events = flt.events
    assert len(events) == 1
    event = events[0]
    assert event.kind == "recovery" and event.reason == REASON_IN_A_ROW
    assert event.source == "horizontal"
    assert {"yaw", "gyro_bias_z"} <= set(event.data["reopened"])
    assert event.data["inconsistent_axes"] == ["yaw"]
    assert event.t < 1.0
    assert flt.stats.recoveries == {REASON_IN_A_ROW: 1}
    carried = [r for r in run.reports if r.event is not None]
    assert [r.event for r in carried] == [event] and carried[0].accepted
    # Re-acquired: every later horizontal update passes the gate again, and the yaw and
    # sway errors are back within their usual bounds from 2 s on.
    assert _horizontal_acceptance(run, event.t + 1e-6) > 0.98
    later = run.t >= 2.0
    assert np.rad2deg(np.abs(run.rpy[later, 2] - truth[later, 5])).max() < 0.1
    assert np.abs(run.position[later, 1] - truth[later, 1]).max() < 0.03
    assert abs(np.rad2deg(flt.nominal.b_g[2]) - 0.04) < 0.05


def test_reacquisition_keeps_the_velocity_through_noisy_fixes() -> None:
    """Re-acquired, the filter re-opens position and yaw; the velocity only grows by what the
    accelerometer-bias prior builds over the monitor's window. Two sway fixes 4 cm off either
    way right after it (within their scatter on a real jacket) then cannot set the velocity:
    re-opened to the start-up 1 m/s, they read as ~1 m/s of sway rate."""
    cfg = FusionConfig(initial_gyro_bias_sigma_deg_s=LOOSE_PRIOR_DEG_S)
    flt, _, _ = _lockout_run(cfg)
    (event,) = flt.events

    def noisy_fixes(later):
        later[0].z[1] += 0.04
        later[1].z[1] -= 0.04

    noisy_fixes.t = event.t
    flt, run, truth = _lockout_run(cfg, after_event=noisy_fixes)
    assert [e.reason for e in flt.events] == [REASON_IN_A_ROW]
    assert _horizontal_acceptance(run, event.t + 1e-6) > 0.98
    # With the velocity re-opened to 1 m/s the sway error reached 14 cm, and 5.5 cm half a
    # second later; now 3.7 and 1.2 cm.
    sway_error = np.abs(run.position[:, 1] - truth[:, 1])
    assert sway_error[run.t > event.t].max() < 0.05
    assert sway_error[run.t > event.t + 0.5].max() < 0.02


def test_tight_default_prior_does_not_lock_out() -> None:
    """With the gyro-bias prior at the BNO055's spread, the same two wrong measurements
    cannot teach it a bias that locks the scanner out."""
    flt, run, _ = _lockout_run(FusionConfig())
    assert FusionConfig().initial_gyro_bias_sigma_deg_s <= 0.2
    assert flt.events == ()
    assert _horizontal_acceptance(run, 0.5) == 1.0


def _feed(monitor: ConsistencyMonitor, ys: list[float], sigma: float = 0.01) -> str | None:
    H = np.zeros((1, 6))
    H[0, 1] = 1.0
    reason = None
    for k, y in enumerate(ys):
        monitor.record("horizontal", 0.04 * k, False, np.array([y]),
                       np.array([[2 * sigma**2]]), H, np.array([[sigma**2]]))
        reason = monitor.lockout("horizontal", 0.04 * k) or reason
    return reason


def test_scattered_rejections_are_outliers_not_a_lockout() -> None:
    """Residuals that agree (a drift) are a lock-out; residuals that scatter by many σ
    (outliers, wrong associations) are left to the gate."""
    rng = np.random.default_rng(1)
    drifting = list(0.2 + 0.05 * np.arange(12) * 0.04 + rng.normal(0, 0.01, 12))
    assert _feed(ConsistencyMonitor(RecoveryConfig()), drifting) == REASON_IN_A_ROW
    scattered = list(rng.choice([-1.0, 1.0], 12) * rng.uniform(0.1, 0.5, 12))
    assert _feed(ConsistencyMonitor(RecoveryConfig()), scattered) is None
    assert _feed(ConsistencyMonitor(RecoveryConfig(enabled=False)), drifting) is None


def _scatter_run(systematic_in_gate: bool, duration: float = 6.0) -> tuple[int, int]:
    """Scans whose scatter is that of the whole R (white + systematic part), as the jacket's
    horizontal scans were: (rejected, gated) horizontal updates after the status is OK."""
    from lru_core.config.fusion import GateConfig
    from lru_core.types import PoseAxis, PoseMeasurement

    rng = np.random.default_rng(11)
    traj = sine_trajectory(amplitude_m=(0.3, 0.6, 0.5), frequency_hz=(0.1, 0.12, 0.17))
    imu = synth_imu(traj, np.arange(0.0, duration, 0.01), rng, ImuErrorModel())
    white = np.diag([0.002, 0.002, np.deg2rad(0.01)]) ** 2
    systematic = np.diag([0.008, 0.008, np.deg2rad(0.04)]) ** 2
    measurements = []
    for k, (source, axes) in enumerate({"horizontal": [PoseAxis.X, PoseAxis.Y, PoseAxis.YAW],
                                        "vertical": [PoseAxis.X, PoseAxis.Z,
                                                     PoseAxis.PITCH]}.items()):
        t = np.arange(0.2 + 0.02 * k, duration - 0.1, 0.04)
        truth = truth_pose(traj, t, 0.2)
        H = np.zeros((3, 6))
        H[np.arange(3), axes] = 1.0
        for i in range(len(t)):
            z = truth[i, axes] + rng.multivariate_normal(np.zeros(3), white + systematic)
            measurements.append(PoseMeasurement(float(t[i]), source, z, H.copy(),
                                                white + systematic, (2,), systematic.copy()))
    measurements.sort(key=lambda m: m.t)
    cfg = FusionConfig(gate=GateConfig(systematic_in_gate=systematic_in_gate),
                       recovery=RecoveryConfig(enabled=False))
    flt = Eskf(cfg)
    steady = []

    def count(m, report, status_before):
        if status_before is PoseStatus.OK and m.source == "horizontal" and m.t > 2.0:
            steady.append(report.accepted)

    run_filter(flt, imu, measurements, anchor_maps=True, on_update=count)
    return steady.count(False), len(steady)


def test_gate_uses_the_whole_r_the_scatter_has() -> None:
    """Issue 11: with only the white part of R in the gate, correct updates whose scatter is
    that of the whole R fail it in steady state; gated with the whole R they pass."""
    rejected_white, gated = _scatter_run(systematic_in_gate=False)
    rejected_whole, gated_whole = _scatter_run(systematic_in_gate=True)
    assert gated > 50 and gated_whole > 50
    assert rejected_white / gated > 0.2
    assert rejected_whole / gated_whole < 0.02
