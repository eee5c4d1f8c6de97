"""The ends of vertical members in the vertical scanner's plane (issue 11: heave from "the
ends of vertical members").

A leg, a wall or a box face cut by the x–z plane is a near-vertical line. Where it is seen
in full, its x says little (the plane cuts a round leg at a chord that moves with sway and
heading, so the fit ignores those lines, ``icp.xz_vertical_lines``), but where it truly ends
its top is a height, and on a jacket whose slabs hide behind a leg it is the only one there
is (its foot is not: below it is sea, see :func:`_terminal`).

The scan's points are cut into runs, beam by beam, where neighbours jump apart; the
``run_points`` points at either end of a run are a terminal piece. Where that piece is
straight, near-vertical and rising toward the run's end, the run's extreme point is a true
end when the beams just past it see no continuation: no echo
although the member would lie well within range, or an echo *behind* where the member's
extension would be. An echo on the extension (a gap, the next piece, or what the box cut
away) continues it, and one in front hides it: neither is an end. Runs, not RANSAC lines: a
rolled plane cuts a round leg in a gentle curve, which RANSAC leaves in pieces, and the line
budget is spent before the top piece is found. The true end lies between the last beam on
the member and the first past it, so it is estimated half a beam spacing beyond the last
point, with that spacing's uniform variance Δ²/12 on top of the point's own noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..config.landmarks import MemberEndConfig
from .fit import _line_tls


@dataclass(frozen=True)
class MemberEnd:
    """Where a near-vertical member truly ends in one scan (frame of the scan's points)."""

    point: NDArray[np.float64]
    """(2,) the end's estimated position, m."""
    outward: NDArray[np.float64]
    """(2,) unit direction of the member pointing past its end."""
    variance: float
    """Variance of the end's position along ``outward``, m²."""
    beam: int
    """Raw beam index of the member's last point before the end."""


_CONTINUES, _HIDDEN, _OPEN = range(3)


def member_ends(
    points: NDArray[np.float64],
    beam_index: NDArray[np.int64],
    viewpoint: NDArray[np.float64],
    cfg: MemberEndConfig,
    *,
    n_beams: int,
    max_range_m: float,
    dropped_points: NDArray[np.float64] | None = None,
) -> tuple[MemberEnd, ...]:
    """The true upper ends of near-vertical members (within ``cfg.max_tilt_deg`` of the
    plane's second axis, pointing up) in one scan.

    Args:
        points: (N, 2) the scan's points, beam order.
        beam_index: (N,) each point's raw beam index (ascending).
        viewpoint: (2,) the scanner's origin in the points' frame, m.
        cfg: What counts as a member and how many beams past an end must be open.
        n_beams: Beams in the raw scan (a run ending at the field of view has no end).
        max_range_m: The range limit: a beam past an end without an echo counts as open
            only where the member, had it gone on, would have been well within it.
        dropped_points: (n_beams, 2) by beam, the echoes the boxes dropped (NaN where
            none); a member the box cuts goes on there, and is not ended by the box.
    """
    pts = np.asarray(points, dtype=np.float64)
    beams = np.asarray(beam_index, dtype=np.int64)
    k = cfg.run_points
    if pts.shape[0] < k:
        return ()
    vp = np.asarray(viewpoint, dtype=np.float64).reshape(2)
    cos_tilt = float(np.cos(np.deg2rad(cfg.max_tilt_deg)))
    gaps = np.diff(beams) > 2  # one beam without an echo inside a member does not end it
    jumps = np.hypot(*np.diff(pts, axis=0).T) > cfg.max_step_m
    cuts = np.flatnonzero(gaps | jumps) + 1
    ends = []
    for first, stop in zip(np.r_[0, cuts], np.r_[cuts, pts.shape[0]]):
        if stop - first < k:
            continue
        for piece, step in ((np.arange(first + k - 1, first - 1, -1), -1),
                            (np.arange(stop - k, stop), 1)):
            chord = pts[piece[-1]] - pts[piece[0]]
            if chord[1] < 0.8 * cos_tilt * float(np.hypot(*chord)):
                continue  # cheaply: not rising toward its end, so no upper end
            end = _terminal(pts, piece, cos_tilt, cfg.straightness_m)
            if end is None:
                continue
            outward, rms = end
            last = int(piece[-1])
            b0 = int(beams[last])
            opened = all(
                _past_end(b0 + step * j, pts[last], outward, pts, beams, vp, max_range_m,
                          dropped_points, n_beams, cfg.continuation_m) == _OPEN
                for j in range(1, cfg.open_beams + 1)
            )
            if not opened:
                continue
            along = pts[piece] @ outward
            spacing = float(along[-1] - along[0]) / abs(b0 - int(beams[piece[0]]))
            centre = pts[piece].mean(axis=0)
            on_line = centre + float((pts[last] - centre) @ outward) * outward
            ends.append(MemberEnd(
                point=on_line + 0.5 * spacing * outward,
                outward=outward,
                variance=spacing * spacing / 12.0 + rms * rms,
                beam=b0,
            ))
    return tuple(ends)


def _terminal(
    points: NDArray[np.float64], piece: NDArray[np.int64], cos_tilt: float,
    straightness_m: float,
) -> tuple[NDArray[np.float64], float] | None:
    """A run's terminal piece (``points[piece]``, end last) → (its direction pointing past
    the end, the RMS of its points about that line), or None unless it is straight,
    near-vertical and points up, over the whole piece and over its last half.

    Up only: below a member's lowest point there is sea, which returns nothing, and the
    waterline moves with the waves, not with the vessel. Its last half too: where a rolled
    plane leaves a round leg sideways, the cut turns away within the last few beams, a
    false end that a straight piece's direction alone would pass."""
    direction, rms = _direction(points, piece)
    if rms > straightness_m or direction[1] < cos_tilt:
        return None
    if _direction(points, piece[piece.shape[0] // 2:])[0][1] < cos_tilt:
        return None
    return direction, rms


def _direction(
    points: NDArray[np.float64], piece: NDArray[np.int64]
) -> tuple[NDArray[np.float64], float]:
    """The total-least-squares direction of ``points[piece]`` (oriented first point → last)
    and the RMS of its points about that line."""
    nx, ny, _, _, _, _, rms, _, _ = _line_tls(points, piece, 0.0)
    direction = np.array([ny, -nx])
    if float((points[piece[-1]] - points[piece[0]]) @ direction) < 0.0:
        direction = -direction
    return direction, float(rms)


def _past_end(
    beam: int,
    end: NDArray[np.float64],
    outward: NDArray[np.float64],
    points: NDArray[np.float64],
    beam_index: NDArray[np.int64],
    viewpoint: NDArray[np.float64],
    max_range_m: float,
    dropped: NDArray[np.float64] | None,
    n_beams: int,
    continuation_m: float,
) -> int:
    """What beam ``beam`` past a member's end (``end``, going on along ``outward``) saw: the
    member going on, something hiding it, or open space behind it."""
    if beam < 0 or beam >= n_beams:
        return _HIDDEN  # the field of view ends there: nothing is known past it
    echo = _echo(beam, points, beam_index, dropped)
    if echo is None:
        # No echo: open, if the member's extension would have been in range.
        reach = float(np.hypot(*(end - viewpoint)))
        return _OPEN if reach < max_range_m - 1.0 else _HIDDEN
    normal = np.array([outward[1], -outward[0]])
    if abs(float((echo - end) @ normal)) <= continuation_m:
        return _CONTINUES
    rn = float((echo - viewpoint) @ normal)
    if abs(rn) < 1e-9:
        return _HIDDEN
    # Where the ray meets the member's extension, as a fraction of the echo's range: beyond
    # the echo (> 1) the echo is in front of the member and hides it.
    meets = float((end - viewpoint) @ normal) / rn
    return _HIDDEN if meets > 1.0 else _OPEN


def _echo(
    beam: int,
    points: NDArray[np.float64],
    beam_index: NDArray[np.int64],
    dropped: NDArray[np.float64] | None,
) -> NDArray[np.float64] | None:
    """Beam ``beam``'s echo: its kept point, the one the boxes dropped, or None."""
    i = int(np.searchsorted(beam_index, beam))
    if i < beam_index.shape[0] and int(beam_index[i]) == beam:
        return points[i]
    if dropped is not None and beam < dropped.shape[0] and np.isfinite(dropped[beam, 0]):
        return dropped[beam]
    return None
