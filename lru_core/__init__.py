"""LRU core: the LiDAR Reference Unit's algorithms, simulator, sensor drivers and recordings.

No web code lives here (the FastAPI backend wraps this package, never the other way round).
Start with :mod:`lru_core.frames` (frames, units and time) and :mod:`lru_core.pipeline`
(``LruPipeline.step``). The stable public surface is re-exported below; the re-exports are
resolved on first use so that ``lru --help`` does not load numba and scipy.
"""

from __future__ import annotations

import importlib
import os
from typing import Any

# Our matrices are tiny (a 39-state filter, 3×3 fits): BLAS worker threads only add wake-up
# latency, and with two replay processes on two cores they oversubscribe the CPU (p99 laser
# update 5 ms instead of 1.3 ms). Set before numpy loads its BLAS; an explicit setting wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

_EXPORTS = {
    "LruConfig": "config",
    "load_config": "config",
    "LruPipeline": "pipeline",
    "PipelineOutput": "pipeline",
    "RecordingReader": "recording",
    "RecordingWriter": "recording",
    "ImuSample": "types",
    "LaserScan": "types",
    "Mount": "types",
    "Pose": "types",
    "PoseMeasurement": "types",
    "PoseStatus": "types",
    "Rig": "types",
    "default_rig": "types",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'lru_core' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{module}", __name__), name)
