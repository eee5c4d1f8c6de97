"""``lru run --simulate … --duration 3 --record X``: a valid recording and telegrams on UDP.

Runs the real command (``main()``, emulators in their child process) against UDP sockets
bound here, and checks the recording against the telegrams that left.
"""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest

from lru_core.cli import main
from lru_core.drivers.sick_lms5xx.protocol import FrameSplitter, parse_lmdscandata
from lru_core.recording import RecordingReader
from lru_core.telegrams import TSS1_LENGTH, decode_json_state, nmea_checksum, parse_tss1
from tests.helpers.udp import UdpSink


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("live") / "run.sqlite"
    sinks = {kind: UdpSink() for kind in ("tss1", "psxn", "json")}
    argv = ["run", "--simulate", "default", "--duration", "3", "--record", str(path), "--quiet"]
    for kind, sink in sinks.items():
        argv += ["--target", f"{kind}@127.0.0.1:{sink.port}"]
    code = main(argv)
    received = {kind: sink.close() for kind, sink in sinks.items()}
    return code, path, received


def test_run_exits_cleanly_and_records_scans_imu_raw_and_poses(live_run) -> None:
    code, path, _ = live_run
    assert code == 0
    with RecordingReader(path) as reader:
        counts = reader.counts()
        assert reader.meta["source"] == "live-simulated"
        assert set(reader.rig.scanners) == {"horizontal", "vertical"}
        scans = Counter(s.scanner for s in reader.iter_scans())
        assert scans["horizontal"] >= 25 and scans["vertical"] >= 25  # 25 Hz, ≥ 1 s streaming
        assert counts["imu_samples"] >= 150
        assert counts["poses"] >= 100
        raw = list(reader.iter_raw())
        raw_by_source = Counter(src for _, src, _ in raw)
        # Every IMU sample came from one recorded $LRIMU datagram (no faults injected).
        assert raw_by_source["imu"] == counts["imu_samples"]
        assert all(d.startswith(b"$LRIMU,") for _, src, d in raw if src == "imu")
        # The raw SICK bytes are complete CoLa-B telegrams; the scans among them decode to
        # the recorded ranges.
        for name in ("horizontal", "vertical"):
            frames = FrameSplitter().feed(b"".join(d for _, s, d in raw if s == name))
            decoded = [parse_lmdscandata(f) for f in frames if b"LMDscandata" in f.raw[:32]
                       and b"sSN" in f.raw[:16]]
            assert len(decoded) >= scans[name]
            assert all(tel.channels16 for tel in decoded)
        first = next(iter(reader.iter_scans()))
        assert first.ranges.size == 1141  # −95…+95° at 1/6°


def test_telegrams_of_every_kind_arrive_and_match_the_recorded_poses(live_run) -> None:
    _, path, received = live_run
    tss1 = received["tss1"]
    assert len(tss1) >= 100
    assert all(len(d) == TSS1_LENGTH and d.endswith(b"\r\n") for d in tss1)
    assert {parse_tss1(d)["status"] for d in tss1} <= set("FfUu")
    psxn = received["psxn"]
    assert len(psxn) == len(tss1)
    for d in psxn:
        body, checksum = d.decode("ascii").strip()[1:].split("*")
        assert body.startswith("PSXN,23,") and checksum == nmea_checksum(body)
    states = [decode_json_state(d) for d in received["json"]]
    assert len(states) == len(tss1)
    seqs = [seq for seq, _ in states]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # none lost on loopback
    with RecordingReader(path) as reader:
        poses = reader.poses()
    assert poses is not None
    # Every sent pose is in the recording with the same values. A pose sent right after a
    # scan update has the time of the IMU-cadence pose before it, so match on time + values.
    recorded: dict[float, list[np.ndarray]] = {}
    for t, p, r in zip(poses.t, poses.position, poses.rpy):
        recorded.setdefault(round(t, 6), []).append(np.concatenate([p, r]))
    matched = sum(
        any(np.allclose(v, np.concatenate([pose.position, pose.rpy]), atol=1e-6)
            for v in recorded.get(round(pose.t, 6), []))
        for _, pose in states
    )
    assert matched >= 0.99 * len(states)
    statuses = Counter(json.loads(d)["status"] for d in received["json"])
    assert statuses["OK"] > 0  # the filter converged on the emulated scanners
