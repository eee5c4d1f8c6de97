"""The real SICK captures in ``../shared/data/sick`` and the configuration the LMS511 room needs."""

from __future__ import annotations

from pathlib import Path

SICK_DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "sick"
"""The real SICK captures beside the repository (``../shared/data/sick``); may be absent."""
LMS511 = SICK_DATA / "20210301_lms511.pcapng.json"
LMS111 = SICK_DATA / "20210302_lms111.pcapng.json.gz"
TIM781 = SICK_DATA / "sick_scan_xd_test_tim781.pcapng"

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
