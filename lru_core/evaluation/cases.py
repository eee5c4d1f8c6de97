"""The evaluation cases of ``lru evaluate``: the thesis's simulations and sled tests, plus
occlusions, each run with our configuration and with the thesis configuration.

A case is a shipped scenario (``config/scenarios``), optionally with extra obstructions
merged in, simulated with a fixed seed and replayed causally through the pipeline.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..config import LruConfig, config_from_toml, load_config
from ..runner.replay import replay
from ..sim import SimulatedRun, scenario_from_dict, simulate
from ..sim import scenario_path
from ..sim.lms511 import default_systematic_seed
from ..sources import InMemorySource
from ..types import default_rig
from .metrics import (
    ClaimedErrors, Coverage, ErrorReport, claimed_errors, error_report, normalised_coverage,
)

CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"
THESIS_CONFIG = CONFIG_DIR / "thesis.toml"
"""The thesis's configuration: Wiener KF, fixed 7 cm rule, landmarks without association."""

PERSON_CROSSING = {
    "type": "person",
    "path_xy_m": [[7.4, -3.5], [7.6, 3.5]],
    "floor_z_m": -1.2,
    "speed_m_s": 1.1,
    "start_s": 4.0,
}


@dataclass(frozen=True)
class Case:
    """One evaluation case."""

    name: str
    scenario: str
    group: str
    """Which figure it belongs to: "simulation" (fig. 6.4), "sled" (fig. 6.7),
    "person" (fig. 6.12), "occlusion" or "generality" (a platform, sea, error pattern and
    rig nothing was tuned on)."""
    extra_obstructions: tuple[dict[str, Any], ...] = ()
    error_pattern: int | None = None
    """None: the scenario's own scanners. k: every scanner gets the k-th alternative fixed
    systematic range-error pattern (its seed), for :func:`error_pattern_variants`."""
    variant_of: str | None = None
    """Name of the case this one varies."""

    def scenario_dict(self) -> tuple[dict[str, Any], Path]:
        path = scenario_path(self.scenario)
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        data.setdefault("name", path.stem)
        data["obstructions"] = list(data.get("obstructions", [])) + list(self.extra_obstructions)
        if self.error_pattern is not None:
            scanners = data.setdefault("rig", {}).setdefault("scanners", {})
            for name in set(default_rig().scanners) | set(scanners):
                lms = scanners.setdefault(name, {}).setdefault("lms511", {})
                lms["systematic_seed"] = (
                    default_systematic_seed(name) + 7919 * (self.error_pattern + 1)
                )
        return data, path


CASES: tuple[Case, ...] = (
    Case("sines (tab. 6.1)", "thesis_sines", "simulation"),
    Case("JONSWAP vessel", "jonswap", "simulation"),
    Case("jacket JONSWAP", "default", "simulation"),
    *(Case(m, f"sled_{m}", "sled") for m in ("ss1", "s1", "ss2", "s2", "ss3", "s3", "ss4", "s4")),
    Case("s1 p", "sled_s1", "person", (PERSON_CROSSING,)),
    Case("s4 p", "person", "person"),
    Case("hidden 8 s", "occlusion", "occlusion"),
    Case("crane block", "crane", "occlusion"),
    Case("Seapath log", "seapath", "occlusion"),
    Case("unseen platform", "generality", "generality"),
    Case("unseen hidden 8 s", "generality", "generality", (
        {"type": "hide", "primitives": ["pillar_b", "member_mid"], "start_s": 12.0,
         "end_s": 20.0},
    )),
)


@dataclass(frozen=True)
class CaseResult:
    case: Case
    config_name: str
    errors: ErrorReport
    laser_update_ms: np.ndarray = field(repr=False)
    real_time_factor: float
    rejected_updates: int
    coverage: Coverage | None = None
    """Normalised-error (|error| / σ) coverage per axis over the same outputs."""
    recoveries: int = 0
    """Recoveries the filter carried out (re-acquisitions after a lock-out, re-localisations)."""
    claimed: ClaimedErrors | None = None
    """Per axis, the share of outputs flagged unmeasured and the error where not."""


def error_pattern_variants(cases: tuple[Case, ...], count: int) -> tuple[Case, ...]:
    """Each case again with ``count`` other systematic range-error patterns per scanner (the
    default pattern is one draw of many: a method should not pass on a lucky one)."""
    return tuple(
        replace(c, name=f"{c.name} #{k + 1}", error_pattern=k, variant_of=c.name)
        for c in cases
        for k in range(count)
    )


def thesis_config() -> LruConfig:
    return load_config(THESIS_CONFIG)


def run_case(
    case: Case, config: LruConfig, config_name: str, duration_s: float, seed: int
) -> CaseResult:
    """Simulate the case and replay it; errors are taken against truth re-referenced to the
    pipeline's own reference instant (its first usable scan)."""
    data, path = case.scenario_dict()
    scenario = scenario_from_dict(data, f"scenario {path}", path.parent)
    run = simulate(scenario, duration_s, seed=seed)
    scored = replay_and_score(run, config, case.name)
    return CaseResult(case=case, config_name=config_name, **scored)


def replay_and_score(run: SimulatedRun, config: LruConfig, label: str) -> dict[str, Any]:
    """Replay a simulated run causally and score it against its truth: the
    :class:`CaseResult` fields other than the case and configuration names."""
    source = InMemorySource(run.rig, list(run.iter_samples()), run.truth)
    rejected = 0

    def count_rejections(_sample: Any, output: Any) -> None:
        nonlocal rejected
        rejected += sum(1 for u in output.updates if not u.accepted)

    result = replay(source, config.pipeline, on_output=count_rejections)
    if result.reference_t is None:
        raise RuntimeError(f"case {label}: the pipeline never set a reference")
    t, position, rpy = result.arrays()
    truth = run.truth.rereferenced(result.reference_t)
    errors = error_report(t, position, rpy, truth)
    sigma = np.sqrt(np.clip([np.diag(p.covariance) for p in result.poses], 0.0, None))
    unmeasured = np.array([[a in p.unmeasured for a in range(6)] for p in result.poses],
                          dtype=bool).reshape(-1, 6)
    return {
        "errors": errors,
        "laser_update_ms": 1e3 * np.asarray(result.laser_update_s),
        "real_time_factor": result.real_time_factor,
        "rejected_updates": rejected,
        "coverage": normalised_coverage(t, position, rpy, sigma, truth),
        "claimed": claimed_errors(t, position, rpy, unmeasured, truth),
        "recoveries": len(result.events),
    }


def _run_job(job: tuple[Case, str, str, float, int]) -> CaseResult:
    case, config_toml, config_name, duration_s, seed = job
    return run_case(case, config_from_toml(config_toml), config_name, duration_s, seed)


def run_all(
    configs: dict[str, LruConfig],
    duration_s: float,
    seed: int,
    cases: tuple[Case, ...] = CASES,
    workers: int = 2,
) -> list[CaseResult]:
    """Every case under every configuration, in ``workers`` processes (order preserved)."""
    from ..config import config_to_toml

    jobs = [
        (case, config_to_toml(cfg), name, duration_s, seed)
        for case in cases
        for name, cfg in configs.items()
    ]
    if workers <= 1:
        return [_run_job(j) for j in jobs]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=workers, initializer=_single_threaded_worker) as pool:
        return list(pool.map(_run_job, jobs))


def _single_threaded_worker() -> None:
    """One thread per worker process: the simulator's parallel loops in one worker would
    otherwise steal the other worker's core while it times its laser updates."""
    import numba

    numba.set_num_threads(1)
