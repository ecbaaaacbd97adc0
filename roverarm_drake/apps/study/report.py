"""What a sweep writes from its stored rows: ``summary.csv``, ``summary.md`` and the plots.

Per variant: the success rate with its 95 % Wilson interval (``scipy.stats``),
the median and 95th percentile of the time to target over the runs that
reached, and the failure kinds with their counts; with obstacles, the collisions and
the smallest signed distance, beside NEO's reported success rate. Plots: the success rate
against each varied (or generated) parameter, binned, and a paired scatter of
the time to target of two variants.
"""

from __future__ import annotations

import csv
import os
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import binomtest

from roverarm_drake.apps.study.runner import failure_kind
from roverarm_drake.apps.study.spec import SweepSpec
from roverarm_drake.run.output_set import replace_atomically, write_text_atomically
from roverarm_drake.scenario.safe_yaml import read_text_file

CSV_NAME = "summary.csv"
MARKDOWN_NAME = "summary.md"
PARAMETERS_PLOT = "success_by_parameter.png"
PAIRED_PLOT = "paired_time_to_target.png"
#: Bins of a numeric parameter with more distinct values than this.
BINS = 6


@dataclass(frozen=True)
class VariantSummary:
    """The success statistics of one variant.

    Attributes:
        variant: its name.
        runs: stored runs.
        successes: runs that completed with every active task within tolerance.
        wilson: the 95 % Wilson interval of the success rate.
        median_time: median time to target of the successes (s), None without any.
        p95_time: 95th percentile of the same (s).
        failures: failure kind (without times and numbers) -> count, most frequent first.
        untimed: successes without a time to target (their last logged sample is outside the tolerance,
            the end inside it): counted as successes, left out of the times.
    """

    variant: str
    runs: int
    successes: int
    wilson: tuple[float, float]
    median_time: float | None
    p95_time: float | None
    failures: dict[str, int]
    untimed: int = 0

    @property
    def rate(self) -> float:
        """Successes over runs (0 without runs)."""
        return self.successes / self.runs if self.runs else 0.0


#: What the report sets the controller's compute time per control step beside (s): NEO's reported solve time
#: and the period of Holistic's 40 Hz control loop.
NEO_CONTROL_STEP = 9.8e-3
HOLISTIC_CONTROL_PERIOD = 1.0 / 40.0


@dataclass(frozen=True)
class VariantMetrics:
    """The further measures of one variant's stored runs (each None where no run has it).

    Attributes:
        variant: its name.
        runs: its stored runs.
        strict_successes: runs within the spec's ``strict_tolerance`` at the end (None without one).
        strict_wilson: its 95 % Wilson interval.
        median_strict_time: median time to target at the strict tolerance of those runs (s).
        limited_runs: runs with joint position limits; ``violating_runs``: those with a logged sample past one.
        median_base_path: median length of P's path over the runs that reached (m).
        median_min_manipulability: median over the runs of each run's smallest arm manipulability (m^2).
        step_median, step_p99: medians over the runs of each run's median and 99th percentile of the
            controller's compute time per control step (s).
        early_ends: how the sweep's rules ended runs (``held``, ``no progress``, ``stalled``) -> count.
    """

    variant: str
    runs: int
    strict_successes: int | None
    strict_wilson: tuple[float, float] | None
    median_strict_time: float | None
    limited_runs: int
    violating_runs: int
    median_base_path: float | None
    median_min_manipulability: float | None
    step_median: float | None
    step_p99: float | None
    early_ends: dict[str, int]


def _median_of(values: list[object]) -> float | None:
    numbers = [float(v) for v in values if isinstance(v, int | float) and np.isfinite(v)]
    return float(np.median(numbers)) if numbers else None


