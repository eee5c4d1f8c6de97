"""Configuration of the Kalman filter fusing IMU and laser (issue 3, stage 6).

Angles are in degrees here (the config edge); :mod:`lru_core.fusion` converts them once when
a filter is built. IMU white-noise values are per-sample standard deviations at
``imu_noise_reference_rate_hz`` (thesis table 5.1 was measured at 100 Hz); the filter turns
them into a rate-independent density, so a different sample rate keeps the same physics.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ._base import StrictModel
from .axes import AxesConfig
from .laser_only import LaserOnlyConfig

Vec3 = tuple[float, float, float]


class SourceGateConfig(StrictModel):
    """Gate override for one measurement source (a scanner name)."""

    chi2_probability: float | None = Field(
        None, gt=0.0, lt=1.0, description="Chi-square gate probability for this source (-)."
    )
    sigma: float | None = Field(
        None, gt=0.0, description="Reject beyond this Mahalanobis distance for this source "
        "(sigmas); overrides chi2_probability when set."
    )


class GateConfig(StrictModel):
    """Outlier rejection of laser updates."""

    mode: Literal["chi2", "fixed_7cm", "none"] = Field(
        "chi2",
        description="'chi2': innovation Mahalanobis² against a chi-square threshold; "
        "'fixed_7cm': the thesis rule (reject when the translation jumps by at least "
        "fixed_jump_m between consecutive laser results of a scanner); 'none': accept all.",
    )
    chi2_probability: float = Field(
        0.999, gt=0.0, lt=1.0,
        description="Probability that a consistent innovation passes the chi-square gate (-).",
    )
    sigma: float | None = Field(
        None, gt=0.0,
        description="If set, reject beyond this Mahalanobis distance (sigmas) instead of "
        "using chi2_probability.",
    )
    per_source: dict[str, SourceGateConfig] = Field(
        default_factory=dict, description="Per-scanner overrides, keyed by scanner name."
    )
    systematic_in_gate: bool = Field(
        True,
        description="ESKF with laser-bias states: gate an innovation against the whole R "
        "(white + systematic part), although the update itself uses only the white part and "
        "lets the bias state carry the rest. The bias state starts at zero where the map was "
        "built and is only ever trusted as far as the view has moved, while the scatter of "
        "the scans about the state is that of the whole R: gated with the white part alone, "
        "68 % of correct horizontal updates on issue 11's jacket failed the gate.",
    )
    fixed_jump_m: float = Field(
        0.07, gt=0.0,
        description="Thesis rule: translation jump between consecutive laser results that "
        "rejects a result, m (per axis).",
    )
    fixed_max_consecutive_rejects: int = Field(
        25, ge=1,
        description="Thesis rule: after this many rejections in a row the next result is "
        "accepted and becomes the new comparison value (otherwise one real jump blocks the "
        "scanner forever) (-).",
    )


class TiltUpdateConfig(StrictModel):
    """Optional explicit gravity-vector (accelerometer) update of roll and pitch."""

    enabled: bool = Field(
        False,
        description="Use the accelerometer as a gravity-direction measurement when the "
        "platform is quiet. Off by default: under wave motion horizontal accelerations bias it, "
        "and the laser position updates already observe tilt through the IMU coupling.",
    )
    sigma_deg: float = Field(1.0, gt=0.0, description="Base tilt measurement σ, deg.")
    max_specific_force_error_m_s2: float = Field(
        0.3, gt=0.0, description="Only update when | |f| − g | is below this, m/s²."
    )
    max_rate_deg_s: float = Field(
        5.0, gt=0.0, description="Only update when |ω| is below this, deg/s."
    )
    adaptive_gain: float = Field(
        10.0, ge=0.0,
        description="σ grows as sigma·(1 + adaptive_gain·| |f| − g | / g) (adaptive R) (-).",
    )
    every_n_samples: int = Field(
        10, ge=1, description="Apply the tilt update every n-th IMU sample (-)."
    )


class EulerUpdateConfig(StrictModel):
    """Roll/pitch updates from the IMU's on-chip Euler angles (BNO055 fusion output)."""

    enabled: bool = Field(
        True,
        description="Use on-chip roll/pitch (when the IMU sends them) as a measurement. A "
        "horizontal accelerometer bias and a tilt look alike to the laser-aided coupling "
        "until the attitude changes, which takes tens of seconds to separate; the on-chip "
        "angles settle roll within seconds.",
    )
    sigma_deg: float = Field(
        0.3, gt=0.0, description="σ of the on-chip roll and pitch, deg."
    )
    lag_s: float = Field(
        0.08, ge=0.0,
        description="Time constant of the on-chip fusion's first-order lag; the filter's own "
        "roll/pitch are passed through the same lag before comparing, s.",
    )
    every_n_samples: int = Field(
        5, ge=1, description="Apply the update every n-th IMU sample that has Euler angles (-)."
    )
    adaptive: bool = Field(
        True,
        description="Estimate the on-chip angles' actual error from the innovations (running "
        "mean of y² − H P Hᵀ) and use it when it exceeds sigma_deg, so a noisier or biased "
        "on-chip fusion is trusted less.",
    )
    adaptive_updates: int = Field(
        100, ge=2, description="Averaging length of the adaptive estimate, updates (-)."
    )
    chi2_probability: float = Field(
        0.999, gt=0.0, lt=1.0,
        description="Gate of the Euler update (2 rows), so a disturbed on-chip fusion "
        "(magnetic or shock) is ignored (-).",
    )


