"""``lru evaluate --population N``: simulate and replay N random platforms in each sea, and
report the distribution over them (the targets apply to the worst, not the average).

Each run is platform ``i`` of :func:`lru_core.sim.population.random_platform` (seed, i) in
one of :data:`~lru_core.sim.population.SEAS`, simulated with its own run seed and replayed
causally with our configuration, scored like a case (:func:`.cases.replay_and_score`). A run
whose pipeline never sets a reference, or that fails, counts as failed and as the worst.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config import LruConfig
from ..sim import scenario_from_dict, simulate
from ..sim.population import SEAS, random_platform
from .metrics import (
    AXES, COVERAGE_TARGETS, NORMALISED_BOUNDS, ClaimedErrors, Coverage, ErrorReport,
)

TRANSLATION = AXES[:3]
ROTATION = AXES[3:]


@dataclass(frozen=True)
class PopulationRun:
    """One platform in one sea."""

    index: int
    sea: int
    kind: str
    parameters: dict[str, Any] = field(repr=False)
    run_seed: int
    errors: ErrorReport | None = field(default=None, repr=False)
    coverage: Coverage | None = field(default=None, repr=False)
    claimed: ClaimedErrors | None = field(default=None, repr=False)
    failure: str | None = None
    """Why the run produced no score (None: scored)."""
    laser_update_ms: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    @property
    def failed(self) -> bool:
        return self.errors is None

    def p95(self, axis: str) -> float:
        return math.inf if self.errors is None else self.errors.axes[axis].p95

    def max(self, axis: str) -> float:
        return math.inf if self.errors is None else self.errors.axes[axis].max

    @property
    def translation_p95(self) -> float:
        return max(self.p95(a) for a in TRANSLATION)

    @property
    def convergence_s(self) -> float:
        return math.inf if self.errors is None else self.errors.convergence_time_s

    @property
    def convergence_axis(self) -> str | None:
        return None if self.errors is None else self.errors.convergence_axis

    def flagged(self, axis: str) -> float:
        """Share of the outputs with ``axis`` flagged unmeasured, 0…1."""
        return math.nan if self.claimed is None else self.claimed.flagged[axis]

    def claimed_p95(self, axis: str) -> float:
        """p95 |error| over the outputs that claim ``axis`` measured (nan: none do)."""
        return math.inf if self.claimed is None else self.claimed.p95[axis]

    def within(self, bound: float, axis: str) -> float:
        return 0.0 if self.coverage is None else self.coverage.within[bound][axis]

    def missed(self) -> list[str]:
        """The issue-11 targets this run misses (empty: all met)."""
        from .report import TARGETS

        if self.failed:
            return ["failed"]
        missed = []
        if any(self.p95(a) > TARGETS["translation_p95_m"] for a in TRANSLATION):
            missed.append("p95")
        if any(self.max(a) > TARGETS["translation_max_m"] for a in TRANSLATION):
            missed.append("max")
        if max(self.p95("roll"), self.p95("pitch")) > TARGETS["roll_p95_deg"]:
            missed.append("roll/pitch")
        if self.convergence_s > TARGETS["convergence_s"]:
            missed.append("convergence")
        if self.coverage is None or not self.coverage.meets_targets():
            missed.append("σ")
        return missed


def run_member(
    population_seed: int, index: int, sea: int, config: LruConfig, duration_s: float
) -> PopulationRun:
    """Simulate and replay platform ``index`` in ``SEAS[sea]``."""
    from .cases import replay_and_score

    generated = random_platform(population_seed, index)
    base = dict(index=index, sea=sea, kind=generated.kind, parameters=generated.parameters,
                run_seed=generated.run_seed(sea))
    label = f"{generated.name} sea {sea}"
    try:
        scenario = scenario_from_dict(generated.scenario(sea, duration_s), label)
        run = simulate(scenario, duration_s, seed=generated.run_seed(sea))
        scored = replay_and_score(run, config, label)
    except Exception as err:  # noqa: BLE001 - one broken run is reported, the others go on
        return PopulationRun(**base, failure=f"{type(err).__name__}: {err}")
    return PopulationRun(**base, errors=scored["errors"], coverage=scored["coverage"],
                         claimed=scored["claimed"], laser_update_ms=scored["laser_update_ms"])


def _run_job(job: tuple[int, int, int, str, float]) -> PopulationRun:
    from ..config import config_from_toml

    population_seed, index, sea, config_toml, duration_s = job
    return run_member(population_seed, index, sea, config_from_toml(config_toml), duration_s)


def run_population(
    config: LruConfig,
    count: int,
    population_seed: int,
    duration_s: float,
    seas: int = len(SEAS),
    workers: int = 2,
) -> list[PopulationRun]:
    """Platforms 0 … count−1 × the first ``seas`` seas, in ``workers`` processes (ordered by
    platform, then sea)."""
    from ..config import config_to_toml
    from .cases import _single_threaded_worker

    if count < 1:
        raise ValueError("the population needs at least one platform")
    if not 1 <= seas <= len(SEAS):
        raise ValueError(f"seas must be 1…{len(SEAS)}")
    toml = config_to_toml(config)
    jobs = [(population_seed, i, k, toml, duration_s) for i in range(count) for k in range(seas)]
    if workers <= 1:
        return [_run_job(j) for j in jobs]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=workers, initializer=_single_threaded_worker) as pool:
        return list(pool.map(_run_job, jobs))


def worst_run(runs: list[PopulationRun]) -> PopulationRun:
    """The run with the largest translation p95 (a failed run is worse than any)."""
    return max(runs, key=lambda r: (r.failed, r.translation_p95))


# --- report ---------------------------------------------------------------------------------


def _fmt(value: float, scale: float, digits: int) -> str:
    if math.isnan(value):
        return "–"  # nothing to take it over: e.g. an axis no output claims measured
    return "failed" if not math.isfinite(value) else f"{scale * value:.{digits}f}"


def distribution_table(runs: list[PopulationRun]) -> str:
    """Markdown: per axis the median and worst over runs of the p95 and the max |error|, and
    the normalised-error coverage (median and worst over runs)."""
    from .report import TARGETS

    lines = [
        "| axis | p95 median | p95 worst | max median | max worst | within ±2σ % median / "
        "worst | within ±3σ % median / worst |",
        "|---|---|---|---|---|---|---|",
    ]
    for axis in AXES:
        unit, scale, digits = ("cm", 100.0, 2) if axis in TRANSLATION else ("°", 1.0, 3)
        p95 = np.array([r.p95(axis) for r in runs])
        mx = np.array([r.max(axis) for r in runs])
        cover = []
        for bound in NORMALISED_BOUNDS:
            w = np.array([r.within(bound, axis) for r in runs])
            cover.append(f"{100 * np.median(w):.1f} / {100 * w.min():.1f}")
        lines.append(
            f"| {axis} {unit} | {_fmt(np.median(p95), scale, digits)} | "
            f"{_fmt(p95.max(), scale, digits)} | {_fmt(np.median(mx), scale, digits)} | "
            f"{_fmt(mx.max(), scale, digits)} | {cover[0]} | {cover[1]} |"
        )
    conv = np.array([r.convergence_s for r in runs])
    conv_text = "never" if not math.isfinite(conv.max()) else f"{conv.max():.2f} s"
    lines += [
        "",
        f"Convergence (position error < 2 cm for 2 s): median "
        f"{'never' if not math.isfinite(np.median(conv)) else f'{np.median(conv):.2f} s'}, "
        f"worst {conv_text}; {int(np.sum(conv <= TARGETS['convergence_s']))} of {len(runs)} "
        f"runs within {TARGETS['convergence_s']:g} s.{_late_axes(runs)}",
        "",
        *_claimed_lines(runs),
    ]
    return "\n".join(lines)


def _late_axes(runs: list[PopulationRun]) -> str:
    """Which translation held up the runs that converge later than the target."""
    from .report import TARGETS

    late = [r for r in runs if not r.failed and r.convergence_s > TARGETS["convergence_s"]]
    if not late:
        return ""
    counts = {a: sum(r.convergence_axis == a for r in late) for a in TRANSLATION}
    held = ", ".join(f"{a} {n}" for a, n in counts.items() if n)
    return f" The {len(late)} later ones are held up by {held}."


def _claimed_lines(runs: list[PopulationRun]) -> list[str]:
    """What the outputs claim measured (issue 11: "heave not measured" rather than a confident
    number): the error where an axis is not flagged, and how often heave is flagged."""
    from .report import TARGETS

    scored = [r for r in runs if r.claimed is not None]
    if not scored:
        return []

    def worst(axis: str) -> float:
        values = np.array([r.claimed_p95(axis) for r in scored])
        return float(np.nanmax(values)) if np.isfinite(values).any() else math.nan

    translation = " / ".join(_fmt(worst(a), 100, 2) for a in TRANSLATION)
    rotation = " / ".join(_fmt(worst(a), 1, 3) for a in ROTATION)
    flagged = np.array([r.flagged("z") for r in scored])
    bound = TARGETS["translation_max_m"]
    lost = [r for r in scored if r.p95("z") > bound]
    said = sum(r.flagged("z") > 0.5 for r in lost)
    return [
        f"Where the output claims an axis measured (not flagged): worst p95 x / y / z "
        f"{translation} cm, roll / pitch / yaw {rotation} °.",
        f"Heave flagged unmeasured: median {100 * np.median(flagged):.1f} %, most "
        f"{100 * flagged.max():.1f} % of a run's outputs. Of the {len(lost)} runs whose heave "
        f"p95 exceeds {100 * bound:g} cm, {said} flag it on more than half their outputs.",
    ]


def runs_table(runs: list[PopulationRun]) -> str:
    """Markdown: one row per run."""
    lines = [
        "| platform | kind | sea | x / y / z p95 cm | x / y / z max cm | roll / pitch / yaw "
        "p95 ° | conv s (axis) | worst ±2σ % | z flagged % / claimed p95 cm | missed |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        if r.failed:
            lines.append(f"| {r.index} | {r.kind} | {r.sea} | failed: {r.failure} | | | | | | "
                         "failed |")
            continue
        p95 = " / ".join(_fmt(r.p95(a), 100, 2) for a in TRANSLATION)
        mx = " / ".join(_fmt(r.max(a), 100, 2) for a in TRANSLATION)
        ang = " / ".join(_fmt(r.p95(a), 1, 3) for a in ROTATION)
        conv = "never" if not math.isfinite(r.convergence_s) else f"{r.convergence_s:.2f}"
        if r.convergence_axis is not None:
            conv += f" ({r.convergence_axis})"
        worst2 = min(r.within(2.0, a) for a in AXES)
        heave = f"{100 * r.flagged('z'):.1f} / {_fmt(r.claimed_p95('z'), 100, 2)}"
        lines.append(
            f"| {r.index} | {r.kind} | {r.sea} | {p95} | {mx} | {ang} | {conv} | "
            f"{100 * worst2:.1f} | {heave} | {', '.join(r.missed()) or '–'} |"
        )
    return "\n".join(lines)


def population_summary(
    runs: list[PopulationRun], population_seed: int, duration_s: float,
    files_dir: Path | None = None,
) -> str:
    """The headline: counts, the distribution table and the worst platform's parameters with
    the command that reruns it."""
    platforms = len({r.index for r in runs})
    seas = len({r.sea for r in runs})
    failed = sum(r.failed for r in runs)
    met = sum(not r.missed() for r in runs)
    worst = worst_run(runs)
    kinds = {k: len({r.index for r in runs if r.kind == k}) for k in ("jacket", "wind_turbine")}
    lines = [
        f"Population seed {population_seed}: {platforms} platforms ({kinds['jacket']} jacket, "
        f"{kinds['wind_turbine']} wind turbine) × {seas} seas "
        f"({', '.join(SEAS[k].name for k in range(seas))}), {duration_s:g} s each: "
        f"{len(runs)} runs, {failed} failed, {met} meet every target.",
        "",
        distribution_table(runs),
        "",
        f"Worst run (largest translation p95): platform {worst.index} ({worst.kind}), sea "
        f"{worst.sea}, " + (f"failed: {worst.failure}" if worst.failed else
                            f"p95 {100 * worst.translation_p95:.2f} cm") + ".",
        f"Its parameters: {worst.parameters}",
    ]
    if files_dir is not None:
        name = random_platform(population_seed, worst.index).name
        lines.append(
            f"Rerun it: `lru simulate --scenario {files_dir / f'{name}_sea{worst.sea}.toml'} "
            f"--seed {worst.run_seed} --duration {duration_s:g} --out worst.sqlite` "
            f"(every platform's files are in {files_dir})."
        )
    targets = ", ".join(f"±{b:g}σ ≥ {100 * f:g} %" for b, f in COVERAGE_TARGETS.items())
    lines += [
        "",
        "Targets (issue 11, for the worst run): translation p95 ≤ 2 cm and max ≤ 5 cm, "
        f"roll/pitch p95 ≤ 0.1°, converged within 1 s; normalised error {targets}.",
    ]
    return "\n".join(lines)


def write_platform_files(
    population_seed: int, count: int, folder: Path, duration_s: float
) -> Path:
    """Every platform's TOML files (platform + one scenario per sea) into ``folder``."""
    for i in range(count):
        random_platform(population_seed, i).write(folder, duration_s)
    return folder