def variant_metrics(spec: SweepSpec, rows: list[dict]) -> list[VariantMetrics]:
    """One :class:`VariantMetrics` per variant of ``spec``, in spec order, over the spec's samples."""
    metrics = []
    for variant in spec.variants:
        mine = [r for r in rows if r["variant"] == variant and r["sample"] < spec.num_samples]
        strict = None if spec.strict_tolerance is None else sum(bool(r.get("strict_success")) for r in mine)
        limited = [r for r in mine if r.get("joint_limit_violations") is not None]
        metrics.append(
            VariantMetrics(
                variant=variant,
                runs=len(mine),
                strict_successes=strict,
                strict_wilson=None if strict is None else wilson_interval(strict, len(mine)),
                median_strict_time=_median_of([r.get("strict_time_to_target") for r in mine]),
                limited_runs=len(limited),
                violating_runs=sum(1 for r in limited if r["joint_limit_violations"] > 0),
                median_base_path=_median_of([r.get("base_path_length") for r in mine if r["success"]]),
                median_min_manipulability=_median_of([r.get("min_manipulability") for r in mine]),
                step_median=_median_of([r.get("control_step_median") for r in mine]),
                step_p99=_median_of([r.get("control_step_p99") for r in mine]),
                early_ends=dict(Counter(r["early_end"] for r in mine if r.get("early_end")).most_common()),
            )
        )
    return metrics


def _milliseconds(value: float | None) -> str:
    return "n/a" if value is None else f"{value * 1e3:.2f}"


def metrics_table(spec: SweepSpec, metrics: list[VariantMetrics]) -> str:
    """The further measures per variant in markdown, and a line on what they mean."""
    strict = spec.strict_tolerance is not None
    head = "| variant |"
    rule = "|---|"
    if strict:
        head += f" within {spec.strict_tolerance:g} (95 % Wilson) | median time to {spec.strict_tolerance:g} (s) |"
        rule += "---|---|"
    head += (
        " runs past a joint limit | median base path, reached (m) | median smallest manipulability (m^2) "
        "| control step, median (ms) | control step, 99th pct. (ms) | ended early |"
    )
    rule += "---|---|---|---|---|---|"
    lines = [head, rule]
    for m in metrics:
        line = f"| {m.variant} |"
        if strict:
            low, high = m.strict_wilson or (0.0, 1.0)
            rate = m.strict_successes / m.runs if m.runs else 0.0
            line += (
                f" {m.strict_successes} of {m.runs}: {rate:.1%} ({low:.1%}-{high:.1%}) "
                f"| {_seconds(m.median_strict_time)} |"
            )
        violations = f"{m.violating_runs} of {m.limited_runs}" if m.limited_runs else "no limits"
        path = "n/a" if m.median_base_path is None else f"{m.median_base_path:.2f}"
        manipulability = "n/a" if m.median_min_manipulability is None else f"{m.median_min_manipulability:.2g}"
        ends = "; ".join(f"{kind}: {count}" for kind, count in m.early_ends.items()) or "none"
        line += (
            f" {violations} | {path} | {manipulability} | {_milliseconds(m.step_median)} "
            f"| {_milliseconds(m.step_p99)} | {ends} |"
        )
        lines.append(line)
    lines += [
        "",
        "Control step: one evaluation of the controller's command at a logged state of the run (the solve, the "
        "drive's controls, the limits), timed after the run on its worker; medians over the runs of each run's "
        f"median and 99th percentile, beside NEO's {NEO_CONTROL_STEP * 1e3:.1f} ms and the "
        f"{HOLISTIC_CONTROL_PERIOD * 1e3:.0f} ms period of Holistic's 40 Hz loop. Manipulability: "
        "sqrt(det(J_a J_a^T)) of an arm of two links or more. Ended early: held (within the smallest tolerance for "
        "hold_time after the motion), no progress, stalled (the spec's rules).",
    ]
    return "\n".join(lines) + "\n"


#: NEO's reported success rate (Haviland and Corke 2021) and its problems: another benchmark, not a sweep's
#: tasks; the obstacle table sets it beside each success rate as a reference only.
NEO_SUCCESS_RATE = 0.742
NEO_PROBLEMS = 198


