"""Evaluation cases: the error-pattern variants run the same sea with other sensor patterns."""

from __future__ import annotations

import numpy as np

from lru_core.evaluation.cases import CASES, error_pattern_variants
from lru_core.sim import scenario_from_dict, simulate
from lru_core.types import LaserScan


def _simulate(case, duration=1.0):
    data, path = case.scenario_dict()
    return simulate(scenario_from_dict(data, case.name, path.parent), duration, seed=1)


def test_variants_change_only_the_systematic_pattern_of_every_scanner():
    base = next(c for c in CASES if c.name == "jacket JONSWAP")
    variants = error_pattern_variants((base,), 2)
    assert [v.name for v in variants] == ["jacket JONSWAP #1", "jacket JONSWAP #2"]
    assert all(v.variant_of == base.name for v in variants)
    seeds = []
    for v in variants:
        scanners = v.scenario_dict()[0]["rig"]["scanners"]
        seeds.append({n: s["lms511"]["systematic_seed"] for n, s in scanners.items()})
    assert set(seeds[0]) == {"horizontal", "vertical"}
    assert len({*seeds[0].values(), *seeds[1].values()}) == 4  # per scanner, per variant
    # The scenario's own settings stay (the vertical scanner's time offset).
    assert variants[0].scenario_dict()[0]["rig"]["scanners"]["vertical"]["time_offset_s"] == 0.012

    runs = [_simulate(c) for c in (base, *variants)]
    np.testing.assert_array_equal(runs[0].truth.position, runs[1].truth.position)
    first = [next(s for s in r.iter_samples() if isinstance(s, LaserScan)) for r in runs]
    hit = (first[0].ranges > 0) & (first[1].ranges > 0)
    diff_mm = 1e3 * np.abs(first[0].ranges[hit] - first[1].ranges[hit])
    assert 2.0 < np.median(diff_mm) < 40.0  # a different pattern within the data-sheet bound


def test_evaluate_rejects_a_negative_pattern_count_and_an_unknown_case(capsys):
    from lru_core.cli import main

    assert main(["evaluate", "--error-patterns", "-1", "--cases", "s4"]) == 2
    assert "--error-patterns" in capsys.readouterr().err
    assert main(["evaluate", "--cases", "no such case"]) == 2
    assert "unknown case" in capsys.readouterr().err


def test_the_normalised_table_says_how_often_heave_is_flagged_and_what_it_claims():
    from lru_core.config import LruConfig
    from lru_core.evaluation.cases import run_case
    from lru_core.evaluation.report import normalised_table

    case = next(c for c in CASES if c.name == "jacket JONSWAP")
    result = run_case(case, LruConfig(), "ours", 6.0, 1)
    claimed = result.claimed
    assert claimed is not None and set(claimed.flagged) == {"x", "y", "z", "roll", "pitch",
                                                            "yaw"}
    # The jacket's heave is measured: nothing flagged, and the claimed error is the error.
    assert claimed.flagged["z"] == 0.0
    assert claimed.p95["z"] == result.errors.axes["z"].p95
    row = normalised_table([result]).splitlines()[2]
    flagged, p95 = row.strip("|").split("|")[-1].split(" / ")
    assert float(flagged) == 0.0
    assert abs(float(p95) - 100 * claimed.p95["z"]) < 0.006
