"""The three assist scenarios: amber comes at least warn_s before red (the measured lead is
printed and recorded), the verdict runs possible → marginal → not possible, nothing sudden."""

from __future__ import annotations

import pytest

from lru_core.assist import MARGINAL, NOT_POSSIBLE, POSSIBLE
from lru_core.assist.evaluation import run_assist_on_truth
from lru_core.config.assist import AssistConfig
from lru_core.sim import load_scenario

CASES = [
    # scenario, landing point in L (see each scenario's header), the joint that runs out, Hz
    ("assist_drift_away", (7.82, 1.25, 3.0), "telescope", 10.0),
    ("assist_drift_short", (7.82, 1.25, 3.0), "telescope", 10.0),  # the browser test's
    ("assist_yaw_drift", (8.8, -3.0, 4.3), "slew", 10.0),
    ("assist_sea_growth", (7.82, 1.25, 3.3), "luff", 5.0),
]


@pytest.mark.parametrize("name, point, joint, rate", CASES, ids=[c[0] for c in CASES])
def test_amber_comes_at_least_warn_s_before_red(name, point, joint, rate, record_property):
    cfg = AssistConfig(summary_period_s=30.0)  # park and sea state are not judged here
    run = run_assist_on_truth(load_scenario(name), point, cfg, rate_hz=rate)
    lead = run.lead_s(joint)
    print(
        f"\n{name}: {joint} amber at {run.first_amber.get(joint)} s, red at "
        f"{run.first_red.get(joint)} s: lead {lead} s (warn_s {cfg.warn_s} s)"
    )
    record_property("amber_lead_s", lead)
    assert lead is not None, f"{name}: {joint} never turned red"
    assert lead >= cfg.warn_s, f"{name}: amber only {lead:.1f} s before red"
    # Every joint that turned red was amber at least warn_s before, and none went sudden.
    for other in run.first_red:
        assert run.lead_s(other) >= cfg.warn_s, f"{name}: {other} lead {run.lead_s(other)}"
    assert run.sudden == []
    seq = run.verdict_sequence
    first_possible = seq.index(POSSIBLE)
    first_marginal = seq.index(MARGINAL, first_possible)
    assert NOT_POSSIBLE in seq[first_marginal:], seq
    assert NOT_POSSIBLE not in seq[:first_marginal], seq