class LaserBiasConfig(StrictModel):
    """Per-scanner laser bias states: the scanner's systematic range error as a pose error that
    changes as the landmarks move through its field of view (ESKF only)."""

    enabled: bool = Field(
        True,
        description="Give each scanner six bias states (pose components). The LMS511's "
        "systematic range error (±25–35 mm on the data sheet) depends on where a landmark "
        "sits in range and beam angle, so the pose a scan gives is off by an amount that "
        "changes as the vessel moves and stays while it holds still. Modelled as white noise "
        "it would be averaged over many scans as if independent; as a state the IMU carries "
        "the motion over the bias's correlation length, and the laser keeps the long-term "
        "pose (the bias is bounded: no drift).",
    )
    correlation_length_m: float = Field(
        1.5, gt=0.0,
        description="Motion of the scanner's view of its landmarks over which the bias "
        "decorrelates (e^-1), and the distance from where its map was built over which it "
        "grows to its full σ, m. Rotations count as rotation_length_m × angle.",
    )
    rotation_length_m: float = Field(
        10.0, gt=0.0,
        description="Lever that turns an in-plane rotation into landmark motion (a typical "
        "target range), m.",
    )
    motion_step_m: float = Field(
        0.02, gt=0.0,
        description="The bias process steps once the view has moved this far since its last "
        "step, so that the measurements' millimetre noise does not add up to a distance, m.",
    )
    output_floor: bool = Field(
        True,
        description="The output's variance per axis is at least the bias's at the current "
        "view, (1 - e^(-d/L)) Σ (d the view's distance from the map's, the scanners "
        "combined as information). The bias steps along the view's path, so a vessel "
        "swinging back and forth averages one bias as fresh noise; the slow part the IMU "
        "cannot separate from the pose stays in the error. Only the reported σ changes, "
        "not the pose (on/off).",
    )


