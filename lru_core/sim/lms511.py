"""SICK LMS511 PRO model: beam layout, mirror timing and the range error model (table 3.2).

Beam layout: scanner-frame angles ``start + i·step`` (−95°…+95° by default, step exactly 1/6°
for the printed 0.1667°), beam i measured ``i·step/(360°·f)`` after beam 0.

Range errors, applied in this order to the true range of each beam:

1. **Mixed pixels** (fig. 4.13): where neighbouring beams hit different surfaces whose ranges
   differ by more than ``mixed_pixel_min_jump_m``, the beam on the far side of the edge
   partly sees the near object; with probability ``mixed_pixel_probability`` it returns
   ``near + w·(far − near)``, w ~ U(0, 1): a point floating between edge and background.
2. **No echo**: beyond the range limit for the target's remission ρ,
   ``min(max_range_m, max_range_dark_m·√(ρ/0.1))`` (40 m at 10 %, 80 m from 40 %), or with
   no target at all → 0.
3. **Spray** (probability ``spray_probability``): a droplet return at U(spray_range_m),
   if nearer than the target. **Dropout** (``dropout_probability``): 0.
4. **Systematic error** e(r, θ): fixed per scanner (seeded by ``systematic_seed`` or the
   scanner name, not the run seed) and smooth in range and beam angle, like a real device's
   repeatable calibration residual: ``e = B(r)·Σ_k a_k sin(κ_k r + ν_k θ + φ_k) / Σ_k a_k`` with
   3 terms of range wavelength 2–12 m and angle period 60–360°, so ``|e| ≤ B(r)`` where B(r)
   is ``systematic_error_scale`` × the data-sheet bound (25 mm to 10 m, 35 mm to 20 m, 50 mm
   beyond, with 2 m linear ramps between).
5. **Statistical error**: Gaussian, σ = ``range_noise_m`` (7 mm).
6. Returns nearer than ``min_range_m`` become 0; ranges are rounded to
   ``range_resolution_m`` (1 mm).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from ..config.sim import SimLms511Config
from ..types import Mount

_BOUND_R = np.array([0.0, 10.0, 12.0, 20.0, 22.0, 1000.0])
_BOUND_MM = np.array([25.0, 25.0, 35.0, 35.0, 50.0, 50.0])
_SYSTEMATIC_TERMS = 3


@dataclass(frozen=True)
class SystematicError:
    """A scanner's fixed, smooth range error pattern e(r, beam) (see module docstring)."""

    scale: float
    """Fraction of the data-sheet bound reached at the pattern's peaks."""
    range_wavenumber: NDArray[np.float64]
    """(K,) rad/m."""
    beam_phase: NDArray[np.float64]
    """(B, K) rad: ν_k·θ_i + φ_k per beam."""
    weight: NDArray[np.float64]
    """(K,) normalised so that Σ|weight| = 1."""

    @classmethod
    def create(cls, cfg: SimLms511Config, angles_rad: NDArray[np.float64], scanner: str):
        seed = cfg.systematic_seed
        if seed is None:
            seed = default_systematic_seed(scanner)
        rng = np.random.default_rng(seed)
        wavelength = rng.uniform(2.0, 12.0, _SYSTEMATIC_TERMS)
        period = np.deg2rad(rng.uniform(60.0, 360.0, _SYSTEMATIC_TERMS))
        phase = rng.uniform(0.0, 2.0 * np.pi, _SYSTEMATIC_TERMS)
        weight = rng.uniform(0.3, 1.0, _SYSTEMATIC_TERMS)
        return cls(
            scale=cfg.systematic_error_scale,
            range_wavenumber=2.0 * np.pi / wavelength,
            beam_phase=np.outer(angles_rad, 2.0 * np.pi / period) + phase,
            weight=weight / weight.sum(),
        )

    def evaluate(self, ranges_m: NDArray, beam_index: NDArray) -> NDArray[np.float64]:
        """e (m) for ranges (any shape) at the given beam indices (same shape)."""
        r = np.asarray(ranges_m, dtype=float)
        phase = self.beam_phase[np.asarray(beam_index)]
        pattern = np.sum(self.weight * np.sin(r[..., None] * self.range_wavenumber + phase), -1)
        return bound_m(r) * self.scale * pattern


def default_systematic_seed(scanner: str) -> int:
    """The seed of a scanner's systematic-error pattern when its config sets none."""
    return zlib.crc32(scanner.encode("utf-8"))


def bound_m(ranges_m: NDArray) -> NDArray[np.float64]:
    """Data-sheet systematic accuracy bound (m) at each range."""
    return np.interp(ranges_m, _BOUND_R, _BOUND_MM) * 1e-3


