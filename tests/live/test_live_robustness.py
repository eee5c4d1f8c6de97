"""Faults on real 127.0.0.1 sockets: unplugged scanners, garbage bytes, IMU loss and clock jumps.

Each test runs the whole live path (in-process emulators fed by the simulator, SICK clients,
IMU receiver, pipeline, runner) for a few seconds with fast reconnect back-off, injects one
kind of fault from a helper thread once the filter has converged, and checks what came out.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import numpy as np
import pytest

from lru_core.config import config_from_dict
from lru_core.drivers.imu_udp import ImuUdpFaults
from lru_core.drivers.sick_lms5xx.protocol import Dialect, build_lmdscandata
from lru_core.live.app import run_live
from lru_core.types import ImuSample, LaserScan, PoseStatus

SCANNERS = ("horizontal", "vertical")
MAX_STEP_M = 0.05
"""Largest allowed position change between consecutive outputs (the "no jump" rule), m."""


def _config(**scanner_overrides):
    fast = {"reconnect_backoff_min_s": 0.05, "reconnect_backoff_max_s": 0.2,
            "connect_timeout_s": 0.5, "contamination_poll_s": 0.0, **scanner_overrides}
    return config_from_dict({"drivers": {"sick": {"scanners": {n: fast for n in SCANNERS}}}})


@dataclass
class Trace:
    outputs: list = field(default_factory=list)
    """(wall time, pose, is_imu_cadence)."""
    marks: dict = field(default_factory=dict)
    report: object = None
    emulators: object = None
    error: BaseException | None = None

    def between(self, t0: float, t1: float):
        return [(w, p, imu) for w, p, imu in self.outputs if t0 <= w < t1]


def _wait_ok(trace: Trace, seconds: float, timeout: float = 15.0) -> bool:
    """Until the last ``seconds`` of outputs were all OK."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        now = time.monotonic()
        recent = trace.between(now - seconds, now)
        if len(recent) > 50 * seconds and all(p.status == PoseStatus.OK for _, p, _ in recent):
            return True
        time.sleep(0.05)
    return False


def _run(duration: float, actions, imu_faults: ImuUdpFaults | None = None,
         config=None) -> Trace:
    trace = Trace()

    def on_ready(runner, emulators) -> None:
        trace.emulators = emulators

        def on_output(arrival, pose) -> None:
            trace.outputs.append((time.monotonic(), pose, isinstance(arrival.sample, ImuSample)))

        runner.on_output = on_output

        def act() -> None:
            try:
                actions(trace, runner, emulators)
            except BaseException as err:  # reported by the test, never lost in a thread
                trace.error = err

        threading.Thread(target=act, daemon=True).start()

    trace.report = run_live(
        config or _config(), simulate="default", duration_s=duration, in_process=True, seed=3,
        on_ready=on_ready, status_stream=None, install_signal_handlers=False,
        imu_faults=imu_faults,
    )
    if trace.error is not None:
        raise trace.error
    return trace


def _max_step(outputs) -> tuple[float, str]:
    """The largest jump between consecutive outputs, and where it was.

    A jump is the position change that the pose's own velocity over the time between the two
    outputs does not explain: a machine that stalls for a moment (IMU samples dropped from a
    full socket buffer) spaces outputs further apart in time, which is no jump.
    """
    if len(outputs) < 2:
        return 0.0, "fewer than two outputs"
    t = np.array([p.t for _, p, _ in outputs])
    pos = np.array([p.position for _, p, _ in outputs])
    vel = np.array([p.velocity for _, p, _ in outputs])
    dt = np.diff(t)
    unexplained = np.diff(pos, axis=0) - 0.5 * (vel[1:] + vel[:-1]) * dt[:, None]
    steps = np.linalg.norm(unexplained, axis=1)
    i = int(np.argmax(steps))
    (_, before, _), (_, after, imu) = outputs[i], outputs[i + 1]
    where = (f"{steps[i]:.3f} m at t={after.t:.2f} s (dt {dt[i] * 1e3:.0f} ms, "
             f"{'IMU' if imu else 'laser'} update, {before.status.name}->{after.status.name}, "
             f"position {np.round(before.position, 3)} -> {np.round(after.position, 3)})")
    return float(steps[i]), where


def _health(trace: Trace, name: str):
    return next(h for h in trace.report.sensors if h.name == name)