class RecoveryConfig(StrictModel):
    """Consistency monitoring of each scanner's updates and re-acquisition after a gate
    lock-out (ESKF; issue 11). A lock-out: one scanner's correct measurements all fail the
    chi-square gate because the state drifted (e.g. a gyro bias learned from two early
    outliers turned the yaw), while another scanner keeps the status OK so that the filter
    never coasts and the coast's re-localisation never runs."""

    enabled: bool = Field(True, description="Watch for lock-outs and re-acquire (on/off).")
    rejections_in_a_row: int = Field(
        10, ge=2,
        description="This many gate rejections in a row from one scanner is a lock-out (-).",
    )
    rejected_share: float = Field(
        0.8, gt=0.0, le=1.0,
        description="…or this share of one scanner's gated updates rejected within window_s "
        "(-).",
    )
    window_s: float = Field(
        2.0, gt=0.0, description="Window of the rejected share and of the NIS statistics, s."
    )
    min_updates_in_window: int = Field(
        10, ge=2, description="The share counts only with at least this many updates (-)."
    )
    agreement_sigmas: float = Field(
        3.0, gt=0.0,
        description="The rejected residuals must agree with one another: per measured "
        "direction, their RMS scatter about a quadratic trend in time is within this many "
        "σ of R. Scattered residuals (outliers, mis-associations) are left to the gate; "
        "residuals that move together say the state is wrong, not the scanner (-).",
    )
    hold_off_s: float = Field(
        2.0, ge=0.0,
        description="After a re-acquisition, the same scanner's next one waits this long, s.",
    )
    attitude_sigma_deg: float = Field(
        2.0, gt=0.0,
        description="σ the re-opened attitude axes get (yaw always; roll and pitch when "
        "their rows were among the inconsistent ones), deg.",
    )
    position_sigma_m: float = Field(
        0.5, gt=0.0, description="σ the re-opened position gets, m."
    )
    anchor_sigma_m: float = Field(
        0.01, ge=0.0,
        description="Added (as σ) to the scanner's map-anchor position components, whose "
        "cross-covariance with the re-opened states is dropped, m.",
    )
    anchor_sigma_deg: float = Field(
        0.05, ge=0.0, description="Likewise for the anchor's angle components, deg."
    )


class ThesisKfConfig(StrictModel):
    """The thesis baseline (eq. 4.28–4.32, table 4.1)."""

    acc_noise_mag_m_s2: float = Field(
        1.0, gt=0.0, description="accNoiseMag γ: Q = γ² B Bᵀ, m/s² (table 4.1)."
    )
    lrf_noise_mag_m: float = Field(
        0.1, gt=0.0, description="lrfNoiseMag ζ: R = ζ² H Hᵀ, m (table 4.1)."
    )
    roll_rate_noise_deg_s: float = Field(
        1.0, gt=0.0, description="Roll-rate noise magnitude for the roll state, deg/s."
    )
    roll_euler_noise_deg: float = Field(
        0.5, gt=0.0, description="σ of the on-chip Euler roll used as a roll update, deg."
    )
    pass_through_sigma_deg: float = Field(
        0.1, gt=0.0,
        description="σ reported for pitch/yaw, which are passed through (not filtered), deg.",
    )
    low_pass: bool = Field(
        False, description="Low-pass the accelerations before the filter (table 4.1 'low-pass')."
    )
    low_pass_cutoff_hz: float = Field(
        10.0, gt=0.0, description="Cut-off of the 2nd-order Butterworth low-pass, Hz."
    )
    gate_mode: Literal["chi2", "fixed_7cm", "none"] = Field(
        "fixed_7cm",
        description="The baseline's gate (the thesis used the fixed 7 cm rule, "
        "gate.fixed_jump_m; with thesis matching the scan matcher also runs algorithm 5's "
        "lines-only / arcs-only fallback before the filter applies the rule).",
    )
    fixed_jump_reference: Literal["prediction", "last_accepted"] = Field(
        "prediction",
        description="What the 7 cm rule compares a laser result with. 'prediction': the "
        "filter's predicted position at the scan, i.e. the previous match carried forward by "
        "the motion since (the thesis compares consecutive scans; at our 25 Hz the table 6.1 "
        "heave, 2.5 m/s peak, moves 10 cm per scan, which a consecutive-results rule rejects "
        "as a jump). 'last_accepted': the source's last accepted result, literally. The rule "
        "applies from fixed_jump_warmup_s after the reference, and after "
        "gate.fixed_max_consecutive_rejects rejections in a row the position and velocity "
        "covariance are re-opened and the result is applied (re-seed, which restarts the "
        "warm-up).",
    )
    fixed_jump_warmup_s: float = Field(
        1.5, ge=0.0,
        description="The 7 cm rule is not applied for this long after the reference or a "
        "re-seed, while the filter's velocity (unknown at the start) converges (thesis 4.6: "
        "the filter takes about 1.5 s to converge on the fig. 4.18 sine), s.",
    )


