"""The emulated system: SICK and IMU emulators fed in real time from the simulator.

Known answer: a scan's content was simulated for scenario time ``ts``; the live client must
stamp it ``wall_of(ts)`` (first-beam time on our clock) using only the telegram's device
counters and the arrival time — so the feed's pacing and the emulators' counters must agree.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from lru_core.live.emulated import EmulatedSensors, SimulatedFeed
from lru_core.live.hub import SampleHub
from lru_core.live.sensors import ImuUdpSensor, SickSensor
from lru_core.types import LaserScan


@pytest.fixture(scope="module")
def streamed():
    feed = SimulatedFeed("default", duration_s=5.0, precompute=True)
    emu = EmulatedSensors(feed)
    hub = SampleHub()
    imu = ImuUdpSensor("imu", hub, host="127.0.0.1", port=0)
    imu.start()
    emu.start(imu.address)
    sensors = [SickSensor(n, c, hub) for n, c in emu.client_configs().items()] + [imu]
    sim_scans = {(s.scanner, s.ranges.tobytes()): s.t for lst in feed._scans.values() for s in lst}
    sim_imu = [s.t for s in feed._imu]  # no faults: the k-th datagram is the k-th sample
    for s in sensors:
        s.start()
    # Collect until both scanners and the IMU have enough, with a deadline rather than a
    # fixed window: on a loaded machine the start-up takes longer.
    items = []
    counts = {"horizontal": 0, "vertical": 0, "imu": 0}
    end = time.monotonic() + 12.0
    while time.monotonic() < end and (min(counts.values()) < 50 or counts["imu"] < 250):
        a = hub.get(0.05)
        if a is not None:
            items.append(a)
            counts[a.sample.scanner if isinstance(a.sample, LaserScan) else "imu"] += 1
    health = {s.name: s.health() for s in sensors}
    for s in sensors:
        s.stop()
    emu.stop()
    return emu, items, sim_scans, sim_imu, health


def test_scans_stream_from_both_scanners_in_order_without_duplicates(streamed) -> None:
    emu, items, sim_scans, _, health = streamed
    for name in ("horizontal", "vertical"):
        keys = [sim_scans[(name, a.sample.ranges.tobytes())] for a in items
                if isinstance(a.sample, LaserScan) and a.sample.scanner == name]
        assert len(keys) >= 40  # 25 Hz; collected until 50 or the deadline
        steps = np.round(np.diff(keys) * 25.0)
        assert np.all(steps >= 1), "each simulated scan at most once, in order"
        # An emulator thread woken too late (a loaded CI machine) skips a scan rather than
        # stamping it with the wrong device time; that must stay rare.
        assert np.mean(steps == 1) >= 0.75  # most; a loaded machine skips a few
        assert health[name].bad_frames == 0 and health[name].reconnects == 0


def test_scan_first_beam_times_match_the_simulated_content(streamed) -> None:
    emu, items, sim_scans, _, _ = streamed
    err = [a.sample.t - emu.wall_of(sim_scans[(a.sample.scanner, a.sample.ranges.tobytes())])
           for a in items if isinstance(a.sample, LaserScan)]
    assert np.median(np.abs(err)) < 2e-3
    assert np.percentile(np.abs(err[10:]), 90) < 5e-3  # after the offset filter settled
    arrival_after = [a.arrival_t - a.sample.t for a in items if isinstance(a.sample, LaserScan)]
    assert min(arrival_after) > 0.0  # causality: a scan arrives after its first beam


def test_imu_samples_are_stamped_at_their_simulated_times(streamed) -> None:
    emu, items, _, sim_imu, health = streamed
    imu = [a.sample for a in items if not isinstance(a.sample, LaserScan)]
    assert len(imu) >= 200
    err = [s.t - emu.wall_of(t_sim) for s, t_sim in zip(imu, sim_imu)][20:]
    assert np.median(np.abs(err)) < 2e-3
    assert health["imu"].lost == 0 and health["imu"].bad_frames == 0
