"""The paced replay: a recording fed to the live path in real time, with its content
unchanged (the live runner's poses equal ``lru replay``'s), pause, seek, speed and loop."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from lru_core.config import config_from_dict
from lru_core.live.hub import SampleHub
from lru_core.live.replay import PacedReplay
from lru_core.live.session import LiveSession
from lru_core.recording import RecordingReader
from lru_core.runner.replay import replay
from lru_core.sim import simulate, write_recording
from lru_core.sources import RecordingSource
from lru_core.types import ImuSample, LaserScan

DURATION_S = 6.0


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "sim.sqlite"
    write_recording(simulate("default", DURATION_S, seed=1), path)
    return path


def _key(sample) -> tuple:
    if isinstance(sample, LaserScan):
        return ("scan", sample.scanner, sample.ranges.tobytes())
    return ("imu", sample.imu, sample.accel.tobytes(), sample.gyro.tobytes())


def test_live_path_on_a_paced_replay_gives_the_offline_replay_poses(recording) -> None:
    cfg = config_from_dict({"drivers": {"live": {"status_period_s": 0.0}}})
    offline = replay(RecordingSource(recording), cfg.pipeline).poses
    sent = []
    session = LiveSession(cfg, replay=recording, replay_speed=3.0,
                          on_output=lambda arrival, pose: sent.append((arrival, pose)))
    with session:
        started = time.monotonic()

        def stop_at_the_end() -> None:
            rp = session.replay
            while not (rp.ended and session.runner.samples_stepped == rp.sent):
                time.sleep(0.05)
            time.sleep(0.05)  # the last pose out of the output stage
            session.stop()

        threading.Thread(target=stop_at_the_end, daemon=True).start()
        report = session.run(30.0)
        wall = time.monotonic() - started
    assert wall >= 0.9 * DURATION_S / 3.0  # paced, not as fast as possible
    assert report.step_errors == 0 and report.hub_discarded == 0
    cadence = [p for a, p in sent if isinstance(a.sample, ImuSample)]
    assert len(cadence) == len(offline) > 400
    assert [p.t for p in cadence] == [p.t for p in offline]
    assert np.array_equal([p.position for p in cadence], [p.position for p in offline])
    assert np.array_equal([p.rpy for p in cadence], [p.rpy for p in offline])
    with RecordingReader(recording) as reader:
        assert sum(report.scans.values()) == reader.counts()["laser_scans"]
    assert {s.name for s in report.sensors} == {"horizontal", "vertical", "imu"}


def test_pause_seek_and_loop_keep_content_and_increasing_times(recording) -> None:
    with RecordingReader(recording) as reader:
        original = list(reader.iter_samples())
    t_first = original[0].t
    hub = SampleHub(100_000)
    jumps: list[tuple[str, int]] = []
    rp = PacedReplay(recording, hub, speed=5.0, loop=True,
                     on_discontinuity=lambda reason: jumps.append((reason, hub.put_count)))
    received = []
    done = threading.Event()

    def consume() -> None:
        while not done.is_set():
            item = hub.get(0.02)
            if item is not None:
                received.append((time.monotonic(), item.sample))

    consumer = threading.Thread(target=consume, daemon=True)
    consumer.start()
    rp.start()
    time.sleep(0.4)
    rp.pause()
    time.sleep(0.1)
    paused_at = len(received)
    time.sleep(0.4)
    assert len(received) == paused_at  # nothing leaves while paused
    assert rp.state()["paused"] and 0.0 < rp.state()["t"] < DURATION_S
    rp.seek(4.0)
    assert len(received) == paused_at  # a seek while paused sends nothing yet
    rp.play()
    deadline = time.monotonic() + 10.0
    while rp.loops < 1 and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.3)
    rp.stop()
    done.set()
    consumer.join(2.0)
    samples = [s for _, s in received]
    times = np.array([s.t for s in samples])
    assert np.all(np.diff(times) >= -1e-9) or _tied(samples)
    assert [j[0] for j in jumps] == ["seek", "loop"]
    # Before the seek: the recording from its start, in its order.
    n_before = jumps[0][1]
    assert [_key(s) for s in samples[:n_before]] == [_key(s) for s in original[:n_before]]
    # After the seek: the recording from 4 s on, shifted to continue the time line.
    from_4 = [s for s in original if s.t >= t_first + 4.0]
    n_after = jumps[1][1] - n_before
    assert [_key(s) for s in samples[n_before:n_before + n_after]] == [_key(s) for s in from_4]
    offset = samples[n_before].t - from_4[0].t
    assert samples[n_before].t == pytest.approx(samples[n_before - 1].t + 0.01, abs=1e-6)
    assert samples[n_before + 5].t == pytest.approx(from_4[5].t + offset, abs=1e-9)
    # After the loop: from the start again.
    looped = samples[jumps[1][1]:]
    assert looped and [_key(s) for s in looped] == [_key(s) for s in original[:len(looped)]]
    with pytest.raises(ValueError):
        rp.set_speed(0.0)


def _tied(samples) -> bool:
    """Time order allowing the recording's own scan/IMU ties."""
    return all(b.t >= a.t - 1e-9 for a, b in zip(samples, samples[1:]))
