"""How far a MEMS gyro's bias moves after a static start-up calibration, from a real log.

Usage::

    .venv/bin/python scripts/gyro_bias_spread.py [--calibration-s 2] [--window-s 10]

The BNO055 in a fusion mode outputs offset-compensated rates (its on-chip calibration
removes the zero-rate offset while it is still), so the gyro-bias prior of the filter
(``fusion.initial_gyro_bias_sigma_deg_s``) is the residual of such a calibration and its
drift, not the raw offset. No public BNO055 log with a licence exists in ``../shared/data``;
the MPU6050 log at rest (``imu/sunsided_set2_unmoved-with-x-pointing-forward_mpu6050.csv.gz``,
123 s, ~99 Hz, see its README) is the nearest real MEMS gyro. This prints its raw offsets,
and, after removing the mean of the first ``--calibration-s``, the RMS and the largest
mean of every later ``--window-s`` window per axis.
"""

from __future__ import annotations

import argparse
import gzip
from pathlib import Path

import numpy as np

LOG = (
    Path(__file__).resolve().parents[1].parent / "shared" / "data" / "imu"
    / "sunsided_set2_unmoved-with-x-pointing-forward_mpu6050.csv.gz"
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calibration-s", type=float, default=2.0)
    parser.add_argument("--window-s", type=float, default=10.0)
    parser.add_argument("--log", type=Path, default=LOG)
    args = parser.parse_args()
    with gzip.open(args.log, "rt") as f:
        data = np.genfromtxt(f, delimiter=",", names=True)
    t = data["t_s"]
    gyro = np.column_stack([data["gx_dps"], data["gy_dps"], data["gz_dps"]])
    calibration = gyro[t < t[0] + args.calibration_s].mean(axis=0)
    starts = np.arange(t[0] + args.calibration_s, t[-1] - args.window_s, args.window_s)
    residual = np.array(
        [gyro[(t >= a) & (t < a + args.window_s)].mean(axis=0) - calibration for a in starts]
    )
    rms = np.sqrt((residual**2).mean(axis=0))
    worst = np.abs(residual).max(axis=0)
    print(f"{args.log.name}: {t.size} samples over {t[-1] - t[0]:.1f} s, "
          f"temperature {data['temp_c'][:100].mean():.2f} → {data['temp_c'][-100:].mean():.2f} °C")
    print("raw offset °/s (x, y, z):        " + ", ".join(f"{v:.3f}" for v in gyro.mean(axis=0)))
    print("white noise σ °/s per sample:    " + ", ".join(f"{v:.3f}" for v in gyro.std(axis=0)))
    print(f"after a {args.calibration_s:g} s calibration, {len(starts)} windows of "
          f"{args.window_s:g} s:")
    print("  residual bias RMS °/s:         " + ", ".join(f"{v:.4f}" for v in rms))
    print("  residual bias largest °/s:     " + ", ".join(f"{v:.4f}" for v in worst))


if __name__ == "__main__":
    main()
