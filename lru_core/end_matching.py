"""The map's member ends (:mod:`lru_core.landmarks.ends`) and how a scan's ends meet them.

A map end is kept where the reference scan saw it, with that detection's variance. Each
later scan's end of the same member (same outward direction, within
``association.member_end_gate_m`` along it at the predicted pose) becomes one more point of
the fit: the detected end against a short "cap" line through the map end, across the member,
whose residual is the end's displacement along the member. Its variance (the map end's and
the detection's, both mostly the beam spacing there) enters the fit as that cap's shape
uncertainty, so a heave held by one leg's top says so in its σ.

A line seen reaching past a map end shows that end was none (a leg whose top was hidden by
something that then moved out of the way): the end is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .config.association import AssociationConfig
from .landmarks.geometry import NX, NY, OFFSET, ROW_SIZE, S_MAX, S_MIN, TX, TY
from .landmarks.types import LandmarkSet

_SAME_DIRECTION_COS = float(np.cos(np.deg2rad(20.0)))
"""A detected end and a map end belong to one member when their outward directions agree
this well (a member leans by far less between scans)."""
_CAP_HALF_LENGTH_M = 0.5
"""A cap reaches this far either side of its member, so that sway moving the member's
chord across the plane keeps the end on it."""


@dataclass
class MapEnd:
    """One member end of the map, in L's plane axes."""

    point: NDArray[np.float64]
    """(2,) m."""
    outward: NDArray[np.float64]
    """(2,) unit direction out of the member, past the end."""
    variance: float
    """Variance of ``point`` along ``outward``, m²."""


@dataclass(frozen=True)
class EndRows:
    """A scan's matched ends as extra points and landmarks of the fit."""

    points: NDArray[np.float64]
    """(E, 2) the detected ends, frame of the scan's points."""
    geometry: NDArray[np.float64]
    """(E, 7) the caps through the map ends (line rows, :mod:`.landmarks.geometry`)."""
    variances: NDArray[np.float64]
    """(E,) each cap's offset variance: the map end's plus the detection's, m²."""
    beams: NDArray[np.int64]
    """(E,) the raw beam of each detected end's last inlier."""

    @property
    def count(self) -> int:
        return int(self.points.shape[0])


NO_END_ROWS = EndRows(np.zeros((0, 2)), np.zeros((0, ROW_SIZE)), np.zeros(0),
                      np.zeros(0, dtype=np.int64))


class MapEnds:
    """The member ends of one scanner's map."""

    def __init__(self, cfg: AssociationConfig) -> None:
        self.gate_m = cfg.member_end_gate_m
        self.ends: list[MapEnd] = []

    def initialise(
        self, detections: LandmarkSet, translation: NDArray[np.float64], angle: float = 0.0
    ) -> None:
        """The reference scan's ends at pose (``translation`` (2,), ``angle``) in L."""
        t = np.asarray(translation, dtype=np.float64).reshape(2)
        c, s = np.cos(angle), np.sin(angle)
        rot = np.array([[c, -s], [s, c]])
        self.ends = [MapEnd(rot @ e.point + t, rot @ e.outward, e.variance)
                     for e in detections.ends]

    def shift(self, delta: NDArray[np.float64]) -> None:
        """Move every end by ``delta`` (2,) m."""
        d = np.asarray(delta, dtype=np.float64).reshape(2)
        for end in self.ends:
            end.point = end.point + d

    def match(
        self, detections: LandmarkSet, points: NDArray[np.float64],
        translation: NDArray[np.float64], translation_sigma: NDArray[np.float64] | None = None,
    ) -> EndRows:
        """This scan's ends (``detections.ends``) against the map's at the predicted
        ``translation`` (2,); first drops the map ends a line of this scan reaches past
        (``points``: the scan's points, which the lines' inliers index). The gate along a
        member is ``member_end_gate_m`` or 3 σ of the prediction (``translation_sigma``
        (2,), m) along it, whichever is wider: a leg's top that a rolling plane misses for
        a few seconds is found again after the heave has drifted; the filter's own gate
        then judges the measurement."""
        if not self.ends:
            return NO_END_ROWS
        t = np.asarray(translation, dtype=np.float64).reshape(2)
        sigma = np.zeros(2) if translation_sigma is None else np.asarray(translation_sigma)
        self._drop_overreached(detections, points, t)
        rows, pts, variances, beams = [], [], [], []
        for det in detections.ends:
            q = det.point + t
            best, best_gap = None, max(self.gate_m, 3.0 * float(np.abs(det.outward) @ sigma))
            for end in self.ends:
                if float(end.outward @ det.outward) < _SAME_DIRECTION_COS:
                    continue
                along = abs(float((q - end.point) @ end.outward))
                across = abs(_cross(q - end.point, end.outward))
                if along < best_gap and across <= _CAP_HALF_LENGTH_M:
                    best, best_gap = end, along
            if best is None:
                continue
            rows.append(_cap(best))
            pts.append(det.point)
            variances.append(best.variance + det.variance)
            beams.append(det.beam)
        if not rows:
            return NO_END_ROWS
        return EndRows(np.array(pts), np.array(rows), np.array(variances),
                       np.array(beams, dtype=np.int64))

    def _drop_overreached(
        self, detections: LandmarkSet, points: NDArray[np.float64], t: NDArray[np.float64]
    ) -> None:
        kept = []
        for end in self.ends:
            reached = False
            for line in detections.lines:
                if abs(float(line.direction @ end.outward)) < _SAME_DIRECTION_COS:
                    continue
                q = points[line.inliers] + t
                rel = q - end.point
                across = np.abs(rel @ np.array([end.outward[1], -end.outward[0]]))
                past = rel @ end.outward
                if np.any((past > self.gate_m) & (across <= _CAP_HALF_LENGTH_M)) and np.any(
                    (past < 0.0) & (across <= _CAP_HALF_LENGTH_M)
                ):
                    reached = True
                    break
            if not reached:
                kept.append(end)
        self.ends = kept


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _cap(end: MapEnd) -> NDArray[np.float64]:
    """The line row across the member through ``end``: its normal is the member's direction,
    so a point's residual on it is how far past the end (or short of it) it lies."""
    n = end.outward.copy()
    d = float(n @ end.point)
    if d < 0.0:
        n, d = -n, -d
    tangent = np.array([n[1], -n[0]])
    s = float(tangent @ end.point)
    row = np.zeros(ROW_SIZE)
    row[NX], row[NY], row[OFFSET] = n[0], n[1], d
    row[TX], row[TY] = tangent[0], tangent[1]
    row[S_MIN], row[S_MAX] = s - _CAP_HALF_LENGTH_M, s + _CAP_HALF_LENGTH_M
    return row