@dataclass(frozen=True)
class ObstacleSummary:
    """The obstacle measures of one variant's stored runs.

    Attributes:
        variant: its name.
        runs: its stored runs; ``successes``, ``wilson``: as in :class:`VariantSummary`.
        collisions: runs of failure kind ``collision`` (a signed distance below zero).
        min_signed_distance: the smallest signed distance of any of its runs (m; below zero: the deepest
            overlap), None without a run that logged one.
        median_min_signed_distance: the median over its runs of each run's smallest (m).
    """

    variant: str
    runs: int
    successes: int
    wilson: tuple[float, float]
    collisions: int
    min_signed_distance: float | None
    median_min_signed_distance: float | None


def obstacle_summaries(spec: SweepSpec, rows: list[dict]) -> list[ObstacleSummary] | None:
    """One :class:`ObstacleSummary` per variant, in spec order, over the spec's samples; None when no run
    logged a signed distance (a study without obstacles)."""
    mine = [r for r in rows if r["sample"] < spec.num_samples]
    if not any(r.get("min_signed_distance") is not None for r in mine):
        return None
    summaries = []
    for variant in spec.variants:
        runs = [r for r in mine if r["variant"] == variant]
        distances = [float(r["min_signed_distance"]) for r in runs if r.get("min_signed_distance") is not None]
        successes = sum(bool(r["success"]) for r in runs)
        summaries.append(
            ObstacleSummary(
                variant=variant,
                runs=len(runs),
                successes=successes,
                wilson=wilson_interval(successes, len(runs)),
                collisions=sum(1 for r in runs if r["failure_kind"] == "collision"),
                min_signed_distance=min(distances) if distances else None,
                median_min_signed_distance=_median_of(distances),
            )
        )
    return summaries


def _metres(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.4f}"


def obstacle_table(summaries: list[ObstacleSummary]) -> str:
    """The obstacle measures per variant in markdown, NEO's success rate beside each, and a line on them."""
    lines = [
        "| variant | success rate (95 % Wilson) | NEO, reference only | collisions "
        "| smallest signed distance (m) | median smallest signed distance (m) |",
        "|---|---|---|---|---|---|",
    ]
    for s in summaries:
        rate = s.successes / s.runs if s.runs else 0.0
        lines.append(
            f"| {s.variant} | {s.successes} of {s.runs}: {rate:.1%} ({s.wilson[0]:.1%}-{s.wilson[1]:.1%}) "
            f"| {NEO_SUCCESS_RATE:.1%} | {s.collisions} of {s.runs} | {_metres(s.min_signed_distance)} "
            f"| {_metres(s.median_min_signed_distance)} |"
        )
    lines += [
        "",
        "Signed distance: the smallest logged distance between the robot's collision primitives and any obstacle "
        "over a run (below zero: a collision, the run's failure kind). NEO: the success rate Haviland and Corke "
        f"(2021) report on {NEO_PROBLEMS} problems of another benchmark, not these tasks: a reference only, "
        "no comparison.",
    ]
    return "\n".join(lines) + "\n"


