"""The random platform generator: reproducible per (seed, index), within its stated ranges,
and written out as TOML files that `lru simulate` reruns identically."""

from __future__ import annotations

import numpy as np
import pytest

from lru_core.sim import load_scenario, scenario_from_dict, simulate
from lru_core.sim.population import RANGES, SEAS, population, random_platform

DRAWS = 120


def _within(value: float, key: str) -> bool:
    lo, hi = RANGES[key]
    return lo - 1e-9 <= value <= hi + 1e-9


def test_a_platform_depends_only_on_its_seed_and_index():
    a, b = random_platform(3, 5), random_platform(3, 5)
    assert (a.table, a.parameters, a.lms511, a.mounts) == (b.table, b.parameters, b.lms511,
                                                           b.mounts)
    assert population(3, 8)[5].table == a.table
    assert random_platform(3, 6).table != a.table
    assert random_platform(4, 5).table != a.table
    assert a.scenario(1) == b.scenario(1)
    assert a.sea_seed(0) != a.sea_seed(1)
    with pytest.raises(ValueError):
        random_platform(-1, 0)


def test_draws_cover_the_stated_ranges_and_features():
    draws = population(7, DRAWS)
    jackets = [g for g in draws if g.kind == "jacket"]
    turbines = [g for g in draws if g.kind == "wind_turbine"]
    assert 0.1 * DRAWS <= len(turbines) <= 0.4 * DRAWS
    for g in jackets:
        p = g.parameters
        assert _within(p["legs"], "legs") and len(p["leg_radius_m"]) == p["legs"]
        assert all(_within(r, "leg_radius_m") for r in p["leg_radius_m"])
        assert all(_within(x, "leg_x_m") for x in p["leg_x_m"])
        assert all(_within(y, "leg_y_m") for y in p["leg_y_m"])
        assert min(x - r for x, r in zip(p["leg_x_m"], p["leg_radius_m"])) >= 6.5 - 1e-3
        assert p["slabs"] + p["horizontal_tubes"] >= 1
    for g in turbines:
        p = g.parameters
        assert _within(p["monopile_diameter_m"], "monopile_diameter_m")
        assert _within(p["monopile_face_x_m"], "monopile_face_x_m")
        assert _within(p["landing_tube_radius_m"], "landing_tube_radius_m")
        names = {prim["name"] for prim in g.table["primitives"]}
        assert {"monopile", "landing_tube_left", "landing_tube_right", "rest_platform",
                "tp_platform"} <= names
        # The nearest surface, the boat landing, is 6.5 m or more ahead, as on the jackets.
        tube = next(prim for prim in g.table["primitives"] if prim["name"] == "landing_tube_left")
        assert tube["center_m"][0] - tube["radius_m"] >= 6.5 - 1e-3
    # Every varied feature occurs, and so does its absence.
    for flag in ("wall", "thin_posts", "box_corners"):
        present = [bool(g.parameters[flag]) for g in jackets]
        assert any(present) and not all(present), flag
    leg_counts = {g.parameters["legs"] for g in jackets}
    assert leg_counts == {3, 4, 5, 6}
    radii = np.concatenate([g.parameters["leg_radius_m"] for g in jackets])
    assert radii.min() < 0.2 and radii.max() > 0.9
    diameters = [g.parameters["monopile_diameter_m"] for g in turbines]
    assert min(diameters) < 5.5 and max(diameters) > 8.5
    systematic = [g.lms511["systematic_error_scale"] > 0 for g in draws]
    assert any(systematic) and not all(systematic)
    assert all(_within(g.lms511["range_noise_m"], "range_noise_m") for g in draws)
    with_offsets = [g for g in draws if g.mounts]
    assert 0 < len(with_offsets) < DRAWS
    for g in with_offsets:
        h, v = g.mounts["horizontal"], g.mounts["vertical"]
        assert all(_within(c, "mount_offset_m") for c in h["position_m"] + v["position_m"])
        assert all(_within(a, "mount_angle_offset_deg") for a in h["rpy_deg"])
        assert _within(v["rpy_deg"][0] - 90.0, "mount_angle_offset_deg")
    # Every drawn platform is a valid platform.
    for g in draws[:30]:
        assert len(g.platform()) == sum(
            prim.get("repeat", {}).get("count", 1) for prim in g.table["primitives"])


def test_written_files_rerun_the_same_simulation(tmp_path):
    g = next(g for g in population(2, 20) if g.mounts and g.lms511["systematic_error_scale"])
    paths = g.write(tmp_path, duration_s=1.0)
    assert [p.name for p in paths] == [f"{g.name}.toml"] + [
        f"{g.name}_sea{k}.toml" for k in range(len(SEAS))]
    text = paths[2].read_text()
    assert f"--seed {g.run_seed(1)}" in text
    from_file = load_scenario(paths[2])
    inline = scenario_from_dict(g.scenario(1, 1.0))
    np.testing.assert_array_equal(from_file.platform.params, inline.platform.params)
    np.testing.assert_array_equal(from_file.rig.scanners["vertical"].rpy,
                                  inline.rig.scanners["vertical"].rpy)
    a = simulate(from_file, 0.4, seed=g.run_seed(1))
    b = simulate(inline, 0.4, seed=g.run_seed(1))
    for sa, sb in zip(a.scans, b.scans, strict=True):
        np.testing.assert_array_equal(sa.ranges, sb.ranges)
    np.testing.assert_array_equal(a.truth.position, b.truth.position)
    assert np.isfinite(a.scans[0].ranges).all() and (a.scans[0].ranges > 0).sum() > 20
