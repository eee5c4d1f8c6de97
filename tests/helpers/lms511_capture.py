"""The real LMS511 capture in ``../shared/data/sick`` and the configuration its room needs."""

from __future__ import annotations

from pathlib import Path

LMS511 = (Path(__file__).resolve().parents[3] / "shared" / "data" / "sick"
          / "20210301_lms511.pcapng.json")

ROOM_CONFIG = """
[[pipeline.preprocess.boxes]]
x_min_m = -5.0
x_max_m = 5.0
second_min_m = -5.0
second_max_m = 5.0

[pipeline.icp]
observability_length_m = 1.5
"""
"""The capture is of a room, walls 0.9–1.5 m away: boxes and the observability length (the
typical target range) set for that scene, as an operator would."""
