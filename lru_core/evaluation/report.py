"""Tables, box plots (like thesis figs. 6.4, 6.7 and 6.12) and the markdown report."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np

from .cases import CaseResult
from .metrics import AXES

TARGETS = {
    "translation_p95_m": 0.02,
    "translation_max_m": 0.05,
    "roll_p95_deg": 0.1,
    "jump_m": 0.05,
    "convergence_s": 1.0,
    "laser_median_ms": 1.0,
    "laser_p99_ms": 3.0,
}
"""The figures issue 3 asks for (the thesis's table 2.2 asks 5 cm and 0.1°)."""

FIGURES = {
    "simulation": ("fig_6_4_simulation.png", "Simulated vessel motions (cf. thesis fig. 6.4)"),
    "sled": ("fig_6_7_sled.png", "Sled motions of table 6.2 (cf. thesis fig. 6.7)"),
    "person": ("fig_6_12_person.png", "With a person on the platform (cf. thesis fig. 6.12)"),
    "occlusion": ("fig_occlusion.png", "Occlusions and measured ship motion"),
    "generality": ("fig_generality.png", "Unseen platform, sea, range errors and mounts"),
}


def missed_targets(r: CaseResult) -> list[str]:
    """The issue-3 targets this result misses (empty: all met)."""
    a = r.errors.axes
    missed = []
    if any(a[k].p95 > TARGETS["translation_p95_m"] for k in ("x", "y", "z")):
        missed.append("p95")
    if any(a[k].max > TARGETS["translation_max_m"] for k in ("x", "y", "z")):
        missed.append("max")
    if a["roll"].p95 > TARGETS["roll_p95_deg"]:
        missed.append("roll")
    if r.errors.max_jump_m > TARGETS["jump_m"]:
        missed.append("jump")
    if r.errors.convergence_time_s > TARGETS["convergence_s"]:
        missed.append("convergence")
    return missed


def meets_targets(r: CaseResult) -> bool:
    return not missed_targets(r)


def results_table(results: list[CaseResult]) -> str:
    """Markdown table: |error| after 3 s in cm (median / p95 / max) and degrees (p95)."""
    head = (
        "| case | config | x cm med/p95/max | y cm med/p95/max | z cm med/p95/max | "
        "roll ° p95 | pitch ° p95 | yaw ° p95 | jump cm | conv s | laser ms med/p99/max | "
        "targets |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    rows = [head]
    for r in results:
        a = r.errors.axes

        def cm(k: str) -> str:
            return f"{100 * a[k].median:.2f} / {100 * a[k].p95:.2f} / {100 * a[k].max:.2f}"

        lu = r.laser_update_ms
        conv = r.errors.convergence_time_s
        conv_s = "never" if conv == float("inf") else f"{conv:.2f}"
        rows.append(
            f"| {r.case.name} | {r.config_name} | {cm('x')} | {cm('y')} | {cm('z')} | "
            f"{a['roll'].p95:.3f} | {a['pitch'].p95:.3f} | {a['yaw'].p95:.3f} | "
            f"{100 * r.errors.max_jump_m:.2f} | {conv_s} | "
            f"{np.median(lu):.2f} / {np.percentile(lu, 99):.2f} / {lu.max():.2f} | "
            f"{'met' if meets_targets(r) else 'missed'} |"
        )
    return "\n".join(rows)


def normalised_table(results: list[CaseResult]) -> str:
    """Markdown table: per axis, the % of outputs with |error| / σ within 2 and within 3
    (targets ≥ 95 % and ≥ 99.5 %; σ from each output's own covariance), and the % of outputs
    with heave flagged unmeasured with heave's p95 over the others (what the output claims)."""
    head = (
        "| case | config | within ±2σ % x / y / z / roll / pitch / yaw | "
        "within ±3σ % x / y / z / roll / pitch / yaw | honest | recoveries | "
        "z flagged % / claimed p95 cm |\n"
        "|---|---|---|---|---|---|---|"
    )
    rows = [head]
    for r in results:
        if r.coverage is None:
            continue
        w = r.coverage.within

        def pct(bound: float) -> str:
            return " / ".join(f"{100 * w[bound][a]:.1f}" for a in AXES)

        rows.append(
            f"| {r.case.name} | {r.config_name} | {pct(2.0)} | {pct(3.0)} | "
            f"{'yes' if r.coverage.meets_targets() else 'no'} | {r.recoveries} | "
            f"{_claimed_heave(r)} |"
        )
    return "\n".join(rows)


def _claimed_heave(r: CaseResult) -> str:
    if r.claimed is None:
        return "–"
    p95 = r.claimed.p95["z"]
    return (f"{100 * r.claimed.flagged['z']:.1f} / "
            f"{'–' if math.isnan(p95) else f'{100 * p95:.2f}'}")


def pattern_table(results: list[CaseResult]) -> str:
    """Markdown table over the error-pattern variants of each case: how many meet every
    target, and the per-axis translation p95 (mean and worst over the patterns)."""
    head = (
        "| case | patterns met | x p95 cm mean / max | y p95 cm mean / max | "
        "z p95 cm mean / max | yaw p95 ° mean | missed |\n|---|---|---|---|---|---|---|"
    )
    rows = [head]
    families = list(dict.fromkeys(r.case.variant_of for r in results if r.case.variant_of))
    for family in families:
        group = [r for r in results if r.case.variant_of == family]
        p95 = {k: np.array([r.errors.axes[k].p95 for r in group]) for k in ("x", "y", "z", "yaw")}

        def cm(k: str) -> str:
            return f"{100 * p95[k].mean():.2f} / {100 * p95[k].max():.2f}"

        met = sum(meets_targets(r) for r in group)
        misses = Counter(m for r in group for m in missed_targets(r))
        why = ", ".join(f"{m} ×{n}" for m, n in misses.items()) or "–"
        rows.append(
            f"| {family} | {met} / {len(group)} | {cm('x')} | {cm('y')} | {cm('z')} | "
            f"{p95['yaw'].mean():.3f} | {why} |"
        )
    return "\n".join(rows)


def timing_summary(results: list[CaseResult], config_name: str) -> str:
    lu = np.concatenate([r.laser_update_ms for r in results if r.config_name == config_name])
    rtf = [r.real_time_factor for r in results if r.config_name == config_name]
    return (
        f"{config_name}: laser update median {np.median(lu):.3f} ms, p99 "
        f"{np.percentile(lu, 99):.3f} ms, max {lu.max():.3f} ms over {lu.size} updates; "
        f"replay {min(rtf):.1f}–{max(rtf):.1f}x real time"
    )


def box_plots(results: list[CaseResult], out_dir: Path) -> list[Path]:
    """One PNG per case group: |error| of x, y, z per case and configuration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for group, (filename, title) in FIGURES.items():
        members = [r for r in results if r.case.group == group]
        if not members:
            continue
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), sharey=True)
        for ax, axis in zip(axes, ("x", "y", "z")):
            data = [100 * r.errors.abs_errors[axis] for r in members]
            labels = [f"{r.case.name}\n{r.config_name}" for r in members]
            ax.boxplot(data, showfliers=False, whis=(0, 100))
            ax.set_xticks(range(1, len(labels) + 1), labels, rotation=70, fontsize=7)
            ax.set_title(f"|error| {axis}")
            ax.axhline(100 * TARGETS["translation_p95_m"], color="g", ls="--", lw=0.8)
            ax.axhline(5.0, color="r", ls=":", lw=0.8)
            ax.grid(axis="y", alpha=0.3)
        axes[0].set_ylabel("absolute error after 3 s [cm] (whiskers: min–max)")
        fig.suptitle(title)
        fig.tight_layout()
        path = out_dir / filename
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def markdown_report(
    results: list[CaseResult],
    figures: list[Path],
    command: str,
    duration_s: float,
    seed: int,
    variants: list[CaseResult] | None = None,
) -> str:
    configs = sorted({r.config_name for r in results}, key=lambda c: c != "ours")
    robustness = [
        "Each case again with other fixed systematic range-error patterns of both scanners "
        "(ours):",
        "",
        pattern_table(variants),
        "",
    ] if variants else []
    lines = [
        "# LRU evaluation",
        "",
        f"Command: `{command}` (each case {duration_s:g} s simulated, seed {seed}; errors after "
        "a 3 s convergence window, against truth re-referenced to the pipeline's reference "
        "instant).",
        "",
        results_table(results),
        "",
        *robustness,
        "Normalised error |error| / σ (σ from the output's own covariance) per axis: % of the "
        "outputs within ±2σ and ±3σ (targets ≥ 95 % and ≥ 99.5 %):",
        "",
        normalised_table(results),
        "",
        "Compute time per laser update (preprocess, landmarks, association, matching, filter "
        "update), this machine:",
        "",
        *[f"- {timing_summary(results, c)}" for c in configs],
        "",
        "Targets (issue 3): translation p95 ≤ 2 cm and max ≤ 5 cm per axis, roll p95 ≤ 0.1°, "
        "no jump over 5 cm, converged within 1 s; laser update median ≤ 1 ms, p99 ≤ 3 ms.",
        "",
        *[f"![{p.stem}]({p.name})" for p in figures],
        "",
    ]
    return "\n".join(lines)
