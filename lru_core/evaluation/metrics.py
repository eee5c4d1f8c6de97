"""Error statistics of an estimated pose track against truth.

Errors are absolute per axis (m for x/y/z, degrees for angles, since these figures are read by
people), taken at the estimate's output times after a convergence window.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..frames import wrap_angle
from ..recording import TruthTrack

AXES = ("x", "y", "z", "roll", "pitch", "yaw")
CONVERGED_HOLD_S = 2.0


@dataclass(frozen=True)
class AxisStats:
    median: float
    p95: float
    max: float


@dataclass(frozen=True)
class ErrorReport:
    """Per-axis |error| after the convergence window, plus jump and convergence figures."""

    axes: dict[str, AxisStats]
    """Per axis: m for x, y, z; degrees for roll, pitch, yaw."""
    abs_errors: dict[str, NDArray[np.float64]]
    """Per axis, the |error| samples the stats were taken from (for box plots)."""
    max_jump_m: float
    """Largest change of position error between consecutive outputs, m."""
    convergence_time_s: float
    """Seconds from the first output until the position error falls below the threshold and
    stays there for :data:`CONVERGED_HOLD_S`."""
    n_samples: int
    convergence_axis: str | None = None
    """The translation that held convergence up: the largest at the last output at or above
    the threshold before it (any, if it never converged); None if below from the start."""


def pose_errors(
    est_t: NDArray[np.float64],
    est_position: NDArray[np.float64],
    est_rpy: NDArray[np.float64],
    truth: TruthTrack,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Signed errors (estimate − truth) at the estimate times: position (N,3) m, rpy (N,3) rad."""
    true_pos, true_rpy = truth.interpolate(est_t)
    return est_position - true_pos, np.asarray(wrap_angle(est_rpy - true_rpy))


def error_report(
    est_t: NDArray[np.float64],
    est_position: NDArray[np.float64],
    est_rpy: NDArray[np.float64],
    truth: TruthTrack,
    warmup_s: float = 3.0,
    converged_below_m: float = 0.02,
) -> ErrorReport:
    """Statistics of |estimate − truth| after ``warmup_s`` seconds of output."""
    inside, keep = _scored_outputs(est_t, truth, warmup_s)
    est_t, est_position, est_rpy = est_t[inside], est_position[inside], est_rpy[inside]
    if est_t.size == 0:
        raise ValueError("no estimated poses fall inside the truth track")
    pos_err, rpy_err = pose_errors(est_t, est_position, est_rpy, truth)
    if not keep.any():
        raise ValueError(f"the run is shorter than the {warmup_s} s convergence window")
    abs_err = {
        **{a: np.abs(pos_err[keep, i]) for i, a in enumerate(AXES[:3])},
        **{a: np.rad2deg(np.abs(rpy_err[keep, i])) for i, a in enumerate(AXES[3:])},
    }
    stats = {
        a: AxisStats(float(np.median(e)), float(np.percentile(e, 95)), float(np.max(e)))
        for a, e in abs_err.items()
    }
    jumps = np.linalg.norm(np.diff(pos_err[keep], axis=0), axis=1)
    abs_pos = np.abs(pos_err)
    conv = convergence_time(est_t, np.max(abs_pos, axis=1), converged_below_m)
    return ErrorReport(
        axes=stats,
        abs_errors=abs_err,
        max_jump_m=float(jumps.max()) if jumps.size else 0.0,
        convergence_time_s=conv,
        n_samples=int(keep.sum()),
        convergence_axis=convergence_axis(est_t, abs_pos, converged_below_m, conv),
    )


def convergence_axis(
    t: NDArray[np.float64], abs_position_error: NDArray[np.float64], threshold: float,
    convergence_s: float,
) -> str | None:
    """Which of x, y, z kept the position error at or above ``threshold`` last before
    ``convergence_s`` (from ``t[0]``; inf: the last such output of all); None if none was."""
    above = np.max(abs_position_error, axis=1) >= threshold
    above &= t - t[0] < convergence_s
    hits = np.nonzero(above)[0]
    if not hits.size:
        return None
    return AXES[int(np.argmax(abs_position_error[hits[-1]]))]


def convergence_time(
    t: NDArray[np.float64], error: NDArray[np.float64], threshold: float
) -> float:
    """First time (from ``t[0]``) after which ``error < threshold`` holds for 2 s; inf if never."""
    below = error < threshold
    # Index of the next sample at or above the threshold, for every sample.
    next_bad = np.full(t.size, t.size)
    bad_idx = np.nonzero(~below)[0]
    if bad_idx.size:
        pos = np.searchsorted(bad_idx, np.arange(t.size))
        has_next = pos < bad_idx.size
        next_bad[has_next] = bad_idx[pos[has_next]]
    t_next_bad = np.append(t, np.inf)[next_bad]
    ok = below & (t_next_bad - t >= CONVERGED_HOLD_S)
    hits = np.nonzero(ok)[0]
    return float(t[hits[0]] - t[0]) if hits.size else float("inf")


