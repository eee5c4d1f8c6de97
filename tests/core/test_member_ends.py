"""Heave from the ends of vertical members (issue 11): a leg's top in the vertical plane.

On seed 1's platform 13 the x–z plane holds a 0.82 m leg and nothing else: the slabs hide
behind it. Before, heave had no laser information at all and drifted by metres."""

from __future__ import annotations

import numpy as np

from lru_core.config import LruConfig
from lru_core.config.landmarks import MemberEndConfig
from lru_core.evaluation.metrics import pose_errors
from lru_core.landmarks.ends import member_ends
from lru_core.runner.replay import replay
from lru_core.sim import scenario_from_dict, simulate
from lru_core.sim.population import random_platform
from lru_core.sources import InMemorySource

STEP = np.deg2rad(1.0 / 6.0)
N_BEAMS = 1141
VIEWPOINT = np.zeros(2)


def _member(x: float, z_bottom: float, z_top: float, rng: np.random.Generator,
            extra: dict[int, np.ndarray] | None = None):
    """The beams of a scanner at the origin (beam b at −95° + b/6°, counter-clockwise from
    +x in the x–z plane) that meet a vertical member at ``x`` from ``z_bottom`` to
    ``z_top``, with 5 mm of range noise, plus ``extra`` echoes by beam."""
    angles = np.deg2rad(-95.0) + STEP * np.arange(N_BEAMS)
    points, beams = [], []
    for b, a in enumerate(angles):
        if extra and b in extra:
            points.append(extra[b])
            beams.append(b)
            continue
        if np.cos(a) <= 0.0:
            continue
        z = x * np.tan(a)
        if z_bottom <= z <= z_top:
            direction = np.array([np.cos(a), np.sin(a)])
            r = x / np.cos(a) + rng.normal(0.0, 0.005)
            points.append(r * direction)
            beams.append(b)
    return np.array(points), np.array(beams, dtype=np.int64)


def _beam_at(x: float, z: float) -> int:
    return int(np.ceil((np.arctan2(z, x) - np.deg2rad(-95.0)) / STEP))


def test_a_members_top_against_the_sky_is_its_end_within_the_beam_spacing():
    rng = np.random.default_rng(1)
    points, beams = _member(11.0, -3.0, 6.0, rng)
    ends = member_ends(points, beams, VIEWPOINT, MemberEndConfig(), n_beams=N_BEAMS,
                       max_range_m=80.0)
    assert len(ends) == 1  # the top only: below a member's foot is sea
    end = ends[0]
    assert end.outward[1] > 0.99
    spacing = np.sqrt(12.0 * end.variance)
    assert 0.02 < spacing < 0.06  # ~11.6 m × 1/6° at 28° elevation, along the member
    assert abs(end.point[1] - 6.0) < spacing
    assert abs(end.point[0] - 11.0) < 0.02


def test_something_in_front_past_the_top_hides_it_and_its_extension_continues_it():
    rng = np.random.default_rng(2)
    top = _beam_at(11.0, 6.0)
    # A beam (a slab edge) 2 m nearer, just past where the member stops being seen.
    hiding = {top + k: 9.0 * np.array([np.cos(a), np.sin(a)])
              for k in (0, 1, 2) for a in [np.deg2rad(-95.0) + STEP * (top + k)]}
    points, beams = _member(11.0, -3.0, 6.0, rng, hiding)
    cfg = MemberEndConfig()
    assert member_ends(points, beams, VIEWPOINT, cfg, n_beams=N_BEAMS, max_range_m=80.0) == ()
    # The box cut the member at 6 m: the echoes it dropped go on along it.
    points, beams = _member(11.0, -3.0, 6.0, rng)
    dropped = np.full((N_BEAMS, 2), np.nan)
    for b in range(top, top + 10):
        a = np.deg2rad(-95.0) + STEP * b
        dropped[b] = 11.0 * np.array([1.0, np.tan(a)])
    assert member_ends(points, beams, VIEWPOINT, cfg, n_beams=N_BEAMS, max_range_m=80.0,
                       dropped_points=dropped) == ()
    # Beyond the range limit no echo says nothing either.
    assert member_ends(points, beams, VIEWPOINT, cfg, n_beams=N_BEAMS, max_range_m=12.0) == ()


def test_a_leaning_or_curved_run_is_no_member():
    rng = np.random.default_rng(3)
    points, beams = _member(11.0, -3.0, 6.0, rng)
    # Lean the member by 20°, beyond max_tilt_deg (12°), about its foot.
    lean = np.deg2rad(20.0)
    rot = np.array([[np.cos(lean), np.sin(lean)], [-np.sin(lean), np.cos(lean)]])
    leaning = (points - [11.0, -3.0]) @ rot.T + [11.0, -3.0]
    assert member_ends(leaning, beams, VIEWPOINT, MemberEndConfig(), n_beams=N_BEAMS,
                       max_range_m=80.0) == ()


def _heave_errors(enabled: bool) -> np.ndarray:
    cfg = LruConfig()
    cfg = cfg.model_copy(update={"pipeline": cfg.pipeline.model_copy(update={
        "landmarks": cfg.pipeline.landmarks.model_copy(update={
            "member_ends": MemberEndConfig(enabled=enabled)})})})
    platform = random_platform(1, 13)
    run = simulate(scenario_from_dict(platform.scenario(1, 4.0), "platform 13"), 4.0,
                   seed=platform.run_seed(1))
    result = replay(InMemorySource(run.rig, list(run.iter_samples()), run.truth),
                    cfg.pipeline)
    t, position, rpy = result.arrays()
    errors, _ = pose_errors(t, position, rpy, run.truth.rereferenced(result.reference_t))
    return np.abs(errors[t > 0.5, 2])


def test_a_leg_alone_in_the_vertical_plane_holds_heave_by_its_top():
    with_ends = _heave_errors(True)
    without = _heave_errors(False)
    assert with_ends.max() < 0.10
    assert without.max() > 0.5  # no height at all: the start-up heave velocity runs away
