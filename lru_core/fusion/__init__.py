"""Stage 6, fusion: IMU + laser pose measurements → the LRU pose at the IMU rate.

For the orchestrator: build a filter with :func:`make_filter` (``fusion.filter`` selects the
default ESKF or the thesis baseline) and drive it through the :class:`MotionFilter`
protocol (see :mod:`.interface`). :mod:`.kalman` holds the procedural Kalman steps and
:mod:`.state` names the state layouts; :mod:`.synthetic` is a small generator for tests.
Other packages use two helpers by their public names here: :func:`exp_so3` (rotation
vector → matrix) and :func:`warm_up_kernels` (compile the filter's kernels before a runner
needs them).
"""

from __future__ import annotations

from ..config.fusion import FusionConfig
from ..types import Mount, Rig
from ._kernels import warm_up_kernels as warm_up_kernels
from ._so3 import exp_so3 as exp_so3
from .eskf import Eskf as Eskf
from .interface import FilterStats as FilterStats
from .interface import MotionFilter as MotionFilter
from .interface import UpdateReport as UpdateReport
from .kalman import UpdateResult as UpdateResult
from .laser_only import LaserOnlyKf as LaserOnlyKf
from .wiener_kf import ThesisWienerKf as ThesisWienerKf


def make_filter(cfg: FusionConfig | None = None, rig: Rig | None = None) -> MotionFilter:
    """The filter ``cfg.filter`` names, with the IMU mount taken from ``rig``
    (``cfg.imu_name``, else the rig's first IMU; identity when there is no rig)."""
    cfg = cfg or FusionConfig()
    mount: Mount | None = None
    if rig is not None and rig.imus:
        if cfg.imu_name is not None:
            if cfg.imu_name not in rig.imus:
                raise ValueError(
                    f"fusion.imu_name {cfg.imu_name!r} is not in the rig (have {sorted(rig.imus)})"
                )
            mount = rig.imus[cfg.imu_name]
        else:
            mount = next(iter(rig.imus.values()))
    if cfg.filter == "thesis_wiener":
        return ThesisWienerKf(cfg, mount)
    return Eskf(cfg, mount)


__all__ = [
    "Eskf",
    "FilterStats",
    "LaserOnlyKf",
    "MotionFilter",
    "ThesisWienerKf",
    "UpdateReport",
    "UpdateResult",
    "exp_so3",
    "make_filter",
    "warm_up_kernels",
]