NORMALISED_BOUNDS = (2.0, 3.0)
COVERAGE_TARGETS = {2.0: 0.95, 3.0: 0.995}
"""Honest covariance (issue 11): |error| / σ within 2 for ≥ 95 % and within 3 for ≥ 99.5 %
of the outputs, per axis (a Gaussian gives 95.4 % and 99.7 %)."""


@dataclass(frozen=True)
class Coverage:
    """Per axis, the fraction of outputs whose normalised error |error| / σ lies within each
    bound of :data:`NORMALISED_BOUNDS` (σ from the output's own covariance)."""

    within: dict[float, dict[str, float]]
    """bound → axis → fraction 0…1."""
    n_samples: int

    def meets_targets(self) -> bool:
        return all(
            frac >= COVERAGE_TARGETS[bound]
            for bound, per_axis in self.within.items()
            for frac in per_axis.values()
        )


@dataclass(frozen=True)
class ClaimedErrors:
    """Per axis, how often the output flagged the axis unmeasured, and the |error| where it
    did not: a confident wrong number is worse than "not measured" (issue 11), so a run that
    loses heave and says so reads apart from one that is wrong while claiming it."""

    flagged: dict[str, float]
    """axis → fraction 0…1 of the outputs with the axis flagged unmeasured."""
    p95: dict[str, float]
    """axis → p95 of |error| over the outputs that claim the axis measured (m for x, y, z;
    degrees for angles); nan when none do."""
    max: dict[str, float]
    """axis → largest such |error|, same units."""


def claimed_errors(
    est_t: NDArray[np.float64],
    est_position: NDArray[np.float64],
    est_rpy: NDArray[np.float64],
    unmeasured: NDArray[np.bool_],
    truth: TruthTrack,
    warmup_s: float = 3.0,
) -> ClaimedErrors:
    """:class:`ClaimedErrors` over the same outputs as :func:`error_report`; ``unmeasured``
    (N, 6) is True where an output flagged the axis (:attr:`lru_core.types.Pose.unmeasured`)."""
    scored, err = _scored_abs_errors(est_t, est_position, est_rpy, truth, warmup_s)
    err[:, 3:] = np.rad2deg(err[:, 3:])
    flags = np.asarray(unmeasured, dtype=bool)[scored]
    flagged, p95, worst = {}, {}, {}
    for i, a in enumerate(AXES):
        claimed = err[~flags[:, i], i]
        flagged[a] = float(np.mean(flags[:, i])) if flags.shape[0] else float("nan")
        p95[a] = float(np.percentile(claimed, 95)) if claimed.size else float("nan")
        worst[a] = float(claimed.max()) if claimed.size else float("nan")
    return ClaimedErrors(flagged=flagged, p95=p95, max=worst)


def _scored_outputs(
    est_t: NDArray[np.float64], truth: TruthTrack, warmup_s: float
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """The outputs inside the truth track (mask over ``est_t``) and, among those, the ones
    after the convergence window (mask over the inside ones)."""
    inside = (est_t >= truth.t[0]) & (est_t <= truth.t[-1])
    t = est_t[inside]
    return inside, t >= (t[0] if t.size else 0.0) + warmup_s


def _scored_abs_errors(
    est_t: NDArray[np.float64],
    est_position: NDArray[np.float64],
    est_rpy: NDArray[np.float64],
    truth: TruthTrack,
    warmup_s: float,
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """The scored outputs (mask over ``est_t``: inside the truth track, after the window)
    and their |error| (K, 6), m and rad."""
    inside, keep = _scored_outputs(est_t, truth, warmup_s)
    pos_err, rpy_err = pose_errors(est_t[inside], est_position[inside], est_rpy[inside], truth)
    scored = inside.copy()
    scored[inside] = keep
    return scored, np.abs(np.concatenate([pos_err, rpy_err], axis=1))[keep]


def normalised_coverage(
    est_t: NDArray[np.float64],
    est_position: NDArray[np.float64],
    est_rpy: NDArray[np.float64],
    est_sigma: NDArray[np.float64],
    truth: TruthTrack,
    warmup_s: float = 3.0,
) -> Coverage:
    """Coverage of |estimate − truth| / σ over the same outputs as :func:`error_report`;
    ``est_sigma`` (N, 6) is the square root of the output covariance's diagonal (m, rad).
    A σ of 0 with a non-zero error counts as outside every bound; an infinite σ inside."""
    scored, err = _scored_abs_errors(est_t, est_position, est_rpy, truth, warmup_s)
    sigma = np.asarray(est_sigma, dtype=float)[scored]
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(err == 0.0, 0.0, err / sigma)
    z = np.where(np.isnan(z), np.inf, z)
    within = {
        bound: {a: float(np.mean(z[:, i] <= bound)) if z.shape[0] else float("nan")
                for i, a in enumerate(AXES)}
        for bound in NORMALISED_BOUNDS
    }
    return Coverage(within=within, n_samples=int(scored.sum()))