def wilson_interval(successes: int, runs: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of ``successes`` in ``runs`` ((0, 1) without runs)."""
    if runs == 0:
        return 0.0, 1.0
    interval = binomtest(successes, runs).proportion_ci(confidence_level=confidence, method="wilson")
    return float(interval.low), float(interval.high)


def _time(row: dict) -> float | None:
    """A row's time to target (s), None when it has none (a finite number or nothing)."""
    value = row.get("time_to_target")
    return float(value) if isinstance(value, int | float) and np.isfinite(value) else None


def summarize_variants(spec: SweepSpec, rows: list[dict]) -> list[VariantSummary]:
    """One :class:`VariantSummary` per variant of ``spec``, in spec order, over the spec's samples."""
    summaries = []
    for variant in spec.variants:
        mine = [r for r in rows if r["variant"] == variant and r["sample"] < spec.num_samples]
        times = np.array([_time(r) for r in mine if r["success"] and _time(r) is not None], float)
        successes = sum(r["success"] for r in mine)
        failures = Counter(failure_kind(r["failure_kind"] or "") for r in mine if not r["success"])
        summaries.append(
            VariantSummary(
                variant=variant,
                runs=len(mine),
                successes=successes,
                wilson=wilson_interval(successes, len(mine)),
                median_time=float(np.median(times)) if times.size else None,
                p95_time=float(np.percentile(times, 95)) if times.size else None,
                failures=dict(failures.most_common()),
                untimed=successes - times.size,
            )
        )
    return summaries


def _seconds(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"


def _failures(failures: dict[str, int]) -> str:
    return "; ".join(f"{kind}: {count}" for kind, count in failures.items()) or "none"


def write_csv(
    summaries: list[VariantSummary],
    path: Path,
    planned: int,
    partial: bool = False,
    metrics: list[VariantMetrics] | None = None,
    obstacles: list[ObstacleSummary] | None = None,
) -> Path:
    """``summary.csv``: one row per variant (rates as fractions, times in s), with the runs ``planned`` for
    each variant, whether the summary is ``partial`` (a stopped sweep, or one that lost runs), the
    further measures of ``metrics`` (:func:`variant_metrics`; m, m^2, s) and, with ``obstacles``
    (:func:`obstacle_summaries`), the collisions and signed distances (m)."""
    replace_atomically(path, lambda stream: _write_csv_rows(summaries, stream, planned, partial, metrics, obstacles))
    return path


_METRIC_COLUMNS = (
    "strict_successes",
    "strict_wilson_low",
    "strict_wilson_high",
    "median_strict_time_to_target",
    "runs_with_joint_limits",
    "runs_past_a_joint_limit",
    "median_base_path_length",
    "median_min_manipulability",
    "control_step_median",
    "control_step_p99",
)


def _metric_cells(m: VariantMetrics) -> list[str]:
    def cell(value: float | None) -> str:
        return "" if value is None else f"{value:.6g}"

    wilson = m.strict_wilson or (None, None)
    return [
        "" if m.strict_successes is None else str(m.strict_successes),
        cell(wilson[0]),
        cell(wilson[1]),
        cell(m.median_strict_time),
        str(m.limited_runs),
        str(m.violating_runs),
        cell(m.median_base_path),
        cell(m.median_min_manipulability),
        cell(m.step_median),
        cell(m.step_p99),
    ]


_OBSTACLE_COLUMNS = ("collisions", "min_signed_distance", "median_min_signed_distance")


def _obstacle_cells(o: ObstacleSummary) -> list[str]:
    return [str(o.collisions)] + [
        "" if v is None else f"{v:.6g}" for v in (o.min_signed_distance, o.median_min_signed_distance)
    ]


def _write_csv_rows(
    summaries: list[VariantSummary], stream, planned: int, partial: bool, metrics=None, obstacles=None
) -> None:
    writer = csv.writer(stream)
    writer.writerow(
        [
            "variant",
            "runs",
            "successes",
            "success_rate",
            "wilson_low",
            "wilson_high",
            "median_time_to_target",
            "p95_time_to_target",
            "successes_without_time",
            "failures",
            "planned_runs",
            "partial",
            *(_METRIC_COLUMNS if metrics is not None else ()),
            *(_OBSTACLE_COLUMNS if obstacles is not None else ()),
        ]
    )
    by_variant = {m.variant: m for m in metrics or []}
    obstacles_of = {o.variant: o for o in obstacles or []}
    for s in summaries:
        writer.writerow(
            [s.variant, s.runs, s.successes, f"{s.rate:.6f}", f"{s.wilson[0]:.6f}", f"{s.wilson[1]:.6f}"]
            + ["" if t is None else f"{t:.6f}" for t in (s.median_time, s.p95_time)]
            + [s.untimed, _failures(s.failures), planned, "true" if partial else "false"]
            + (_metric_cells(by_variant[s.variant]) if metrics is not None else [])
            + (_obstacle_cells(obstacles_of[s.variant]) if obstacles is not None else [])
        )


def markdown_table(summaries: list[VariantSummary]) -> str:
    """The per-variant table in markdown."""
    lines = [
        "| variant | runs | reached | success rate (95 % Wilson) | median time to target (s) "
        "| 95th pct. time to target (s) | failures |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        lines.append(
            f"| {s.variant} | {s.runs} | {s.successes} | {s.rate:.1%} ({s.wilson[0]:.1%}-{s.wilson[1]:.1%}) "
            f"| {_seconds(s.median_time)} | {_seconds(s.p95_time)} | {_failures(s.failures)} |"
        )
    return "\n".join(lines) + "\n"


def _numeric(values: list[object]) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


#: The unit of a varied or generated parameter, by the last part of its dotted path (SI, as the scenario
#: format has them; "count" for a number of things). A parameter not listed here shows "SI units".
PARAMETER_UNITS = {
    **dict.fromkeys(
        ("rover_length", "link_lengths", "end_effector_distance", "end_effector_target", "axle_offset"), "m"
    ),
    **dict.fromkeys(("track_width", "wheel_radius", "arm_height"), "m"),
    **dict.fromkeys(("heading_offset", "max_steering_angle", "joint_lower", "joint_upper", "elbow_offsets"), "rad"),
    **dict.fromkeys(("duration", "simulation_duration", "log_period", "sample_period", "position_horizon"), "s"),
    **dict.fromkeys(("start_time", "motion_duration", "max_step_size"), "s"),
    "max_speed": "m/s",
    **dict.fromkeys(("max_yaw_rate", "max_wheel_speed", "max_joint_rates"), "rad/s"),
    **dict.fromkeys(("feedback_gains", "feedback_gain"), "1/s"),
    **dict.fromkeys(("rover_rates", "arm_rates", "nonholonomic", "end_effector", "extra_tasks"), "weight, 1"),
    **dict.fromkeys(("num_links", "max_steps"), "count"),
    "accuracy": "relative, 1",
}


def parameter_label(name: str, values: list[object]) -> str:
    """The axis label of parameter ``name``: the name, with its unit when its values are numbers."""
    if not _numeric(values):
        return name
    return f"{name} ({PARAMETER_UNITS.get(name.rsplit('.', 1)[-1], 'SI units')})"


def _number(value: float) -> str:
    return f"{value:.3g}".replace("-", "\u2212")  # a minus sign, not a hyphen, between two numbers


def _bins(values: list[object]) -> tuple[list[str], list[int]]:
    """Labels and the bin of each value: categories as they are; numbers in up to :data:`BINS` equal ranges
    (labelled ``low to high`` on two lines), or as they are when there are at most that many."""
    numeric = _numeric(values)
    distinct = sorted(set(values)) if numeric else sorted(set(map(str, values)))
    if not numeric or len(distinct) <= BINS:
        labels = [_number(v) if numeric else str(v) for v in distinct]
        return labels, [distinct.index(v if numeric else str(v)) for v in values]
    edges = np.linspace(min(values), max(values), BINS + 1)
    index = np.clip(np.digitize(values, edges[1:-1]), 0, BINS - 1)
    labels = [f"{_number(edges[k])} to\n{_number(edges[k + 1])}" for k in range(BINS)]
    return labels, [int(k) for k in index]


def plotted_parameters(rows: list[dict]) -> list[str]:
    """The parameters with a scalar value in every row and more than one value: what the success is binned by."""
    if not rows:
        return []
    names = list(rows[0]["parameters"])
    scalar = [n for n in names if all(not isinstance(r["parameters"].get(n), list | dict) for r in rows)]
    return [n for n in scalar if len({str(r["parameters"].get(n)) for r in rows}) > 1]


def _runs_of_filled_bins(counts: list[int]) -> list[list[int]]:
    """The bins with runs, cut where a bin has none: each piece is drawn as one line, none across a gap."""
    pieces: list[list[int]] = [[]]
    for k, count in enumerate(counts):
        if count:
            pieces[-1].append(k)
        elif pieces[-1]:
            pieces.append([])
    return [piece for piece in pieces if piece]


def success_by_parameter_figure(spec: SweepSpec, rows: list[dict]):
    """The figure of :func:`plot_success_by_parameter` (a matplotlib ``Figure``), None if no parameter varies.

    One panel per parameter: the success rate of each variant per bin, with its 95 % Wilson interval,
    and the runs of the bin under its label. Numbers are joined bin to bin by a line that stops at a
    bin without runs; categories are not joined.
    """
    names = plotted_parameters(rows)
    if not names:
        return None
    # Local import: matplotlib is only needed for the plots.
    from matplotlib.figure import Figure

    figure = Figure(figsize=(4.4 * len(names), 3.9))
    axes = figure.subplots(1, len(names), squeeze=False)[0]
    for axis, name in zip(axes, names, strict=True):
        values = [r["parameters"].get(name) for r in rows]
        labels, bins = _bins(values)
        numeric = _numeric(values)
        counts = [0] * len(labels)
        for offset, variant in enumerate(spec.variants):
            x0 = (offset - (len(spec.variants) - 1) / 2) * 0.12
            mine = [
                [r for r, b in zip(rows, bins, strict=True) if b == k and r["variant"] == variant]
                for k in range(len(labels))
            ]
            counts = [max(c, len(m)) for c, m in zip(counts, mine, strict=True)]
            color = None
            for piece in _runs_of_filled_bins([len(m) for m in mine]):
                successes = [sum(r["success"] for r in mine[k]) for k in piece]
                rates = np.array([s / len(mine[k]) for s, k in zip(successes, piece, strict=True)])
                intervals = np.array([wilson_interval(s, len(mine[k])) for s, k in zip(successes, piece, strict=True)])
                drawn = axis.errorbar(
                    np.array(piece) + x0,
                    rates,
                    yerr=[rates - intervals[:, 0], intervals[:, 1] - rates],
                    marker="o",
                    capsize=2,
                    linestyle="-" if numeric else "none",
                    color=color,
                    label=variant if color is None else None,
                )
                color = drawn.lines[0].get_color()
        ticks = [f"{label}\n({count} runs)" for label, count in zip(labels, counts, strict=True)]
        axis.set_xticks(np.arange(len(labels)), ticks, fontsize=7)
        axis.set_xlim(-0.5, len(labels) - 0.5)
        axis.set_xlabel(parameter_label(name, values))
        axis.set_ylim(-0.05, 1.05)
        axis.grid(True, alpha=0.3)
    axes[0].set_ylabel("success rate (fraction of runs, 95 % Wilson)")
    axes[-1].legend(fontsize=7)
    figure.tight_layout()
    return figure


def plot_success_by_parameter(spec: SweepSpec, rows: list[dict], path: Path) -> Path | None:
    """Success rate (with Wilson bars) against each parameter, binned, one line per variant; None if none varies."""
    figure = success_by_parameter_figure(spec, rows)
    if figure is None:
        return None
    replace_atomically(path, lambda stream: figure.savefig(stream, format="png", dpi=110), binary=True)
    return path


def plot_paired_times(spec: SweepSpec, rows: list[dict], path: Path) -> Path | None:
    """Time to target of the spec's two ``paired`` variants, sample by sample, where both reached; None if not two."""
    figure = paired_times_figure(spec, rows)
    if figure is None:
        return None
    replace_atomically(path, lambda stream: figure.savefig(stream, format="png", dpi=110), binary=True)
    return path


def paired_times_figure(spec: SweepSpec, rows: list[dict]):
    """The figure of :func:`plot_paired_times` (a matplotlib ``Figure``), None without two ``paired`` variants."""
    if len(spec.paired) != 2:
        return None
    first, second = spec.paired
    by_sample: dict[int, dict[str, dict]] = {}
    for row in rows:
        by_sample.setdefault(row["sample"], {})[row["variant"]] = row
    reached = [
        pair
        for pair in by_sample.values()
        if first in pair and second in pair and pair[first]["success"] and pair[second]["success"]
    ]
    both = [(_time(p[first]), _time(p[second])) for p in reached if None not in (_time(p[first]), _time(p[second]))]
    only = [
        sum(1 for p in by_sample.values() if a in p and b in p and p[a]["success"] and not p[b]["success"])
        for a, b in ((first, second), (second, first))
    ]
    # Local import: matplotlib is only needed for the plots.
    from matplotlib.figure import Figure

    figure = Figure(figsize=(4.6, 4.4))
    axis = figure.subplots()
    if both:
        times = np.array(both)
        axis.scatter(times[:, 0], times[:, 1], s=10, alpha=0.6)
        top = float(np.max(times)) * 1.05
        axis.plot([0, top], [0, top], "k--", lw=0.8, label="equal")
        axis.legend(fontsize=8)
    axis.set_xlabel(f"time to target under {first} (s)")
    axis.set_ylabel(f"time to target under {second} (s)")
    untimed = (
        f"\n({len(reached) - len(both)} of them without a time to target, not drawn)"
        if len(reached) > len(both)
        else ""
    )
    # One clause a line: two long variant names do not fit on one line of the figure.
    axis.set_title(
        f"{len(reached)} samples reached by both\nonly {first}: {only[0]}\nonly {second}: {only[1]}{untimed}",
        fontsize=8,
    )
    axis.grid(True, alpha=0.3)
    figure.tight_layout()
    return figure


def _wall_time_line(sessions: list[dict]) -> str:
    ran = [s for s in sessions if s["runs"]]
    if not ran:
        return "Wall time: no runs recorded."
    total = sum(s["wall_time"] for s in ran)
    workers = sorted({s["workers"] for s in ran})
    engines = sorted({s["engine"] for s in ran})
    return (
        f"Wall time: {total:.0f} s for {sum(s['runs'] for s in ran)} runs on "
        f"{'/'.join(map(str, workers))} Dask workers ({', '.join(engines)}; {len(ran)} session(s))."
    )


def summary_markdown(
    spec: SweepSpec, rows: list[dict], sessions: list[dict], figures: dict[str, str], partial: str | None = None
) -> str:
    """The summary in markdown: what ran, the per-variant table, the wall time and the figures' links.

    With ``partial`` (why: ``interrupted by SIGTERM``...), its first line says that it is partial, and why.
    """
    summaries = summarize_variants(spec, rows)
    base = f"generator {spec.generator}" if spec.generator else f"base {spec.base}"
    vary = ", ".join(f"{d.path} ({d.kind.removesuffix('_each')})" for d in spec.vary) or "nothing"
    stored = len([r for r in rows if r["sample"] < spec.num_samples])
    lines = (
        []
        if partial is None
        else [
            f"**Partial summary:** {partial}, with {stored} of {spec.num_runs} runs stored; the same command runs "
            "the rest.",
            "",
        ]
    )
    lines += [
        f"{spec.num_samples} samples ({base}, seed {spec.seed}, {spec.plant} plant, tolerance {spec.tolerance:g}, "
        f"at most {spec.max_steps} steps a run), varied: {vary}; variants: {', '.join(spec.variants)}. "
        f"{stored} of {spec.num_runs} runs stored.",
        "",
        markdown_table(summaries),
        metrics_table(spec, variant_metrics(spec, rows)),
    ]
    obstacles = obstacle_summaries(spec, rows)
    if obstacles is not None:
        lines.append(obstacle_table(obstacles))
    lines += [
        _wall_time_line(sessions),
    ]
    untimed = {s.variant: s.untimed for s in summaries if s.untimed}
    if untimed:
        lines += [
            "",
            "Reached without a time to target (the last logged sample is outside the tolerance, the end inside "
            "it), counted as reached and left out of the times: "
            + ", ".join(f"{variant} {count}" for variant, count in untimed.items())
            + ".",
        ]
    slip_lines = []
    for label, selected in (("runs that reached", True), ("runs that did not", False)):
        slips = [r["max_slip_ratio"] for r in rows if r["max_slip_ratio"] is not None and r["success"] == selected]
        if slips:
            slip_lines.append(
                f"{label} ({len(slips)}): median {np.median(slips):.2%}, 95th percentile "
                f"{np.percentile(slips, 95):.2%}, largest {max(slips):.2%}"
            )
    if slip_lines:
        lines += [
            "",
            "Rear-axle slip, largest lateral / forward speed while moving, per run: " + "; ".join(slip_lines) + ".",
        ]
    for title, link in figures.items():
        lines += ["", f"![{title}]({link})"]
    return "\n".join(lines) + "\n"


def write_reports(
    spec: SweepSpec, rows: list[dict], sessions: list[dict], folder: Path, partial: str | None = None
) -> dict[str, Path]:
    """Write ``summary.csv``, ``summary.md`` and the plots into ``folder``; their paths by name.

    ``partial``: why the stored runs are not the whole sweep (``interrupted by SIGINT``, runs lost), or None;
    ``summary.md`` says it in its first line and ``summary.csv`` in its ``partial`` column.
    """
    summaries = summarize_variants(spec, rows)
    metrics = variant_metrics(spec, rows)
    obstacles = obstacle_summaries(spec, rows)
    written = {
        "csv": write_csv(summaries, folder / CSV_NAME, spec.num_samples, partial is not None, metrics, obstacles)
    }
    plots = {
        "success by parameter": plot_success_by_parameter(spec, rows, folder / PARAMETERS_PLOT),
        "paired time to target": plot_paired_times(spec, rows, folder / PAIRED_PLOT),
    }
    plots = {title: path for title, path in plots.items() if path is not None}
    text = summary_markdown(spec, rows, sessions, {title: path.name for title, path in plots.items()}, partial)
    write_text_atomically(folder / MARKDOWN_NAME, text)
    written["markdown"] = folder / MARKDOWN_NAME
    written.update({title: path for title, path in plots.items()})
    return written


#: The files a sweep writes into its folder besides its database: no ``--markdown`` or ``--table`` page.
REPORT_NAMES = (CSV_NAME, MARKDOWN_NAME, PARAMETERS_PLOT, PAIRED_PLOT)


def read_page(page: Path, option: str) -> str:
    """The text of the markdown page of ``option`` (``--markdown``, ``--table``); "" when it does not exist yet.

    Raises:
        YamlInputError: not a regular file (a FIFO, a device), larger than 1 MB, binary or not UTF-8.
    """
    return read_text_file(page, option, kind="markdown") if os.path.lexists(page) else ""


def update_markdown_page(
    page: Path,
    name: str,
    spec: SweepSpec,
    rows: list[dict],
    sessions: list[dict],
    plots: dict[str, Path],
    option: str = "--markdown",
    partial: str | None = None,
) -> Path:
    """Put the summary of sweep ``name`` into ``page`` between its markers, the plots into ``page``'s ``figures/``.

    The block sits between ``<!-- sweep:NAME -->`` and ``<!-- /sweep:NAME -->``; text
    outside it is kept. A page without the markers gets the block at its end.

    Raises:
        YamlInputError: the page is no markdown text (:func:`read_page`); nothing is written then.
    """
    text = read_page(page, option)
    figures_folder = page.parent / "figures"
    if plots:
        figures_folder.mkdir(parents=True, exist_ok=True)
    links = {}
    for title, path in plots.items():
        target = figures_folder / f"sweep_{name}_{path.name}"
        replace_atomically(target, lambda stream, source=path: stream.write(source.read_bytes()), binary=True)
        links[title] = f"figures/{target.name}"
    start, end = f"<!-- sweep:{name} -->", f"<!-- /sweep:{name} -->"
    block = f"{start}\n{summary_markdown(spec, rows, sessions, links, partial)}{end}"
    if start in text and end in text:
        before, rest = text.split(start, 1)
        text = before + block + rest.split(end, 1)[1]
    else:
        text = (text.rstrip() + "\n\n" if text.strip() else "") + block + "\n"
    write_text_atomically(page, text)
    return page
