"""The map is one scan: its noise is frozen into the map and must be in the anchor's
covariance, else the output's σ shrinks below that offset (issue 11, honest covariance)."""

from __future__ import annotations

import numpy as np

from lru_core.config.fusion import FusionConfig
from lru_core.fusion import Eskf
from lru_core.fusion.state import anchor_block
from lru_core.types import ImuSample, PoseMeasurement


def _anchor_cov_after_first_measurement(map_noise: bool):
    flt = Eskf(FusionConfig(map_noise_in_anchor=map_noise))
    rest = ImuSample(0.0, "imu", np.array([0.0, 0.0, 9.80665]), np.zeros(3))
    flt.initialise(0.0, rest)
    flt.set_reference(0.0)
    flt.anchor_map("vertical", 0.0)
    before = flt.P[anchor_block(0), anchor_block(0)]
    # Two rows mixing x, z and pitch, as the vertical scanner's fit reports them.
    H = np.array([[0.6, 0.0, 0.8, 0.0, 0.0, 0.0], [0.0, 0.0, 0.3, 0.0, 9.9, 0.0]])
    R = np.diag([0.009, 0.004]) ** 2
    for k in range(1, 3):
        flt.predict_to(ImuSample(0.01 * k, "imu", rest.accel, rest.gyro))
    flt.update(PoseMeasurement(0.02, "vertical", np.zeros(2), H, R, (), None))
    after = flt.P[anchor_block(0), anchor_block(0)]
    return before, after, H, R


def test_first_measurement_adds_its_r_to_the_anchor_in_measurement_space() -> None:
    _, after, H, R = _anchor_cov_after_first_measurement(True)
    _, without, _, _ = _anchor_cov_after_first_measurement(False)
    # Seen through the measurement, the anchor now carries that scan's R on top of the
    # prior's error (less what the update itself took of it).
    extra = np.diag(H @ after @ H.T - H @ without @ H.T)
    assert np.all(extra > 0.4 * np.diag(R)) and np.all(extra < 1.01 * np.diag(R))
    assert np.allclose(after, after.T)
    assert np.all(np.linalg.eigvalsh(after) > -1e-12)
