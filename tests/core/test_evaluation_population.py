"""`lru evaluate --population`: normalised-error coverage and the population report."""

from __future__ import annotations

import math

import numpy as np

from lru_core.config import LruConfig
from lru_core.evaluation.metrics import (
    AXES, claimed_errors, convergence_axis, error_report, normalised_coverage,
)
from lru_core.evaluation.population import (
    distribution_table,
    population_summary,
    run_population,
    runs_table,
    worst_run,
)
from lru_core.recording import TruthTrack


def test_coverage_of_gaussian_errors_matches_their_sigma():
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 200.0, 0.01)
    sigma = np.tile([0.01, 0.02, 0.01, 1e-3, 1e-3, 2e-3], (t.size, 1))
    truth = TruthTrack(t=t, position=np.zeros((t.size, 3)), rpy=np.zeros((t.size, 3)))
    err = rng.normal(0.0, 1.0, (t.size, 6)) * sigma
    cov = normalised_coverage(t, err[:, :3], err[:, 3:], sigma, truth)
    for axis in AXES:
        assert abs(cov.within[2.0][axis] - 0.954) < 0.01
        assert abs(cov.within[3.0][axis] - 0.997) < 0.003
    # A σ claimed 3× too small is caught; an infinite σ covers anything; σ = 0 covers nothing.
    tight = normalised_coverage(t, err[:, :3], err[:, 3:], sigma / 3.0, truth)
    assert tight.within[2.0]["x"] < 0.6 and not tight.meets_targets()
    odd = sigma.copy()
    odd[:, 0], odd[:, 1] = np.inf, 0.0
    cov = normalised_coverage(t, err[:, :3], err[:, 3:], odd, truth)
    assert cov.within[3.0]["x"] == 1.0 and cov.within[3.0]["y"] == 0.0


def test_claimed_errors_leave_out_the_outputs_that_flag_the_axis():
    # Heave is right to 1 cm while measured and off by 50 cm for the last third, flagged
    # there: the claimed error is the 1 cm, the flagged share a third; x, never flagged,
    # keeps its whole-run figures.
    rng = np.random.default_rng(8)
    t = np.arange(0.0, 60.0, 0.01)
    truth = TruthTrack(t=t, position=np.zeros((t.size, 3)), rpy=np.zeros((t.size, 3)))
    position = rng.normal(0.0, 0.005, (t.size, 3))
    lost = t >= 40.0
    position[lost, 2] += 0.5
    unmeasured = np.zeros((t.size, 6), dtype=bool)
    unmeasured[lost, 2] = True
    claimed = claimed_errors(t, position, np.zeros((t.size, 3)), unmeasured, truth)
    whole = error_report(t, position, np.zeros((t.size, 3)), truth)
    assert whole.axes["z"].p95 > 0.45
    assert claimed.p95["z"] < 0.012 and claimed.max["z"] < 0.03
    assert abs(claimed.flagged["z"] - 20.0 / 57.0) < 0.01
    assert claimed.flagged["x"] == 0.0 and claimed.p95["x"] == whole.axes["x"].p95
    # Flagged throughout: nothing is claimed, so there is no claimed error at all.
    unmeasured[:, 2] = True
    never = claimed_errors(t, position, np.zeros((t.size, 3)), unmeasured, truth)
    assert never.flagged["z"] == 1.0 and math.isnan(never.p95["z"])


def test_the_convergence_axis_is_the_one_above_the_threshold_last():
    # Sway is 5 cm off for the first 0.5 s, heave 3 cm off until 1.5 s: heave holds up
    # convergence. Never converged, the axis is the last one above the threshold at all.
    t = np.arange(0.0, 10.0, 0.01)
    truth = TruthTrack(t=t, position=np.zeros((t.size, 3)), rpy=np.zeros((t.size, 3)))
    position = np.zeros((t.size, 3))
    position[t < 0.5, 1] = 0.05
    position[t < 1.5, 2] = -0.03
    report = error_report(t, position, np.zeros((t.size, 3)), truth)
    assert abs(report.convergence_time_s - 1.5) < 0.011 and report.convergence_axis == "z"
    assert convergence_axis(t, np.abs(position), 0.02, 0.3) == "y"  # before heave is largest
    position[(t > 2.0) & (t % 1.5 < 0.05), 0] = 0.04  # a 4 cm surge blip every 1.5 s,
    position[-1, 0] = 0.04  # and on the last output
    late = error_report(t, position, np.zeros((t.size, 3)), truth)
    assert math.isinf(late.convergence_time_s) and late.convergence_axis == "x"
    calm = error_report(t, np.zeros((t.size, 3)), np.zeros((t.size, 3)), truth)
    assert calm.convergence_time_s == 0.0 and calm.convergence_axis is None


def test_a_small_population_run_reports_finite_figures(tmp_path):
    runs = run_population(LruConfig(), 2, population_seed=1, duration_s=6.0, seas=1, workers=1)
    assert [(r.index, r.sea) for r in runs] == [(0, 0), (1, 0)]
    for r in runs:
        assert not r.failed, r.failure
        for axis in AXES:
            assert math.isfinite(r.p95(axis)) and 0.0 <= r.p95(axis) <= r.max(axis)
            for bound in (2.0, 3.0):
                assert 0.0 <= r.within(bound, axis) <= 1.0
        assert r.within(2.0, "x") <= r.within(3.0, "x")
        assert r.coverage.n_samples == r.errors.n_samples > 50
        assert r.laser_update_ms.size > 100 and np.all(r.laser_update_ms > 0)
        assert 0.0 <= r.flagged("z") <= 1.0
        assert r.flagged("x") < 1.0 and r.claimed_p95("x") <= r.max("x")
    worst = worst_run(runs)
    assert worst.translation_p95 == max(r.translation_p95 for r in runs)
    table = distribution_table(runs)
    for axis in AXES:
        row = next(line for line in table.splitlines() if line.startswith(f"| {axis} "))
        cells = [c.strip() for c in row.strip("|").split("|")][1:5]
        values = [float(c) for c in cells]
        assert all(math.isfinite(v) for v in values)
        scale = 100.0 if axis in ("x", "y", "z") else 1.0
        assert abs(values[1] - scale * max(r.p95(axis) for r in runs)) < 0.006
    summary = population_summary(runs, 1, 6.0, files_dir=tmp_path)
    assert f"platform {worst.index}" in summary and str(worst.parameters["legs"]) in summary
    assert f"--seed {worst.run_seed}" in summary
    assert len(runs_table(runs).splitlines()) == 2 + len(runs)
    assert "Heave flagged unmeasured: median" in table
    late = [r for r in runs if r.convergence_s > 1.0]
    assert (" later ones are held up by " in table) == bool(late)


def test_evaluate_population_command_writes_the_report_and_rerunnable_files(tmp_path, capsys):
    from lru_core.cli import main
    from lru_core.sim import load_scenario

    assert main(["evaluate", "--population", "-1"]) == 2
    assert main(["evaluate", "--population", "1", "--seas", "1", "--duration", "5",
                 "--seed", "3", "--workers", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Population seed 3: 1 platforms" in out and "Worst run" in out
    report = (tmp_path / "population.md").read_text()
    assert "| x cm |" in report and "Every run" in report
    scenario = load_scenario(tmp_path / "population" / "population_s3_i000_sea0.toml")
    assert len(scenario.platform) > 3
