"""Park assist: the advised place puts the joints nearest mid-range; offsets in vessel axes."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.assist.gangway import GangwayModel, inverse_kinematics
from lru_core.assist.park import park_assist
from lru_core.config.assist import AssistGangwayConfig

MODEL = GangwayModel.from_config(AssistGangwayConfig())


def _cost(q):
    return float(np.sum(((q - MODEL.mid) / (0.5 * MODEL.span)) ** 2))


@pytest.mark.parametrize("seed", range(6))
def test_the_advised_place_is_best_for_the_joints(seed):
    rng = np.random.default_rng(seed)
    point = np.array([8.0, rng.uniform(-2, 2), rng.uniform(1.0, 4.0)])
    position = np.array([rng.uniform(-2, 1), rng.uniform(-2, 2), rng.uniform(-0.3, 0.3)])
    rpy = np.deg2rad([rng.uniform(-2, 2), rng.uniform(-1, 1), rng.uniform(-20, 20)])
    advice = park_assist(MODEL, position, rpy, point)
    best = _cost(advice.joints_parked)
    assert best <= _cost(advice.joints_now) + 1e-12
    assert abs(np.rad2deg(advice.joints_parked[2])) < 1.0  # boom straight out of the stern
    # No nearby place is better (the regularisation costs at most a hair).
    for _ in range(30):
        d = rng.normal(0, [0.3, 0.3, np.deg2rad(3)])
        p2 = np.array([*advice.target_position_l + d[:2], position[2]])
        r2 = np.array([rpy[0], rpy[1], advice.target_yaw + d[2]])
        assert _cost(inverse_kinematics(MODEL, p2, r2, point)) >= best - 1e-4


def test_offsets_are_given_in_the_vessels_own_axes():
    point = np.array([8.0, 0.0, 2.0])
    # Heading 90° left of L's x: moving +x in L is moving to starboard (−sway).
    ideal = park_assist(MODEL, np.zeros(3), np.zeros(3), point)
    rpy = np.array([0.0, 0.0, np.pi / 2])
    offset = park_assist(MODEL, np.array([-1.0, 0.0, 0.0]), rpy, point)
    assert offset.offset_l[0] > 0.5
    assert offset.sway_m == pytest.approx(-offset.offset_l[0], abs=1e-9)
    assert offset.surge_m == pytest.approx(offset.offset_l[1], abs=1e-9)
    assert ideal.distance_parked_m == pytest.approx(ideal.joints_parked[0])
