"""The orchestrator: one step per sensor sample, composing the stage modules.

``LruPipeline.step(sample)`` is the whole LRU between sensors and output; runners (replay,
live) feed it samples in time order and decide what to do with the result. Per sample:

* **IMU sample** → the filter predicts to its time (the first ``output.init_imu_window_s``
  of samples level the filter instead) → a :class:`~lru_core.types.Pose` at the IMU rate.
* **Laser scan** → the first scan sets the reference instant (position and yaw zero) →
  the scanner's :class:`~lru_core.scan_matching.ScanMatcher` runs preprocess, landmarks,
  association and ICP against its map, seeded with the filter's prediction → the resulting
  :class:`~lru_core.types.PoseMeasurement` updates the filter (gated there). The measurement
  and a new map describe the mean beam time of their landmark points (not the first beam,
  which would leave the start-up velocity error v·τ̄ ≈ 1–3 cm in the map); with the ESKF,
  one stamped after the last IMU sample waits for the IMU to reach it.

* **Laser-only mode** (no IMU: ``pipeline.mode``, or automatically for a rig without one):
  the horizontal scanners' scans drive a constant-velocity filter
  (:class:`~lru_core.fusion.laser_only.LaserOnlyKf`) instead, one pose per scan, x, y and
  yaw measured and z, roll, pitch flagged unmeasured (the thesis's single-LRF case);
  vertical scanners are not used (nothing levels them).

No I/O, no clocks: the same samples and config give the same poses, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .association import transform_geometry
from .config import PipelineConfig
from .config.preprocess import ScanBox
from .frames import wrap_angle
from .fusion import LaserOnlyKf, MotionFilter, UpdateReport, make_filter, warm_up_kernels
from .fusion.consistency import REASON_MAP_REBUILT, FusionEvent
from .landmarks.cuts import VerticalSurfaces
from .projection import plane_pose_axes
from .scan_matching import LandmarkView, ScanMatcher, ScanMatchResult, ScanPrior
from .types import ImuSample, LaserScan, Pose, PoseMeasurement, Rig, SensorSample


@dataclass(frozen=True)
class PipelineOutput:
    """What one step produced."""

    pose: Pose | None
    """The pose at the sample's time; None until the filter is initialised."""
    emit: bool
    """True when this pose is due at the configured output rate (IMU samples only)."""
    scan_result: ScanMatchResult | None = None
    """The matching report when the sample was a scan."""
    update: UpdateReport | None = None
    """What the filter did with the last measurement this step applied, when there was one.
    A scan's measurement is stamped at its landmarks' mean beam time; with the ESKF it is
    applied once the IMU reaches that time, so its report may come with a later IMU step."""
    updates: tuple[UpdateReport, ...] = ()
    """Every measurement this step applied, in order (``update`` is the last)."""
    latest_scans: Mapping[str, ScanMatchResult] = field(default_factory=dict)
    """Each scanner's most recent matching report (read-only), so that every output, at the
    IMU rate too, carries the target's current landmarks."""
    scan_event: FusionEvent | None = None
    """The recovery this step's scan carried out (its map discarded for a rebuild)."""

    @property
    def events(self) -> tuple[FusionEvent, ...]:
        """The recoveries carried out in this step (a re-acquisition after a gate lock-out, a
        re-localisation after a coast, a map rebuild), each with its reason code."""
        events = tuple(u.event for u in self.updates if u.event is not None)
        return events + ((self.scan_event,) if self.scan_event is not None else ())

    def landmarks(self) -> tuple[LandmarkView, ...]:
        """The target's landmarks from each scanner's latest scan; ``points_body`` is in B."""
        return tuple(lm for r in self.latest_scans.values() for lm in r.landmarks)


def _map_rebuild_event(result: ScanMatchResult, after_s: float) -> FusionEvent | None:
    if not result.map_discarded:
        return None
    return FusionEvent(
        t=result.t, kind="recovery", reason=REASON_MAP_REBUILT, source=result.scanner,
        message=(f"{result.scanner} map rebuilt: its detections matched none of its landmarks "
                 f"for {after_s:g} s"),
        data={"detections": len(result.detections.all)},
    )


