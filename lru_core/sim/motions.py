"""Vessel/sled motions: t → pose of the body frame B with analytic derivatives.

A motion is evaluated on the absolute clock in a fixed, level world frame W (z up) and
returns a :class:`MotionState`: position (N, 3) m, velocity, acceleration, ZYX roll/pitch/yaw
(N, 3) rad and their first and second time derivatives. All shipped motions are sums of
sines (analytic derivatives) or cubic splines (analytic piecewise derivatives).

:class:`ReferencedMotion` re-expresses a motion in the level reference frame L of
:mod:`lru_core.frames`: origin and heading at the reference instant, so that position and
yaw are zero there; roll and pitch stay absolute.

Degrees of freedom are ordered (surge x, sway y, heave z, roll, pitch, yaw).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from ..frames import rot_z
from .errors import ScenarioError

DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
ROTATIONAL = (False, False, False, True, True, True)


@dataclass(frozen=True)
class MotionState:
    """Pose of B and its derivatives at N instants (all (N, 3); m, m/s, m/s², rad, rad/s…)."""

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    rpy: NDArray[np.float64]
    rpy_rate: NDArray[np.float64]
    rpy_acceleration: NDArray[np.float64]

    def body_rate(self) -> NDArray[np.float64]:
        """Angular rate ω_B (N, 3) rad/s in B, from R_LBᵀ·dR_LB/dt for ZYX Euler angles."""
        roll, pitch = self.rpy[:, 0], self.rpy[:, 1]
        dr, dp, dy = self.rpy_rate[:, 0], self.rpy_rate[:, 1], self.rpy_rate[:, 2]
        sr, cr = np.sin(roll), np.cos(roll)
        sp, cp = np.sin(pitch), np.cos(pitch)
        return np.stack(
            [dr - dy * sp, dp * cr + dy * sr * cp, -dp * sr + dy * cr * cp], axis=1
        )


def _stack6(values: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    return values[:, 0:3], values[:, 3:6]


class Motion(Protocol):
    def state(self, t: ArrayLike) -> MotionState: ...


@dataclass(frozen=True)
class HarmonicMotion:
    """``q(t) = Σ_k sin(θ_k)·S_k + cos(θ_k)·C_k``, θ_k = 2π f_k t + φ_k, per DoF.

    ``frequency_hz`` (K,), ``phase_rad`` (K,), ``sin_gain``/``cos_gain`` (K, 6) in m or rad.
    """

    frequency_hz: NDArray[np.float64]
    phase_rad: NDArray[np.float64]
    sin_gain: NDArray[np.float64]
    cos_gain: NDArray[np.float64]

    def state(self, t: ArrayLike) -> MotionState:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        theta = np.outer(t, 2.0 * np.pi * self.frequency_hz) + self.phase_rad
        out = np.hstack([np.sin(theta), np.cos(theta)]) @ self._gains()
        p, r = _stack6(out[:, 0:6])
        v, dr = _stack6(out[:, 6:12])
        a, ddr = _stack6(out[:, 12:18])
        return MotionState(p, v, a, r, dr, ddr)

    def _gains(self) -> NDArray[np.float64]:
        """(2K, 18): [sin θ, cos θ] @ gains = [q, dq/dt, d²q/dt²]."""
        w = (2.0 * np.pi * self.frequency_hz)[:, None]
        s, c = self.sin_gain, self.cos_gain
        return np.block([[s, -w * c, -(w**2) * s], [c, w * s, -(w**2) * c]])

    def __add__(self, other: "HarmonicMotion") -> "HarmonicMotion":
        return HarmonicMotion(
            np.concatenate([self.frequency_hz, other.frequency_hz]),
            np.concatenate([self.phase_rad, other.phase_rad]),
            np.vstack([self.sin_gain, other.sin_gain]),
            np.vstack([self.cos_gain, other.cos_gain]),
        )


@dataclass(frozen=True)
class SineComponent:
    """One term ``A·sin(2π f t + φ)`` (or cosine) on one DoF; A in m or degrees."""

    dof: str
    amplitude: float
    frequency_hz: float
    phase_deg: float = 0.0
    shape: str = "sine"


def sines(components: list[SineComponent]) -> HarmonicMotion:
    """A :class:`HarmonicMotion` from sine/cosine terms (rotational amplitudes in degrees)."""
    k = len(components)
    sin_gain = np.zeros((k, 6))
    cos_gain = np.zeros((k, 6))
    freq = np.zeros(k)
    phase = np.zeros(k)
    for i, comp in enumerate(components):
        if comp.dof not in DOFS:
            raise ScenarioError(f"unknown motion DoF {comp.dof!r}; use one of {DOFS}")
        if comp.shape not in ("sine", "cosine"):
            raise ScenarioError(f"motion shape must be 'sine' or 'cosine', got {comp.shape!r}")
        d = DOFS.index(comp.dof)
        amp = math.radians(comp.amplitude) if ROTATIONAL[d] else comp.amplitude
        (sin_gain if comp.shape == "sine" else cos_gain)[i, d] = amp
        freq[i] = comp.frequency_hz
        phase[i] = math.radians(comp.phase_deg)
    return HarmonicMotion(freq, phase, sin_gain, cos_gain)


def static_motion() -> HarmonicMotion:
    """No motion at all."""
    return sines([])


def table_6_1_motion() -> HarmonicMotion:
    """Thesis table 6.1: surge 0.5 m @ 0.1 Hz, sway 1 m @ 0.1 Hz, heave 2 m @ 0.2 Hz and
    roll 10° @ 0.1 Hz."""
    return sines(
        [
            SineComponent("surge", 0.5, 0.1),
            SineComponent("sway", 1.0, 0.1),
            SineComponent("heave", 2.0, 0.2),
            SineComponent("roll", 10.0, 0.1),
        ]
    )


_SLED_TABLE_6_2 = {
    "1": [("sine", 0.2, 0.15), ("sine", 0.1, 0.25), ("cosine", 0.3, 0.09)],
    "2": [("sine", 0.5, 0.1)],
    "3": [("sine", 0.5, 0.3)],
    "4": [("sine", 0.69, 0.2)],
}
SLED_MOTIONS = tuple(f"{p}{n}" for n in "1234" for p in ("ss", "s"))
"""Names of the table 6.2 sled motions: ss1, s1, …, ss4, s4."""


def sled_motion(name: str) -> HarmonicMotion:
    """Thesis table 6.2 sled motion: ``sN`` = sway only, ``ssN`` = the rail at 45° (surge and
    sway each with amplitude ·√2/2, eq. 6.1)."""
    key = name.replace(" ", "").lower()
    match = re.fullmatch(r"(ss|s)([1-4])", key)
    if match is None:
        raise ScenarioError(f"unknown sled motion {name!r}; use one of {', '.join(SLED_MOTIONS)}")
    both = match.group(1) == "ss"
    scale = math.sqrt(2.0) / 2.0 if both else 1.0
    comps = []
    for shape, amp, freq in _SLED_TABLE_6_2[match.group(2)]:
        comps.append(SineComponent("sway", amp * scale, freq, shape=shape))
        if both:
            comps.append(SineComponent("surge", amp * scale, freq, shape=shape))
    return sines(comps)


# --- JONSWAP beam sea -----------------------------------------------------------------------

# Spectral shape of each DoF's response to a beam sea for a ~50 m crew vessel: a damped
# second-order resonance (natural frequency Hz, damping ratio) times a low-pass for wave
# lengths shorter than the hull. Only the *shape* matters; amplitudes are set by the standard
# deviations below, which are typical for a 50 m FCS at Hs = 2 m and scale linearly with Hs.
_VESSEL_RESPONSE = {
    #         fn [Hz]  zeta   cut [Hz]  σ at Hs=2 m (m / deg)
    "surge": (0.08, 0.60, 0.30, 0.06),
    "sway": (0.12, 0.50, 0.35, 0.18),
    "heave": (0.22, 0.35, 0.40, 0.45),
    "roll": (0.14, 0.08, 0.45, 1.6),
    "pitch": (0.20, 0.30, 0.40, 0.6),
    "yaw": (0.10, 0.50, 0.35, 0.25),
}


def jonswap_spectrum(f_hz: NDArray[np.float64], hs_m: float, tp_s: float, gamma: float = 3.3):
    """JONSWAP wave elevation spectrum S(f), m²/Hz, normalised so that 4·√m0 = Hs."""
    fp = 1.0 / tp_s
    sigma = np.where(f_hz <= fp, 0.07, 0.09)
    shape = f_hz**-5.0 * np.exp(-1.25 * (fp / f_hz) ** 4)
    peak = gamma ** np.exp(-((f_hz - fp) ** 2) / (2.0 * sigma**2 * fp**2))
    s = shape * peak
    m0 = np.trapezoid(s, f_hz)
    return s * (hs_m / 4.0) ** 2 / m0


def tp_from_tz(tz_s: float, gamma: float = 3.3) -> float:
    """Peak period from the zero up-crossing period (DNV-RP-C205 fit for JONSWAP)."""
    ratio = 0.6673 + 0.05037 * gamma - 0.006230 * gamma**2 + 0.0003341 * gamma**3
    return tz_s / ratio


def jonswap_motion(
    rng: np.random.Generator,
    hs_m: float = 2.0,
    tz_s: float = 5.5,
    gamma: float = 3.3,
    components: int = 120,
    f_min_hz: float = 0.05,
    f_max_hz: float = 0.8,
    scale: dict[str, float] | None = None,
    heave_response: str = "vessel",
) -> HarmonicMotion:
    """6-DoF response of a 50 m crew vessel to a JONSWAP beam sea (random phases, seeded).

    The wave train is ``components`` sinusoids with jittered frequencies in
    [f_min, f_max] (energy mostly 0.1–0.6 Hz, section 2.2). Each DoF filters the waves
    through its response shape; its standard deviation is set to the typical value for
    Hs = 2 m times ``Hs/2`` times ``scale[dof]`` (default 1). With ``heave_response =
    "surface"`` heave is the surface elevation itself (a hull riding long waves, RAO 1):
    4σ of heave is then Hs and its spectral peak the sea's Tp.
    """
    if heave_response not in ("vessel", "surface"):
        raise ScenarioError(f"heave_response must be 'vessel' or 'surface', got {heave_response!r}")
    edges = np.linspace(f_min_hz, f_max_hz, components + 1)
    df = np.diff(edges)
    freq = edges[:-1] + df * rng.uniform(0.0, 1.0, components)
    wave_phase = rng.uniform(0.0, 2.0 * np.pi, components)
    s_wave = jonswap_spectrum(freq, hs_m, tp_from_tz(tz_s, gamma), gamma)
    wave_amp = np.sqrt(2.0 * s_wave * df)
    sin_gain = np.zeros((components, 6))
    cos_gain = np.zeros((components, 6))
    for d, dof in enumerate(DOFS):
        fn, zeta, cut, sigma_hs2 = _VESSEL_RESPONSE[dof]
        r = freq / fn
        h = 1.0 / (1.0 - r**2 + 2j * zeta * r) / (1.0 + 1j * freq / cut) ** 2
        resp = wave_amp * h
        sigma_now = math.sqrt(float(np.sum(np.abs(resp) ** 2) / 2.0))
        target = sigma_hs2 * hs_m / 2.0 * (scale or {}).get(dof, 1.0)
        if ROTATIONAL[d]:
            target = math.radians(target)
        resp *= target / sigma_now if sigma_now > 0 else 0.0
        # A per-DoF random phase offset stands in for the hull's lever arms between DoFs.
        resp *= np.exp(1j * rng.uniform(0.0, 2.0 * np.pi))
        if dof == "heave" and heave_response == "surface":
            resp = wave_amp * (scale or {}).get(dof, 1.0) + 0j
        sin_gain[:, d] = resp.real
        cos_gain[:, d] = resp.imag
    return HarmonicMotion(freq, wave_phase, sin_gain, cos_gain)


def drift_motion(
    rng: np.random.Generator,
    speed_m_s: float = 0.02,
    yaw_rate_deg_s: float = 0.02,
    components: int = 6,
) -> HarmonicMotion:
    """Slow wander of a vessel holding position without DP: surge, sway and yaw as a sum of
    low-frequency sines (0.008–0.03 Hz) with RMS speed ``speed_m_s`` and RMS yaw rate."""
    freq = rng.uniform(0.008, 0.03, (3, components))
    phase = rng.uniform(0.0, 2.0 * np.pi, (3, components))
    sin_gain = np.zeros((3 * components, 6))
    targets = (speed_m_s, speed_m_s, math.radians(yaw_rate_deg_s))
    for j, (dof, target) in enumerate(zip((0, 1, 5), targets)):
        weights = rng.uniform(0.5, 1.0, components)
        # RMS rate of Σ A_k sin(ω_k t) is sqrt(Σ (A_k ω_k)² / 2).
        rate_rms = np.sqrt(np.sum((weights * 2 * np.pi * freq[j]) ** 2) / 2.0)
        sin_gain[j * components : (j + 1) * components, dof] = weights * target / rate_rms
    return HarmonicMotion(
        freq.reshape(-1), phase.reshape(-1), sin_gain, np.zeros_like(sin_gain)
    )


def _smoothstep(tau: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
    """s(τ) = 3τ² − 2τ³ on [0, 1] (clipped outside), with ds/dτ and d²s/dτ²."""
    inside = (tau > 0.0) & (tau < 1.0)
    tc = np.clip(tau, 0.0, 1.0)
    return (
        3.0 * tc**2 - 2.0 * tc**3,
        np.where(inside, 6.0 * tc * (1.0 - tc), 0.0),
        np.where(inside, 6.0 - 12.0 * tc, 0.0),
    )


@dataclass(frozen=True)
class SteadyDrift:
    """A steady drift: constant velocity (W, m/s) and yaw rate (rad/s) from ``start_s``, the
    speed rising smoothly (smoothstep) over ``ramp_s`` so acceleration has no step."""

    velocity: NDArray[np.float64]
    yaw_rate: float
    start_s: float
    ramp_s: float

    def state(self, t: ArrayLike) -> MotionState:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tau = (t - self.start_s) / self.ramp_s
        speed, dspeed, _ = _smoothstep(tau)
        tc = np.clip(tau, 0.0, 1.0)
        # ∫ s dt: ramp·(τ³ − τ⁴/2) while ramping, then ramp/2 + the time since.
        distance = np.where(
            tau < 1.0,
            self.ramp_s * (tc**3 - 0.5 * tc**4),
            0.5 * self.ramp_s + (t - self.start_s - self.ramp_s),
        )
        accel = dspeed / self.ramp_s
        v = np.asarray(self.velocity, dtype=float)
        yaw = np.array([0.0, 0.0, self.yaw_rate])
        return MotionState(
            np.outer(distance, v),
            np.outer(speed, v),
            np.outer(accel, v),
            np.outer(distance, yaw),
            np.outer(speed, yaw),
            np.outer(accel, yaw),
        )


@dataclass(frozen=True)
class GrowingMotion:
    """``g(t)·m(t)``: a motion (a sea) whose amplitude goes from ``gain_start`` to
    ``gain_end`` between ``start_s`` and ``end_s`` (smoothstep, so g' is continuous)."""

    motion: Motion
    start_s: float
    end_s: float
    gain_start: float
    gain_end: float

    def state(self, t: ArrayLike) -> MotionState:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        span = self.end_s - self.start_s
        s, ds, dds = _smoothstep((t - self.start_s) / span)
        dg = self.gain_end - self.gain_start
        g = (self.gain_start + dg * s)[:, None]
        g1 = (dg * ds / span)[:, None]
        g2 = (dg * dds / span**2)[:, None]
        m = self.motion.state(t)
        # (g·q)' = g'q + g q',  (g·q)'' = g''q + 2g'q' + g q''.
        return MotionState(
            g * m.position,
            g1 * m.position + g * m.velocity,
            g2 * m.position + 2.0 * g1 * m.velocity + g * m.acceleration,
            g * m.rpy,
            g1 * m.rpy + g * m.rpy_rate,
            g2 * m.rpy + 2.0 * g1 * m.rpy_rate + g * m.rpy_acceleration,
        )


# --- measured motion (Seapath logs) ---------------------------------------------------------

_PSXN23 = re.compile(
    r"^(\S+)\s+\$PSXN,23,([-+0-9.]+),([-+0-9.]+),([-+0-9.]+),([-+0-9.]+)\*[0-9A-Fa-f]{2}"
)


def read_psxn23(path: str | Path) -> NDArray[np.float64]:
    """``$PSXN,23`` rows of a Seapath log as (N, 5): t (s since the first), roll °, pitch °,
    heading °, heave m."""
    import datetime as dt

    rows = []
    try:
        lines = Path(path).read_text(encoding="ascii", errors="replace").splitlines()
    except OSError as err:
        raise ScenarioError(f"cannot read motion file {path}: {err.strerror}") from None
    for line in lines:
        m = _PSXN23.match(line)
        if m is None:
            continue
        stamp = dt.datetime.fromisoformat(m.group(1).replace("Z", "+00:00")).timestamp()
        rows.append([stamp, *(float(m.group(i)) for i in range(2, 6))])
    if len(rows) < 4:
        raise ScenarioError(f"motion file {path} holds fewer than 4 $PSXN,23 samples")
    data = np.asarray(rows)
    data[:, 0] -= data[0, 0]
    if np.any(np.diff(data[:, 0]) <= 0):
        raise ScenarioError(f"motion file {path}: $PSXN,23 times are not increasing")
    return data


@dataclass(frozen=True)
class MeasuredMotion:
    """Roll, pitch, heave (and optionally heading) from a log, through cubic splines.

    Sign conventions: Seapath roll is positive port side up (= our roll, x toward the bow,
    y to port); Seapath pitch is bow up, our ZYX pitch is bow *down*, so it is negated;
    Seapath heave is taken as positive **down** (``heave_sign = -1``; the log's own
    convention is not verified), so z = −heave. Heading changes enter yaw, wrapped and
    scaled by ``yaw_scale`` (0 by default: a gangway vessel holds heading).
    """

    splines: tuple[CubicSpline, ...]
    """Splines of (roll rad, pitch rad, z m, yaw rad) over file seconds."""
    start_s: float
    span_s: float

    def state(self, t: ArrayLike) -> MotionState:
        t = np.atleast_1d(np.asarray(t, dtype=float)) + self.start_s
        if t.min() < -1e-9 or t.max() > self.span_s + 1e-9:
            raise ScenarioError(
                f"measured motion covers 0…{self.span_s:.1f} s of its file, asked for "
                f"{t.min():.1f}…{t.max():.1f} s (shorten the duration or lower start_s)"
            )
        roll, pitch, z, yaw = (np.stack([s(t, k) for k in range(3)]) for s in self.splines)
        n = t.shape[0]
        zeros = np.zeros((3, n))
        pos = [np.stack([zeros[k], zeros[k], z[k]], axis=1) for k in range(3)]
        rpy = [np.stack([roll[k], pitch[k], yaw[k]], axis=1) for k in range(3)]
        return MotionState(pos[0], pos[1], pos[2], rpy[0], rpy[1], rpy[2])


def measured_motion(
    path: str | Path,
    start_s: float = 0.0,
    roll_scale: float = 1.0,
    pitch_scale: float = 1.0,
    heave_scale: float = 1.0,
    yaw_scale: float = 0.0,
    heave_sign: float = -1.0,
) -> MeasuredMotion:
    data = read_psxn23(path)
    t = data[:, 0]
    heading = np.unwrap(np.deg2rad(data[:, 3]))
    columns = (
        np.deg2rad(data[:, 1]) * roll_scale,
        -np.deg2rad(data[:, 2]) * pitch_scale,
        heave_sign * data[:, 4] * heave_scale,
        # Heading is clockwise from north; our yaw is counter-clockwise.
        -(heading - heading[0]) * yaw_scale,
    )
    splines = tuple(CubicSpline(t, c, bc_type="natural") for c in columns)
    if start_s < 0 or start_s >= t[-1]:
        raise ScenarioError(f"start_s {start_s} outside the motion file's 0…{t[-1]:.1f} s")
    return MeasuredMotion(splines, float(start_s), float(t[-1]))


# --- composition and the reference frame ----------------------------------------------------


@dataclass(frozen=True)
class SumMotion:
    """The sum of several motions (positions and Euler angles add)."""

    parts: tuple[Motion, ...]

    def state(self, t: ArrayLike) -> MotionState:
        states = [m.state(t) for m in self.parts]
        return MotionState(
            *(sum(getattr(s, f) for s in states) for f in MotionState.__dataclass_fields__)
        )


@dataclass(frozen=True)
class ReferencedMotion:
    """A motion expressed in L: origin and heading of B at ``t_ref`` (frames contract)."""

    motion: Motion
    t_ref: float
    origin_w: NDArray[np.float64]
    yaw_ref: float

    @classmethod
    def at(cls, motion: Motion, t_ref: float) -> "ReferencedMotion":
        s = motion.state(np.array([t_ref]))
        return cls(motion, float(t_ref), s.position[0].copy(), float(s.rpy[0, 2]))

    def state(self, t: ArrayLike) -> MotionState:
        s = self.motion.state(t)
        r = rot_z(-self.yaw_ref)
        rpy = s.rpy.copy()
        rpy[:, 2] -= self.yaw_ref
        return MotionState(
            (s.position - self.origin_w) @ r.T,
            s.velocity @ r.T,
            s.acceleration @ r.T,
            rpy,
            s.rpy_rate,
            s.rpy_acceleration,
        )
