"""Benchmark ``lru export-mcap``: a recording of both LMS511 and the IMU, as a live run leaves it.

Usage: ``python scripts/bench_export_mcap.py [--scenario default] [--duration 60] [--repeat 5]``.

The recording is simulated (two LMS511 at 1/6° / 25 Hz, the BNO055 at 100 Hz, the truth) and
gets a ``poses`` table at the IMU rate, as ``lru run --record`` writes one (the truth's poses
with a covariance), so every topic but /landmarks is exported. Prints the median wall time
and real-time factor (recorded seconds per wall second) over ``--repeat`` exports after one
warm-up, for the whole recording and for the sensors alone (scans + IMU), and beside each the
ratio to a peer in the same process: reading the same rows through ``RecordingReader``.
The export's CPU time (all its threads) is printed too: on a shared machine it tells what the
export costs when wall time includes waiting for other jobs.
"""

from __future__ import annotations

import argparse
import sqlite3
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from lru_core.export import export_mcap
from lru_core.recording import RecordingReader, replace_poses
from lru_core.sim import load_scenario, simulate, write_recording
from lru_core.types import Pose, PoseStatus

TARGET_X = 50.0


def _recording(folder: Path, scenario: str, duration_s: float, seed: int) -> Path:
    run = simulate(load_scenario(scenario), duration_s=duration_s, seed=seed)
    path = write_recording(run, folder / "bench.sqlite")
    imu_t = np.array([s.t for s in run.imu])
    position, rpy = run.truth.interpolate(imu_t)
    cov = np.diag([1e-4, 1e-4, 4e-4, 1e-6, 1e-6, 4e-6])
    poses = [
        Pose(
            t=float(t),
            position=p,
            rpy=a,
            velocity=np.zeros(3),
            angular_rate=np.zeros(3),
            covariance=cov,
            status=PoseStatus.OK,
        )
        for t, p, a in zip(imu_t, position, rpy)
    ]
    replace_poses(path, poses)
    return path


def _sensors_only(path: Path) -> Path:
    copy = path.with_name("sensors.sqlite")
    src = sqlite3.connect(path)
    dst = sqlite3.connect(copy)
    src.backup(dst)
    src.close()
    dst.execute("DROP TABLE poses")
    dst.execute("DROP TABLE truth")
    dst.execute("DROP TABLE raw_telegrams")
    dst.commit()
    dst.execute("VACUUM")
    dst.close()
    return copy


def _read_all(path: Path) -> float:
    """The peer: every row the export reads, decoded, nothing written."""
    started = time.perf_counter()
    with RecordingReader(path) as reader:
        for _ in reader.iter_scans():
            pass
        for _ in reader.iter_imu():
            pass
        for _ in reader.iter_poses():
            pass
        reader.truth()
        reader.events()
    return time.perf_counter() - started


def _measure(label: str, path: Path, out: Path, repeat: int) -> float:
    export_mcap(path, out)  # warm-up: imports, page cache
    walls, cpus, peers = [], [], []
    for _ in range(repeat):
        cpu0 = time.process_time()
        summary = export_mcap(path, out)
        cpus.append(time.process_time() - cpu0)
        walls.append(summary.wall_time_s)
        peers.append(_read_all(path))
    wall = statistics.median(walls)
    cpu = statistics.median(cpus)
    peer = statistics.median(peers)
    factor = summary.data_duration_s / wall
    messages = sum(summary.messages.values())
    print(
        f"{label}: {summary.data_duration_s:.1f} s recorded, {messages} messages, "
        f"{out.stat().st_size / 1e6:.1f} MB MCAP (lz4) from {path.stat().st_size / 1e6:.1f} MB\n"
        f"  export median {wall:.3f} s over {repeat} (min {min(walls):.3f}, max {max(walls):.3f}): "
        f"{factor:.0f}x real time (target > {TARGET_X:.0f}x: "
        f"{'met' if factor > TARGET_X else 'NOT met'})\n"
        f"  CPU time of the export (all threads) median {cpu:.3f} s: "
        f"{summary.data_duration_s / cpu:.0f}x real time per CPU second\n"
        f"  peer (read the same rows, write nothing) median {peer:.3f} s: "
        f"export / read = {wall / peer:.2f}"
    )
    return factor


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="default")
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        full = _recording(folder, args.scenario, args.duration, args.seed)
        _measure("scanners + IMU + poses + truth", full, folder / "full.mcap", args.repeat)
        _measure("scanners + IMU only", _sensors_only(full), folder / "sensors.mcap", args.repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