class FusionConfig(StrictModel):
    """Settings for the Kalman filter fusing IMU and laser."""

    filter: Literal["eskf", "thesis_wiener"] = Field(
        "eskf",
        description="'eskf': 15-state error-state Kalman filter at the IMU rate (default); "
        "'thesis_wiener': the thesis's Wiener-process KF for comparison.",
    )
    imu_name: str | None = Field(
        None, description="IMU of the rig to use; None = the first one in the rig."
    )

    # IMU error model (thesis table 5.1 + BNO055 datasheet).
    imu_noise_reference_rate_hz: float = Field(
        100.0, gt=0.0, description="Sample rate at which the white-noise σ below hold, Hz."
    )
    accel_noise_sigma_m_s2: Vec3 = Field(
        (0.0065, 0.0131, 0.0476),
        description="Accelerometer white noise σ per sample (surge, sway, heave), m/s² "
        "(thesis table 5.1).",
    )
    gyro_noise_sigma_deg_s: Vec3 = Field(
        (0.0732, 0.0732, 0.0732),
        description="Gyro white noise σ per sample, deg/s (table 5.1 'vel_roll', applied to all "
        "axes; its unit column is read as deg/s, which matches the BNO055 datasheet).",
    )
    accel_quantisation_m_s2: float = Field(
        0.01, ge=0.0, description="Accelerometer LSB (BNO055: 100 LSB per m/s²), m/s²."
    )
    gyro_quantisation_deg_s: float = Field(
        0.0625, ge=0.0, description="Gyro LSB (BNO055: 16 LSB per deg/s), deg/s."
    )
    imu_noise_scale: float = Field(
        2.0, gt=0.0,
        description="Multiplies the IMU white-noise σ in Q: margin for unmodelled errors "
        "(scale factor, misalignment, timing) (-).",
    )
    accel_bias_random_walk_m_s2_sqrt_s: float = Field(
        2e-3, ge=0.0, description="Accelerometer bias random walk, m/s² per √s."
    )
    gyro_bias_random_walk_deg_s_sqrt_s: float = Field(
        0.01, ge=0.0, description="Gyro bias random walk, deg/s per √s."
    )

    # Initial uncertainty.
    initial_velocity_sigma_m_s: float = Field(
        1.0, gt=0.0, description="σ of the initial (zero) velocity, m/s."
    )
    initial_tilt_sigma_deg: float = Field(
        3.0, gt=0.0, description="σ of roll/pitch levelled from the averaged accelerometer, deg."
    )
    initial_tilt_sigma_euler_deg: float = Field(
        1.0, gt=0.0, description="σ of roll/pitch taken from the on-chip Euler angles, deg."
    )
    reference_position_sigma_m: float = Field(
        1e-3, gt=0.0, description="σ of the (zero) position at the reference instant, m."
    )
    reference_yaw_sigma_deg: float = Field(
        0.01, gt=0.0, description="σ of the (zero) yaw at the reference instant, deg."
    )
    initial_accel_bias_sigma_m_s2: float = Field(
        0.05, gt=0.0,
        description="σ of the initial (zero) accelerometer bias, m/s² (a horizontal bias and a "
        "tilt look alike until the attitude changes, so this prior bounds the early roll error).",
    )
    initial_gyro_bias_sigma_deg_s: float = Field(
        0.15, gt=0.0,
        description="σ of the initial (zero) gyro bias, deg/s. The BNO055 in a fusion mode "
        "outputs offset-compensated rates (data sheet 3.6.5.3): its on-chip calibration "
        "removes the zero-rate offset (±1 °/s raw, which is why 0.5 °/s was once used) "
        "while it is still. What is left is the calibration's residual and the drift after "
        "it: the real MEMS gyro log at rest in ../shared/data/imu (MPU6050, 123 s, raw "
        "offsets 4.5 / 0.05 / 1.1 °/s) averaged over its first 2 s leaves at most "
        "0.03 °/s against any later 10 s, per axis (scripts/gyro_bias_spread.py). 0.15 °/s "
        "is five times that, for the temperature drift a vessel adds over hours, and covers "
        "the simulator's 0.1 °/s draws. A looser prior lets two early wrong yaw "
        "measurements teach the filter a gyro bias of 1–2 °/s within 0.1 s (issue 11).",
    )

    gate: GateConfig = Field(default_factory=GateConfig, description="Laser update gating.")
    tilt_update: TiltUpdateConfig = Field(
        default_factory=TiltUpdateConfig, description="Optional accelerometer tilt update."
    )
    euler_update: EulerUpdateConfig = Field(
        default_factory=EulerUpdateConfig, description="On-chip Euler roll/pitch update."
    )
    laser_bias: LaserBiasConfig = Field(
        default_factory=LaserBiasConfig,
        description="Per-scanner laser bias states (need map_anchors).",
    )
    map_anchors: bool = Field(
        True,
        description="ESKF: give each scanner's landmark map an error state of its own (a clone "
        "of the pose error at the instant the map was built), so that the prior's error then "
        "(velocity, tilt) is learned instead of staying in that scanner's measurements as a "
        "constant bias (on/off).",
    )

    map_noise_in_anchor: bool = Field(
        True,
        description="ESKF: at a scanner's first measurement against its map, add that "
        "measurement's R (in pose components) to the map anchor's covariance. The map is one "
        "scan, so that scan's noise and systematic range error are frozen into it and never "
        "average out; without this the output's σ shrinks below that offset. On by default "
        "since the landmark biases correlate (icp.landmark_bias_correlation_m): on the 18 "
        "cases 14 instead of 10 have an honest covariance, and on the random populations "
        "(seeds 1 and 2) 9 instead of 6 runs of 40 meet every target; the thesis sines' "
        "sway p95 grows 1.40 → 1.84 cm, within the 2 cm target (README, issue 11) (on/off).",
    )

    # Status.
    ok_min_updates: int = Field(
        5, ge=1, description="Accepted updates after the reference before status OK (-)."
    )
    ok_position_sigma_m: float = Field(
        0.03, gt=0.0, description="Largest position σ for status OK, m."
    )
    degraded_after_s: float = Field(
        0.25, gt=0.0, description="No accepted laser update for this long → DEGRADED, s."
    )
    lost_after_s: float = Field(
        5.0, gt=0.0, description="No accepted laser update for this long → LOST, s."
    )
    lost_position_sigma_m: float = Field(
        0.5, gt=0.0, description="Position σ above this → LOST, m."
    )

    recovery: RecoveryConfig = Field(
        default_factory=RecoveryConfig,
        description="Consistency monitoring and re-acquisition after a gate lock-out.",
    )
    relocalise_after_rejections: int = Field(
        10, ge=1,
        description="While coasting (DEGRADED), this many gate rejections in a row mean the "
        "coasted state drifted beyond its covariance: the position, velocity and accelerometer "
        "bias covariance are re-opened and the next measurement is applied (-).",
    )

    # Recovery without a jump.
    output_smoothing_time_constant_s: float = Field(
        0.5, ge=0.0,
        description="After a coast (DEGRADED/LOST), corrections of the state are blended into "
        "the output with this exponential time constant, s (0 = off).",
    )
    output_smoothing_window_s: float = Field(
        1.0, ge=0.0,
        description="For this long after the first accepted update that ends a coast, each "
        "update's correction is absorbed into the output offset, s.",
    )

    output_smoothing_extend_above_m: float = Field(
        0.005, ge=0.0,
        description="A correction larger than this during the smoothing window extends the "
        "window (the state is still re-converging after the coast), m.",
    )

    # Time handling.
    delay_buffer_s: float = Field(
        0.25, ge=0.0,
        description="History kept to apply a late laser measurement at its own time and "
        "re-propagate, s. Older measurements are rejected as stale.",
    )
    max_extrapolation_s: float = Field(
        0.1, ge=0.0,
        description="A measurement up to this far after the last IMU sample is applied after "
        "extrapolating with the last IMU values, s; later ones are rejected.",
    )
    max_imu_gap_s: float = Field(
        0.5, gt=0.0,
        description="An IMU gap longer than this is not integrated: the state coasts at "
        "constant velocity with inflated covariance, s.",
    )

    thesis: ThesisKfConfig = Field(
        default_factory=ThesisKfConfig, description="Thesis baseline settings."
    )
    axes: AxesConfig = Field(
        default_factory=AxesConfig, description="When an output axis counts as measured."
    )
    laser_only: LaserOnlyConfig = Field(
        default_factory=LaserOnlyConfig,
        description="The filter of the laser-only mode (no IMU: x, y, yaw from the "
        "horizontal scanner).",
    )