@dataclass(frozen=True)
class Lms511:
    """One simulated scanner: its beam layout in B and its error model."""

    name: str
    cfg: SimLms511Config
    mount: Mount
    time_offset_s: float
    start_angle_rad: float
    step_rad: float
    angles_rad: NDArray[np.float64]
    """(B,) scanner-frame beam angles, rad."""
    directions_b: NDArray[np.float64]
    """(B, 3) unit beam directions in B."""
    systematic: SystematicError

    @classmethod
    def create(cls, name: str, cfg: SimLms511Config, mount: Mount, time_offset_s: float = 0.0):
        step = math.radians(cfg.step_deg)
        start = math.radians(cfg.start_angle_deg)
        angles = start + step * np.arange(cfg.beam_count)
        local = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
        return cls(
            name=name,
            cfg=cfg,
            mount=mount,
            time_offset_s=float(time_offset_s),
            start_angle_rad=start,
            step_rad=step,
            angles_rad=angles,
            directions_b=np.ascontiguousarray(local @ mount.rotation.T),
            systematic=SystematicError.create(cfg, angles, name),
        )

    @property
    def scan_rate_hz(self) -> float:
        return self.cfg.scan_rate_hz

    @property
    def beam_dt_s(self) -> float:
        """Seconds between consecutive beams along the mirror sweep."""
        return self.step_rad / (2.0 * math.pi * self.cfg.scan_rate_hz)

    @property
    def beam_count(self) -> int:
        return int(self.angles_rad.shape[0])

    def scan_indices(self, clock_origin: float, t_start: float, t_end: float) -> range:
        """Indices k of the scans (first beam at ``clock_origin + offset + k/f``) whose first
        beam falls in [t_start, t_end)."""
        f = self.cfg.scan_rate_hz
        first = clock_origin + self.time_offset_s
        k0 = max(0, int(math.ceil((t_start - first) * f - 1e-9)))
        k1 = max(k0, int(math.ceil((t_end - first) * f - 1e-9)))
        return range(k0, k1)

    def scan_time(self, clock_origin: float, k: NDArray) -> NDArray[np.float64]:
        """First-beam times of scans k, s."""
        return clock_origin + self.time_offset_s + np.asarray(k) / self.cfg.scan_rate_hz

    def apply_errors(
        self,
        true_ranges: NDArray[np.float64],
        reflectivity: NDArray[np.float64],
        surface: NDArray[np.int64],
        normals: NDArray[np.float64],
        uniforms: NDArray[np.float64],
    ) -> NDArray[np.float32]:
        """Measured ranges (S, B) float32 m (0 = no echo) from true ranges (inf = no target),
        the remission and the id of the surface each beam hit (S, B), and random draws: standard
        normals (S, B) and uniforms (S, 2B) (events, then values)."""
        shape = true_ranges.shape
        b = shape[1]
        u_event = np.ascontiguousarray(uniforms[:, :b])
        u_value = np.ascontiguousarray(uniforms[:, b:])
        c = self.cfg
        out = np.empty(shape, dtype=np.float32)
        _apply_errors(
            np.ascontiguousarray(true_ranges, dtype=np.float64),
            np.ascontiguousarray(reflectivity, dtype=np.float64),
            np.ascontiguousarray(surface, dtype=np.int64),
            np.ascontiguousarray(normals),
            u_event,
            u_value,
            self.systematic.range_wavenumber,
            np.ascontiguousarray(self.systematic.beam_phase),
            self.systematic.weight,
            self.systematic.scale,
            _BOUND_R,
            _BOUND_MM * 1e-3,
            c.range_noise_m,
            c.range_resolution_m,
            c.max_range_m,
            c.max_range_dark_m,
            c.min_range_m,
            c.dropout_probability,
            c.spray_probability,
            c.spray_range_m[0],
            c.spray_range_m[1],
            c.mixed_pixel_probability,
            c.mixed_pixel_min_jump_m,
            out,
        )
        return out


@numba.njit(cache=True)
def _interp(x, xs, ys):
    if x <= xs[0]:
        return ys[0]
    for j in range(1, xs.shape[0]):
        if x <= xs[j]:
            f = (x - xs[j - 1]) / (xs[j] - xs[j - 1])
            return ys[j - 1] + f * (ys[j] - ys[j - 1])
    return ys[-1]


@numba.njit(cache=True, parallel=True)
def _apply_errors(
    true_r, refl, surface, normals, u_event, u_value, wavenumber, beam_phase, weight, scale,
    bound_r, bound_m_tab, sigma, quantum, max_range, max_range_dark, min_range,
    p_drop, p_spray, spray_lo, spray_hi, p_mixed, min_jump, out,
):
    n_scans, n_beams = true_r.shape
    for s in numba.prange(n_scans):
        r = true_r[s].copy()
        # 1. mixed pixels at depth edges (decided on the true ranges).
        for i in range(n_beams - 1):
            a = true_r[s, i]
            b = true_r[s, i + 1]
            edge = surface[s, i] != surface[s, i + 1] and abs(a - b) > min_jump
            if edge and math.isfinite(a) and math.isfinite(b):
                far = i if a > b else i + 1
                if u_event[s, far] >= 1.0 - p_mixed:
                    near = min(a, b)
                    r[far] = near + u_value[s, far] * (max(a, b) - near)
        for i in range(n_beams):
            x = r[i]
            if math.isfinite(x):
                limit = max_range_dark * math.sqrt(refl[s, i] / 0.1)
                if limit > max_range:
                    limit = max_range
                if x > limit:
                    x = math.inf
            u = u_event[s, i]
            if u < p_spray:
                spray = spray_lo + u_value[s, i] * (spray_hi - spray_lo)
                if spray < x:
                    x = spray
            elif u < p_spray + p_drop:
                x = math.inf
            if not math.isfinite(x):
                out[s, i] = 0.0
                continue
            pattern = 0.0
            for k in range(wavenumber.shape[0]):
                pattern += weight[k] * math.sin(x * wavenumber[k] + beam_phase[i, k])
            x += scale * _interp(x, bound_r, bound_m_tab) * pattern + sigma * normals[s, i]
            if x < min_range:
                out[s, i] = 0.0
                continue
            if quantum > 0.0:
                x = round(x / quantum) * quantum
            out[s, i] = x