def uses_laser_only(config: PipelineConfig, rig: Rig, has_imu_data: bool = True) -> bool:
    """Whether ``pipeline.mode`` means laser-only for this rig (``"auto"``: when the rig has
    no IMU, or the data holds no IMU samples)."""
    if config.mode == "auto":
        return not rig.imus or not has_imu_data
    return config.mode == "laser_only"


class LruPipeline:
    """Laser scans and IMU samples in, poses out (see the module docstring).

    ``laser_only`` overrides the mode ``pipeline.mode`` gives for ``rig``
    (:func:`uses_laser_only`), e.g. for a recording whose rig lists an IMU it never recorded.
    """

    def __init__(self, config: PipelineConfig, rig: Rig, *, laser_only: bool | None = None) -> None:
        self.config = config
        self.rig = rig
        self.laser_only = uses_laser_only(config, rig) if laser_only is None else laser_only
        self.filter: MotionFilter = (
            LaserOnlyKf(config.fusion) if self.laser_only else make_filter(config.fusion, rig)
        )
        self.imu_name = config.fusion.imu_name or (next(iter(rig.imus)) if rig.imus else None)
        self.matchers = {
            name: ScanMatcher(config, rig, name) for name in rig.scanners
        }
        self.reference_t: float | None = None
        self._init_samples: list[ImuSample] = []
        rate = config.output.rate_hz
        self._output_period = 1.0 / rate if rate > 0 else 0.0
        self._next_output_t = -math.inf
        self._last_pose: Pose | None = None
        self._latest_scans: Mapping[str, ScanMatchResult] = MappingProxyType({})
        self._first_scan_t: dict[str, float] = {}
        """Each vertical scanner's first scan, while its reference waits for a horizontal
        map (:meth:`_awaits_surfaces`)."""
        self._pending: list[tuple[float, str, object]] = []
        """Map anchors (with their prior pose) and measurements waiting for the IMU to reach
        their time, in time order."""

    def boxes(self, scanner: str) -> tuple[ScanBox, ...]:
        """The include and exclude boxes ``scanner``'s next scan is cut with."""
        return self._matcher(scanner).boxes

    def set_boxes(self, scanner: str, boxes: Sequence[ScanBox]) -> None:
        """Replace ``scanner``'s boxes (at most 16; dicts are accepted too). Validated here
        (:class:`~lru_core.config.ConfigError` naming the key, nothing changed); applied as
        one set from that scanner's next scan on, never part-way through a scan."""
        self._matcher(scanner).set_boxes(boxes)

    def _matcher(self, scanner: str) -> ScanMatcher:
        try:
            return self.matchers[scanner]
        except KeyError:
            raise KeyError(
                f"no scanner {scanner!r} in the rig (scanners: {', '.join(sorted(self.matchers))})"
            ) from None

    @property
    def mode(self) -> str:
        """``"imu+laser"`` or ``"laser-only"``."""
        return "laser-only" if self.laser_only else "imu+laser"

    def step(self, sample: SensorSample) -> PipelineOutput:
        if isinstance(sample, ImuSample):
            if self.laser_only:
                return PipelineOutput(pose=self._last_pose, emit=False)
            return self._step_imu(sample)
        if isinstance(sample, LaserScan):
            if self.laser_only:
                return self._step_scan_laser_only(sample)
            return self._step_scan(sample)
        raise TypeError(f"LruPipeline.step takes LaserScan or ImuSample, not {type(sample)}")

    def _step_imu(self, sample: ImuSample) -> PipelineOutput:
        if sample.imu != self.imu_name:
            return PipelineOutput(pose=self._last_pose, emit=False)
        if not self.filter.initialised:
            self._init_samples.append(sample)
            window = sample.t - self._init_samples[0].t
            if window < self.config.output.init_imu_window_s:
                return PipelineOutput(pose=None, emit=False)
            self.filter.initialise(sample.t, self._init_samples)
            self._init_samples = []
            updates = self._apply_pending(sample.t)
        else:
            early: tuple[UpdateReport, ...] = ()
            if (
                self.filter.applies_updates_at_their_time
                and sample.t - self.filter.t <= self.config.fusion.max_extrapolation_s
            ):
                # Due within this (normal-length) step: the filter integrates up to each on
                # the way, which spares it a history rewind after the step.
                early = self._apply_pending(sample.t)
            self.filter.predict_to(sample)
            updates = early + self._apply_pending(sample.t)
        self._last_pose = self.filter.pose(sample.t)
        return PipelineOutput(
            pose=self._last_pose,
            emit=self._output_due(sample.t),
            update=updates[-1] if updates else None,
            updates=updates,
            latest_scans=self._latest_scans,
        )

    def _apply_pending(self, now: float) -> tuple[UpdateReport, ...]:
        """Apply the queued map anchors and measurements stamped at or before ``now``, in
        order; returns the measurements' reports."""
        reports = []
        while self._pending and self._pending[0][0] <= now + 1e-9:
            t, scanner, item = self._pending.pop(0)
            if isinstance(item, PoseMeasurement):
                reports.append(self.filter.update(item))
            else:
                self.filter.anchor_map(scanner, t, item)  # type: ignore[arg-type]
        return tuple(reports)

    def _step_scan(self, scan: LaserScan) -> PipelineOutput:
        matcher = self.matchers.get(scan.scanner)
        if matcher is None or not self.filter.initialised or self._awaits_surfaces(scan, matcher):
            return PipelineOutput(pose=self._last_pose, emit=False)
        first_scan = self.reference_t is None
        if first_scan:
            self.filter.set_reference(scan.t)
            self.reference_t = scan.t
        result = matcher.process(
            scan, self._prior(scan.t, reference_from_prior=not first_scan, matcher=matcher)
        )
        if result.is_reference:
            # The new map inherits the prior's error at this scan: the filter tracks it, at
            # the instant its landmarks were seen and with the pose the map was built at.
            map_t = scan.t if result.map_t is None else result.map_t
            self._pending.append((map_t, scan.scanner, result.map_prior_pose))
        if result.measurement is not None:
            # Stamped at its landmarks' mean beam time, which may lie after the last IMU
            # sample: applied once the IMU has reached it (an extrapolated update would have
            # the next IMU sample arrive "in the past"). The thesis's loop, too, updated its
            # filter inside the 100 Hz IMU loop.
            self._pending.append((result.measurement.t, scan.scanner, result.measurement))
        pending_before = len(self._pending)
        updates = self._apply_pending(self.filter.t)
        if first_scan or len(self._pending) != pending_before:
            # Otherwise the state is the one the last IMU step's pose came from.
            self._last_pose = self.filter.pose()
        # A fresh snapshot per scan, so outputs already handed out keep what they showed.
        self._latest_scans = MappingProxyType({**self._latest_scans, scan.scanner: result})
        return PipelineOutput(
            pose=self._last_pose,
            emit=False,
            scan_result=result,
            update=updates[-1] if updates else None,
            updates=updates,
            latest_scans=self._latest_scans,
            scan_event=_map_rebuild_event(result, self.config.association.rebuild_after_s),
        )

    def _step_scan_laser_only(self, scan: LaserScan) -> PipelineOutput:
        matcher = self.matchers.get(scan.scanner)
        if matcher is None or matcher.projection != "xy":
            return PipelineOutput(pose=self._last_pose, emit=False)
        flt = self.filter
        assert isinstance(flt, LaserOnlyKf)
        if not flt.initialised:
            flt.initialise(scan.t)
        first_scan = self.reference_t is None
        if first_scan:
            flt.set_reference(scan.t)
            self.reference_t = scan.t
        flt.predict_to_time(scan.t)
        result = matcher.process(
            scan, self._prior(scan.t, reference_from_prior=not first_scan, matcher=matcher)
        )
        updates = (flt.update(result.measurement),) if result.measurement is not None else ()
        self._last_pose = flt.pose()
        self._latest_scans = MappingProxyType({**self._latest_scans, scan.scanner: result})
        return PipelineOutput(
            pose=self._last_pose,
            emit=True,
            scan_result=result,
            update=updates[-1] if updates else None,
            updates=updates,
            latest_scans=self._latest_scans,
        )

    def _prior(self, t: float, reference_from_prior: bool, matcher: ScanMatcher) -> ScanPrior:
        """The filter's pose at ``t`` as ``matcher``'s map sees it. A map built at a prior
        that was off sits off by its anchor, which the filter learns, and after a large
        correction the output blends toward the state for a while: predicting the map's
        landmarks from the output pose would lose them once either exceeds the association
        gates (a re-localisation after metres of coasting). Only the axes the scanner's plane
        measures move: levelling needs the body's own roll and pitch."""
        pose = self.filter.pose(t)
        offset = self.filter.scan_offset(matcher.scanner, t)
        offset[[a for a in range(6) if a not in plane_pose_axes(matcher.projection)]] = 0.0
        position, rpy = pose.position - offset[:3], wrap_angle(pose.rpy - offset[3:])
        surfaces = self._vertical_surfaces(t, pose) if matcher.derolls_vertical_lines else None
        return ScanPrior(
            t=t,
            position=position,
            rpy=rpy,
            velocity=pose.velocity,
            angular_rate=pose.angular_rate,
            converged=self.filter.stats.total_accepted > 0,
            reference_from_prior=reference_from_prior,
            position_sigma=np.sqrt(np.clip(np.diag(pose.covariance)[:3], 0.0, None)),
            surfaces=surfaces,
        )

    def _awaits_surfaces(self, scan: LaserScan, matcher: ScanMatcher) -> bool:
        """Whether a vertical scanner's reference waits for a horizontal map: made before one,
        its near-vertical lines could never be corrected for the roll, and would never
        measure pitch. It waits ``landmarks.vertical_cuts.wait_for_horizontal_s`` at most
        (from its first scan), so a dead horizontal scanner costs only that."""
        if not matcher.derolls_vertical_lines or matcher.has_reference:
            return False
        if not any(m.projection == "xy" for m in self.matchers.values()):
            return False
        if any(m.projection == "xy" and m.map.landmarks for m in self.matchers.values()):
            return False
        first = self._first_scan_t.setdefault(scan.scanner, scan.t)
        return scan.t - first < self.config.landmarks.vertical_cuts.wait_for_horizontal_s

    def _vertical_surfaces(self, t: float, pose: Pose) -> VerticalSurfaces | None:
        """The horizontal scanners' maps as vertical surfaces relative to B's origin at
        ``pose``, in L's axes at the pose's yaw (as a vertical scan is levelled); None before
        any horizontal map. Each map sees the body where its own offset puts it: at
        c = p − o and yaw ψ − o_ψ, so a map point m is at Rz(o_ψ)(m − c) here."""
        kinds, rows = [], []
        for other in self.matchers.values():
            if other.projection != "xy" or not other.map.landmarks:
                continue
            k, g = other.map.arrays()
            offset = self.filter.scan_offset(other.scanner, t)
            centre = pose.position[:2] - offset[:2]
            c, s = math.cos(offset[5]), math.sin(offset[5])
            tx, ty = -(c * centre[0] - s * centre[1]), -(s * centre[0] + c * centre[1])
            kinds.append(k)
            rows.append(transform_geometry(g, k, tx, ty, float(offset[5])))
        if not kinds:
            return None
        return VerticalSurfaces(np.concatenate(kinds), np.vstack(rows))

    def _output_due(self, t: float) -> bool:
        if self._output_period == 0.0:
            return True
        if t + 1e-9 >= self._next_output_t:
            # Stay on the rate's grid so that decimation does not drift with IMU jitter.
            base = t if self._next_output_t == -math.inf else self._next_output_t
            self._next_output_t = base + self._output_period
            while self._next_output_t <= t:
                self._next_output_t += self._output_period
            return True
        return False


def warm_up_pipeline(config: PipelineConfig, rig: Rig) -> None:
    """Run a throw-away pipeline on synthetic samples (a level IMU at rest, a wall 10 m ahead
    of each scanner) so that numba's compile/cache loading and first-call costs are paid
    before a runner starts its clock or its sensors."""
    warm_up_kernels()
    pipeline = LruPipeline(config, rig)
    imu = next(iter(rig.imus), None)
    step = np.deg2rad(1.0 / 6.0)
    angles = np.deg2rad(-95.0) + step * np.arange(1141)
    with np.errstate(divide="ignore"):
        wall = np.where(np.cos(angles) > 0.2, 10.0 / np.cos(angles), 0.0).astype(np.float32)
    try:
        for k in range(60):
            t = 0.01 * k
            if imu is not None:
                pipeline.step(ImuSample(t, imu, np.array([0.0, 0.0, 9.81]), np.zeros(3)))
            if k >= 30 and k % 4 == 0:
                for name in rig.scanners:
                    pipeline.step(
                        LaserScan(t - 0.03, name, float(angles[0]), float(step), 25.0, wall)
                    )
    except Exception:  # noqa: BLE001 - a warm-up must never stop a run; the real run reports
        pass
