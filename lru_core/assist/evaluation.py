"""Run the assist over a scenario's truth motion: the amber lead before red, per joint.

Used by the scenario tests and ``scripts/bench_assist_prediction.py``. The poses are the
simulator's exact motion in L plus white output noise at a level below the thesis's accuracy
requirement (table 2.2: 5 cm, 0.1°), sampled at ``rate_hz``; status OK, gate on throughout.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..config.assist import AssistConfig
from ..sim.motions import ReferencedMotion
from ..sim.scenario import Scenario
from ..types import Pose, PoseStatus
from .assistant import LandingAssist
from .gangway import JOINTS
from .states import AMBER, RED

NOISE_POSITION_M = 0.02
NOISE_ANGLE_RAD = np.deg2rad(0.05)


@dataclass
class AssistRun:
    """First times of each state per joint and of each verdict, s from the start."""

    first_amber: dict[str, float] = field(default_factory=dict)
    first_red: dict[str, float] = field(default_factory=dict)
    first_verdict: dict[str, float] = field(default_factory=dict)
    verdict_sequence: list[str] = field(default_factory=list)
    sudden: list[tuple[float, str]] = field(default_factory=list)
    last: object | None = None

    def lead_s(self, joint: str) -> float | None:
        """Seconds from the joint's first amber (or earlier red) to its first red."""
        if joint not in self.first_red:
            return None
        return self.first_red[joint] - self.first_amber.get(joint, self.first_red[joint])


def run_assist_on_truth(
    scenario: Scenario,
    landing_point: tuple[float, float, float],
    config: AssistConfig | None = None,
    *,
    rate_hz: float = 10.0,
    seed: int = 0,
    duration_s: float | None = None,
) -> AssistRun:
    motion = ReferencedMotion.at(scenario.build_motion(np.random.default_rng(seed)), 0.0)
    duration = scenario.duration_s if duration_s is None else duration_s
    t = np.arange(0.0, duration, 1.0 / rate_hz)
    s = motion.state(t)
    rng = np.random.default_rng(seed + 1)
    position = s.position + rng.normal(0.0, NOISE_POSITION_M, s.position.shape)
    rpy = s.rpy + rng.normal(0.0, NOISE_ANGLE_RAD, s.rpy.shape)
    body_rate = s.body_rate()
    cov = np.diag([NOISE_POSITION_M**2] * 3 + [NOISE_ANGLE_RAD**2] * 3)
    assist = LandingAssist(config or AssistConfig())
    assist.set_landing_point(landing_point)
    run = AssistRun()
    for i, ti in enumerate(t):
        pose = Pose(t=float(ti), position=position[i], rpy=rpy[i], velocity=s.velocity[i],
                    angular_rate=body_rate[i], covariance=cov, status=PoseStatus.OK)
        sol = assist.update(pose, output_enabled=True)
        for a in sol.joints:
            if a.state == AMBER:
                run.first_amber.setdefault(a.name, float(ti))
            elif a.state == RED:
                run.first_red.setdefault(a.name, float(ti))
        run.first_verdict.setdefault(sol.verdict, float(ti))
        if not run.verdict_sequence or run.verdict_sequence[-1] != sol.verdict:
            run.verdict_sequence.append(sol.verdict)
        run.sudden.extend((float(ti), j) for j in sol.sudden)
        run.last = sol
    assert set(run.first_red) <= set(JOINTS)
    return run