# -- a scanner unplugged -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def unplugged() -> Trace:
    def actions(trace: Trace, runner, emulators) -> None:
        assert _wait_ok(trace, 0.5), "filter never converged to OK"
        # Phase 1: only the vertical scanner goes away for a second.
        trace.marks["one_down"] = time.monotonic()
        emulators.unplug("vertical", 1.0)
        time.sleep(0.7)
        trace.marks["one_down_snapshot"] = runner.snapshot()
        time.sleep(0.3)
        assert _wait_ok(trace, 0.5), "no recovery after the vertical scanner came back"
        # Phase 2: both scanners go away (the switch loses power).
        trace.marks["unplug"] = time.monotonic()
        for name in SCANNERS:
            emulators.unplug(name, 1.5)
        trace.marks["replug"] = time.monotonic() + 1.5
        time.sleep(1.5)
        _wait_ok(trace, 0.5)  # recovered (checked by the tests), or give up after a while
        time.sleep(1.0)
        runner.stop()

    trace = _run(40.0, actions)
    assert "replug" in trace.marks, "the fault was never injected"
    return trace


def test_unplugged_scanners_reconnect(unplugged: Trace) -> None:
    for name, times in (("horizontal", 1), ("vertical", 2)):
        h = _health(unplugged, name)
        assert h.reconnects >= times
        assert h.connected is False or h.samples > 0
    assert unplugged.report.step_errors == 0


def test_pose_coasts_on_the_imu_degraded_with_growing_covariance(unplugged: Trace) -> None:
    t0, t1 = unplugged.marks["unplug"], unplugged.marks["replug"]
    # The coast starts after the last laser update: on a loaded machine the pipeline can
    # still be working off scans that arrived before the unplug.
    lasers = [w for w, _, imu in unplugged.between(t0, t1) if not imu]
    start = max([t0, *lasers]) + 0.4
    coast = [(w, p, imu) for w, p, imu in unplugged.between(start, t1) if imu]
    assert len(coast) > 30, "the pose must keep coming at the IMU rate while lasers are gone"
    statuses = [p.status.name for _, p, _ in coast]
    assert set(statuses) == {"DEGRADED"}, (
        f"coasting {t1 - start:.2f} s after the last laser update: {statuses}")
    before = [p for _, p, _ in unplugged.between(t0 - 0.3, t0)][-1]
    # The translation axes the laser measured until the unplug: their σ grows on the IMU.
    # One it did not measure then (heave, while the vertical scanner was re-acquiring after
    # phase 1) keeps its "not measured" bound; it must not drop either.
    measured = [a for a in range(3) if a not in before.unmeasured]
    assert measured, before.unmeasured
    sigma = np.array([np.trace(p.covariance[measured][:, measured]) for _, p, _ in coast])
    assert sigma[-1] > 2.0 * np.trace(before.covariance[measured][:, measured])
    assert sigma[-1] > sigma[0]
    for a in set(range(3)) - set(measured):
        assert min(p.covariance[a, a] for _, p, _ in coast) >= before.covariance[a, a] * 0.999


def test_pose_recovers_to_ok_without_a_jump(unplugged: Trace) -> None:
    t_end = unplugged.outputs[-1][0]
    assert t_end - unplugged.marks["replug"] > 1.0
    last = unplugged.between(t_end - 0.3, t_end + 1)
    assert last and all(p.status == PoseStatus.OK for _, p, _ in last)
    after_ok = [o for o in unplugged.outputs if o[0] >= unplugged.marks["unplug"] - 0.5]
    step, where = _max_step(after_ok)
    assert step < MAX_STEP_M, where


def test_one_scanner_down_degrades_the_live_status(unplugged: Trace) -> None:
    # The horizontal scanner alone keeps the filter updated, so the pipeline would say OK;
    # the live status is DEGRADED while a configured sensor is down (lost redundancy).
    t0 = unplugged.marks["one_down"]
    window = unplugged.between(t0 + 0.6, t0 + 1.0)
    assert window and {p.status for _, p, _ in window} == {PoseStatus.DEGRADED}
    assert sum(1 for _, _, imu in window if not imu) >= 5, "laser updates continue"
    snapshot = unplugged.marks["one_down_snapshot"]
    # The unplugged one is down (on a loaded machine the other can look down for a moment
    # too, from a late scan; the window above shows its laser updates going on).
    assert "vertical" in snapshot.down and snapshot.status == "DEGRADED"
    # Still arriving (25 Hz when the machine keeps up; a loaded one delivers fewer).
    assert snapshot.scan_rates_hz["horizontal"] > 5.0, snapshot.scan_rates_hz


