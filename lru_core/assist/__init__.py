"""Landing and park assist (issue 10; thesis 1.4.3–1.4.5, 2.1, 7.1).

From the LRU's pose and a landing point on the target, the assist computes the gangway joints
that put the tip there, their margins, each joint's expected extreme over ``warn_s``, a
green/amber/red state per joint and the verdict, where the captain should hold the vessel,
and the sea state. Stage modules (no I/O):

* :mod:`.gangway` — the joint layout, inverse/forward kinematics, rates, joint covariance;
* :mod:`.prediction` — the pose history and the extreme predictors;
* :mod:`.states` — the state rules, the fall-back hold, the verdict;
* :mod:`.park` — park assist;
* :mod:`.sea_state` — Hs, Tp, max roll and pitch;
* :mod:`.landing_point` — snapping a point to the nearest landmark;
* :mod:`.assistant` — the orchestrator the console runs per output.
"""

from .assistant import (
    GANGWAY_MODES,
    ActualGangway,
    GangwayReport,
    LandingAssist,
    LandingSolution,
)
from .gangway import (
    JOINTS,
    GangwayModel,
    forward_kinematics,
    inverse_kinematics,
    inverse_kinematics_batch,
    solve,
    walkway_cross_slope,
)
from .landing_point import SnapResult, snap_to_landmark
from .park import ParkAdvice, park_assist
from .prediction import PoseHistory, predict_extremes
from .sea_state import SeaState, SeaStateEstimator
from .states import AMBER, GREEN, MARGINAL, NOT_POSSIBLE, POSSIBLE, RED

__all__ = [
    "AMBER", "GREEN", "RED", "POSSIBLE", "MARGINAL", "NOT_POSSIBLE", "JOINTS", "GANGWAY_MODES",
    "ActualGangway", "GangwayModel", "GangwayReport", "LandingAssist",
    "LandingSolution", "ParkAdvice", "PoseHistory", "SeaState", "SeaStateEstimator",
    "SnapResult", "forward_kinematics", "inverse_kinematics",
    "inverse_kinematics_batch", "park_assist", "predict_extremes", "snap_to_landmark", "solve",
    "walkway_cross_slope",
]
