"""KISS-ICP (Vizzo et al. 2023, the ``kiss-icp`` package) as a speed peer for ``lru bench``.

It runs KISS-ICP's own odometry loop (``KissICP.register_frame``: voxelise, adaptive
threshold, point-to-point ICP against its voxel map, map update) over one scanner's scans,
timing each frame, so that our figures can be given as ratios measured on the same machine
in the same process. Settings: the package defaults except those a 2-D LMS511 needs — range
limits 0.7–40 m (the voxel size follows as 0.4 m, KISS-ICP's max_range / 100), no deskew
(the peer gets no per-beam times, so it does no motion compensation our step does not
charge it for), and one thread (our step is single-threaded; on two shared cores more
threads would only measure contention).

``kiss-icp`` is optional (``pip install 'lru[bench]'``); :func:`kiss_icp_available` says
whether it is installed.
"""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Iterable
from typing import Any
from dataclasses import dataclass, field

import numpy as np

from ..types import LaserScan

MIN_RANGE_M = 0.7
MAX_RANGE_M = 40.0


@dataclass
class PeerRun:
    """Timings of the peer over one scanner's scans."""

    name: str
    version: str
    scanner: str
    frame_ms: list[float] = field(default_factory=list)
    """Wall time of each ``register_frame`` call, ms, in scan order."""
    loop_s: float = 0.0
    """Wall time of the loop over the scans, s: every frame, including turning ranges into
    points."""
    final_pose: np.ndarray = field(default_factory=lambda: np.eye(4))


def kiss_icp_available() -> bool:
    return importlib.util.find_spec("kiss_icp") is not None


class KissIcpPeer:
    """KISS-ICP's odometry, fed one scan at a time; each call is timed into a
    :class:`PeerRun` (so that ``lru bench`` can interleave it with our pipeline steps)."""

    def __init__(self, scanner: str = "horizontal") -> None:
        from importlib.metadata import version

        from kiss_icp.config import KISSConfig
        from kiss_icp.kiss_icp import KissICP

        config = KISSConfig()
        config.data.min_range = MIN_RANGE_M
        config.data.max_range = MAX_RANGE_M
        config.data.deskew = False
        config.mapping.voxel_size = MAX_RANGE_M / 100.0
        config.registration.max_num_threads = 1
        self._odometry = KissICP(config=config)
        self._no_times = np.zeros(0)
        self.scanner = scanner
        self.run = PeerRun(name="KISS-ICP", version=version("kiss-icp"), scanner=scanner)

    def register(self, scan: LaserScan) -> None:
        """One frame: its registration time goes to ``frame_ms``; with turning the ranges
        into points, to ``loop_s``."""
        t0 = time.perf_counter()
        points = scan.points_xyz()[scan.ranges > 0].astype(np.float64)
        t1 = time.perf_counter()
        self._odometry.register_frame(points, self._no_times)
        t2 = time.perf_counter()
        self.run.frame_ms.append(1e3 * (t2 - t1))
        self.run.loop_s += t2 - t0
        self.run.final_pose = np.asarray(self._odometry.last_pose)


def run_kiss_icp(samples: Iterable[Any], scanner: str = "horizontal") -> PeerRun:
    """KISS-ICP's odometry over the scans of ``scanner`` (other samples are skipped)."""
    peer = KissIcpPeer(scanner)
    for sample in samples:
        if isinstance(sample, LaserScan) and sample.scanner == scanner:
            peer.register(sample)
    return peer.run