# -- garbage and truncated bytes ------------------------------------------------------------------


def _scan_telegram() -> bytes:
    scan = LaserScan(t=0.0, scanner="x", start_angle_rad=np.deg2rad(-95.0),
                     step_rad=np.deg2rad(1 / 6), scan_rate_hz=25.0,
                     ranges=np.full(1141, 12.0, dtype=np.float32))
    return build_lmdscandata(scan, telegram_counter=1, scan_counter=1, time_since_startup_us=1,
                             time_of_transmission_us=2, dialect=Dialect.BINARY,
                             serial_number=1, device_status=(0, 0))


def test_garbage_and_truncated_bytes_are_skipped_and_counted() -> None:
    rng = np.random.default_rng(42)
    junk = bytes(b for b in rng.integers(0, 256, 700).astype(np.uint8).tobytes() if b not in (2, 3))
    truncated = _scan_telegram()[:900]
    bad_imu = [b"$LRIMU,1,2,3*00", b"\x00\xff" * 30, b"$LRIMU,5,1.0,0,0,9.8,0,0,0,,,", b""]

    def actions(trace: Trace, runner, emulators) -> None:
        import socket

        assert _wait_ok(trace, 0.3), "filter never converged to OK"
        trace.marks["inject"] = time.monotonic()
        for name in SCANNERS:
            emulators.inject_garbage(name, junk + truncated)
        imu_port = next(s for s in runner.sensors if s.kind == "imu").address[1]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for d in bad_imu:
                sock.sendto(d, ("127.0.0.1", imu_port))
        time.sleep(1.5)
        runner.stop()

    # The default watchdog (10 scan periods, 0.4 s) trips when a loaded CI machine starves this
    # process of CPU for half a second, which says nothing about framing. A splitter that hung
    # on the garbage still fails below: scan updates must continue right after it.
    trace = _run(30.0, actions, config=_config(watchdog_periods=50.0))
    assert "inject" in trace.marks, "the fault was never injected"
    assert trace.report.step_errors == 0
    for name in SCANNERS:
        h = _health(trace, name)
        assert h.garbage_bytes == len(junk) + len(truncated)
        assert h.bad_frames >= 1  # the truncated telegram's checksum
        assert h.reconnects == 0
    assert _health(trace, "imu").bad_frames == len(bad_imu)
    after = [o for o in trace.outputs if o[0] > trace.marks["inject"] + 0.5 and not o[2]]
    assert len(after) > 20, "scan updates continue after the garbage"
    # The filter is OK after the garbage. Not "the very last output": on a loaded machine a
    # late scan makes its scanner look down for a moment (DEGRADED) whatever the bytes were.
    statuses = [p.status for _, p, _ in after]
    assert statuses.count(PoseStatus.OK) > 0.5 * len(statuses), set(statuses)


# -- IMU dropouts and a sender-clock jump ---------------------------------------------------------


@pytest.mark.parametrize("jump_s", [-20.0, 30.0])
def test_imu_dropouts_and_sender_clock_jump(jump_s: float) -> None:
    faults = ImuUdpFaults(drop_probability=0.05, clock_jump_at_s=2.0, clock_jump_s=jump_s)

    def actions(trace: Trace, runner, emulators) -> None:
        pass

    trace = _run(4.0, actions, imu_faults=faults)
    imu = _health(trace, "imu")
    sent = trace.emulators._imu_emulator.counts
    assert sent.dropped > 5
    assert imu.lost == sent.dropped  # every lost datagram is counted as such
    assert imu.clock_jumps == 1
    assert trace.report.step_errors == 0
    poses = [p for _, p, imu_cadence in trace.outputs if imu_cadence]
    t = np.array([p.t for p in poses])
    assert np.all(np.diff(t) > 0)
    assert np.max(np.diff(t)) < 0.1, "the pose continues across the jump without a time gap"
    ok = [o for o in trace.outputs if o[1].status == PoseStatus.OK]
    step, where = _max_step(trace.outputs[trace.outputs.index(ok[0]):])
    assert step < MAX_STEP_M, where
    assert trace.outputs[-1][1].status == PoseStatus.OK
