"""Reporting of ``roverarm-drake bench``: ratios, targets, markdown tables, the plot, ``bench.json``.

Works on the plain data of :func:`roverarm_drake.apps.bench.run_benchmark` (figures as
dicts with ``median``, ``min``, ``max`` and ``unit``). Ratios are of medians.
The targets are information: met or not, nothing here fails on a timing.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from roverarm_drake.apps.bench_floor import floor_run_seconds
from roverarm_drake.apps.doc_blocks import write_generated_block

#: File names written into the output folder.
JSON_NAME = "bench.json"
PLOT_NAME = "controller_step_vs_n.png"
TABLE_NAME = "bench.md"
#: Name of the generated block of the performance page (``docs/performance.md``) that holds the tables.
BLOCK_NAME = "bench"


@dataclass(frozen=True)
class Target:
    """A performance target of the benchmark and what was measured.

    Attributes:
        name: short key.
        description: the target in words.
        measured: the measured value in words, or why it was not measured.
        met: whether it is met; None when not measured.
    """

    name: str
    description: str
    measured: str
    met: bool | None


def _median(figure: dict) -> float:
    return float(figure["median"])


def _ratio(numerator: dict, denominator: dict) -> float:
    return _median(numerator) / _median(denominator)


def controller_ratios(step: dict) -> dict[str, float]:
    """QP / ours (ours: the pure solve and the port evaluation), and what the port adds to the pure solve (µs).

    ``port_minus_pure_us`` is the port figure as timed, with the input change that
    invalidates the cache before each call; ``port_net_minus_pure_us`` leaves that
    change out (it is timed alone, ``input_update_only``): the cost of the port itself.
    """
    f = step["figures"]
    return {
        "qp_bounded_over_port": _ratio(f["qp_bounded"], f["port_evaluation"]),
        "qp_bounded_over_pure": _ratio(f["qp_bounded"], f["pure_solve"]),
        "qp_unconstrained_over_port": _ratio(f["qp_unconstrained"], f["port_evaluation"]),
        "qp_unconstrained_over_pure": _ratio(f["qp_unconstrained"], f["pure_solve"]),
        "port_minus_pure_us": _median(f["port_evaluation"]) - _median(f["pure_solve"]),
        "port_net_minus_pure_us": _median(f["port_evaluation"])
        - _median(f["input_update_only"])
        - _median(f["pure_solve"]),
    }


#: The cases of the solver-cost figures: with the scenario's steering limit, and without one.
SOLVER_COST_CASES = {"steering_limit": "with a steering limit", "no_steering_limit": "without a steering limit"}
#: A qp evaluation of the controller may cost at most this many dls evaluations on the same state.
QP_OVER_DLS_LIMIT = 3.0


def solver_cost_ratios(cost: dict) -> dict[str, float]:
    """``qp_over_dls`` (the controller's qp evaluation over its dls evaluation on the same states) and
    ``plain_qp_over_dls`` (the plain form of the QP, a function call, over the same dls evaluation), per case."""
    f = cost["figures"]
    ratios = {}
    for case in SOLVER_COST_CASES:
        ratios[f"qp_over_dls_{case}"] = _ratio(f[f"qp_{case}"], f[f"dls_{case}"])
        ratios[f"plain_qp_over_dls_{case}"] = _ratio(f[f"qp_plain_{case}"], f[f"dls_{case}"])
    return ratios


def solver_cost_target(cost: dict) -> Target:
    """A qp evaluation costs at most :data:`QP_OVER_DLS_LIMIT` dls evaluations, with and without a steering limit."""
    ratios = solver_cost_ratios(cost)
    ratio = {case: ratios[f"qp_over_dls_{case}"] for case in SOLVER_COST_CASES}
    return Target(
        "qp_over_dls",
        f"qp evaluation <= {QP_OVER_DLS_LIMIT:g}x dls ({cost['scenario']}'s states, with and without a steering limit)",
        ", ".join(f"{ratio[case]:.2f}x {words}" for case, words in SOLVER_COST_CASES.items()),
        max(ratio.values()) <= QP_OVER_DLS_LIMIT,
    )


def whole_run_ratios(run: dict) -> dict[str, float]:
    """A whole run against the solve_ivp yardstick, and its time per derivative evaluation against
    an isolated evaluation.

    ``diagram_over_solve_ivp`` is the ratio of the two runs' medians; ``per_evaluation_us`` the
    diagram's median wall time over its derivative evaluations (every cost of the run, logging
    included, spread over them); ``per_evaluation_over_isolated`` that over the isolated
    evaluation's median.
    """
    per_evaluation = _median(run["diagram"]) * 1e6 / run["num_derivative_evaluations"]
    ratios = {
        "diagram_over_solve_ivp": _ratio(run["diagram"], run["solve_ivp"]),
        "per_evaluation_us": per_evaluation,
        "per_evaluation_over_isolated": per_evaluation / _median(run["isolated_derivative"]),
    }
    if "floor" in run:
        # The least this diagram's shape can take (bench_floor), over the yardstick.
        floor = run["floor"]
        seconds = floor_run_seconds(
            run["num_derivative_evaluations"],
            floor["log_samples"],
            floor["python_loggers"],
            _median(floor["evaluation"]),
            _median(floor["plain_evaluation"]),
            _median(floor["python_port"]),
            _median(floor["diagnostics_math"]),
        )
        ratios["floor_ms"] = seconds * 1e3
        ratios["floor_over_solve_ivp"] = seconds / _median(run["solve_ivp"])
    if "logging" in run:
        # The share of AdvanceTo that logging takes: every log against none.
        logging = run["logging"]
        ratios["logging_share"] = 1.0 - _ratio(logging["none"]["advance"], logging["all"]["advance"])
    return ratios


def add_ratios(data: dict) -> dict:
    """``data`` with the ratios of every comparison added (in place), and the targets."""
    for step in data["controller_step"]:
        step["ratios"] = controller_ratios(step)
    if "solver_cost" in data:
        data["solver_cost"]["ratios"] = solver_cost_ratios(data["solver_cost"])
    for run in data.get("whole_runs", []):
        run["ratios"] = whole_run_ratios(run)
    loop = data["closed_loop_derivative"]
    loop["ratio_diagram_over_plain"] = _ratio(loop["figures"]["diagram"], loop["figures"]["plain"])
    if data.get("model_arm") and "skipped" not in data["model_arm"]:
        data["model_arm"]["ratios"] = model_arm_ratios(data["model_arm"])
    if "obstacles" in data:
        data["obstacles"]["ratios"] = obstacle_ratios(data["obstacles"])
    sweep = data["sweep"]
    sweep["speed_up"] = sweep_speed_up(sweep)
    if "in_process" in sweep:
        sweep["dask_cost_per_run"] = sweep_dask_cost(sweep)
    data["targets"] = [vars(target) for target in evaluate_targets(data)]
    return data


#: The closed-loop derivative's target: the diagram's evaluation at most this many times the plain function's.
CLOSED_LOOP_LIMIT = 1.5


def evaluate_targets(data: dict) -> list[Target]:
    """The benchmark's targets on this machine, each with its measured value."""
    steps = {step["num_links"]: step for step in data["controller_step"]}
    loop = data["closed_loop_derivative"]
    targets = []
    ratio = _ratio(loop["figures"]["diagram"], loop["figures"]["plain"])
    targets.append(
        Target(
            "closed_loop",
            f"closed-loop derivative: diagram <= {CLOSED_LOOP_LIMIT}x the plain numpy function",
            f"{ratio:.2f}x",
            ratio <= CLOSED_LOOP_LIMIT,
        )
    )
    if 2 in steps:
        ratios = controller_ratios(steps[2])
        above = ratios["port_net_minus_pure_us"]
        targets.append(
            Target(
                "port_overhead_n2",
                "controller n = 2: port evaluation, net of the input change, <= 10 µs above the pure solve",
                f"{above:.1f} µs above ({ratios['port_minus_pure_us']:.1f} with the input change)",
                above <= 10,
            )
        )
    targets += whole_run_targets(data.get("whole_runs", []))
    if 20 in steps:
        port = _median(steps[20]["figures"]["port_evaluation"])
        targets.append(Target("port_n20", "controller n = 20: port evaluation < 100 µs", f"{port:.1f} µs", port < 100))
    # Like for like: the QP and the pure solve are both a function call on arrays (J, rhs) -> qdot.
    worst_n, worst = min(
        ((n, controller_ratios(step)["qp_bounded_over_pure"]) for n, step in steps.items()), key=lambda item: item[1]
    )
    worst_port = min(controller_ratios(step)["qp_bounded_over_port"] for step in steps.values())
    targets.append(
        Target(
            "vs_bounded_qp",
            "controller solve >= 5x faster than the bounded QP of the same step, every n",
            f"smallest ratio {worst:.2f}x (n = {worst_n}); against the port evaluation {worst_port:.2f}x",
            worst >= 5,
        )
    )
    if "solver_cost" in data:
        targets.append(solver_cost_target(data["solver_cost"]))
    multibody = data["multibody"]
    factor, step = _median(multibody["real_time_factor"]), multibody["time_step"]
    targets.append(
        Target(
            "multibody",
            "multibody paper scenario >= 5x real time at a 1 ms step",
            f"{factor:.2f}x real time at a {step * 1e3:g} ms step",
            bool(factor >= 5 and math.isclose(step, 1e-3) and multibody["success"]),
        )
    )
    targets += multibody_targets(multibody)
    if "model_arm" in data:
        targets += model_arm_targets(data["model_arm"])
    if "obstacles" in data:
        targets.append(obstacle_target(data["obstacles"]))
    sweep = data["sweep"]
    speed_up = sweep_speed_up(sweep)
    targets.append(
        Target(
            "sweep",
            f"sweep: {sweep['workers']} Dask workers >= 1.8x the throughput of 1 worker",
            f"{speed_up:.2f}x",
            speed_up >= 1.8,
        )
    )
    if "in_process" in sweep:
        cost = sweep_dask_cost(sweep)
        targets.append(
            Target(
                "sweep_dask_cost",
                "sweep: a run on 1 Dask worker costs <= 10 % more than the same runs serially in one process",
                f"{cost:+.1%}",
                cost <= 0.10,
            )
        )
    if "memory" in sweep:
        targets.append(memory_target(sweep["memory"]))
    return targets


#: A controller evaluation and a run's wall time per simulated second of the arm of a model file (TIAGo) may take
#: at most this many times the paper's.
MODEL_ARM_LIMIT = 3.0


def model_arm_ratios(model_arm: dict) -> dict[str, float]:
    """TIAGo over the paper: one controller evaluation, and a whole run's wall time per simulated second."""
    controller = model_arm["controller_evaluation"]
    return {
        "controller_evaluation": _ratio(controller["model_arm"], controller["paper"]),
        "run_per_simulated_second": _ratio(
            model_arm["model_arm_run_per_simulated_second"], model_arm["paper_run_per_simulated_second"]
        ),
    }


def model_arm_targets(model_arm: dict) -> list[Target]:
    """The targets of the arm of a model file against the paper's planar arm (not measured without its package)."""
    name = model_arm["scenario"]
    descriptions = {
        "model_arm_controller": f"{name}: one controller evaluation (Jacobian from the plant, solve, limits) "
        f"<= {MODEL_ARM_LIMIT:g}x the paper's",
        "model_arm_run": f"{name}: wall time per simulated second, logging included, <= {MODEL_ARM_LIMIT:g}x "
        "the paper run's",
    }
    if "skipped" in model_arm:
        return [Target(key, text, f"not measured: {model_arm['skipped']}", None) for key, text in descriptions.items()]
    ratios = model_arm_ratios(model_arm)
    controller = model_arm["controller_evaluation"]
    run_time = _median(model_arm["model_arm_run_per_simulated_second"])
    paper_time = _median(model_arm["paper_run_per_simulated_second"])
    controller_text = (
        f"{ratios['controller_evaluation']:.2f}x ({_median(controller['model_arm']):.1f} µs against "
        f"{_median(controller['paper']):.1f} µs)"
    )
    run_text = (
        f"{ratios['run_per_simulated_second']:.2f}x ({run_time * 1e3:.0f} ms against {paper_time * 1e3:.0f} ms per "
        f"simulated second)"
    )
    return [
        Target(
            "model_arm_controller",
            descriptions["model_arm_controller"],
            controller_text,
            ratios["controller_evaluation"] <= MODEL_ARM_LIMIT,
        ),
        Target(
            "model_arm_run",
            descriptions["model_arm_run"],
            run_text,
            ratios["run_per_simulated_second"] <= MODEL_ARM_LIMIT,
        ),
    ]


#: The obstacle path (distance queries and rows, the solve's extra cost with them) may cost at most this many
#: times a controller evaluation of the same scenario without obstacles.
OBSTACLE_LIMIT = 2.0


def obstacle_ratios(obstacles: dict) -> dict[str, float]:
    """The obstacle path over the controller evaluation without obstacles: the whole extra cost (the command
    with obstacles less the command without), and the ``distance_rows`` output alone."""
    f = obstacles["figures"]
    without = _median(f["without_obstacles"])
    return {
        "extra_over_controller": (_median(f["with_obstacles"]) - without) / without,
        "distance_rows_over_controller": _median(f["distance_rows"]) / without,
    }


def obstacle_target(obstacles: dict) -> Target:
    """The obstacle path's target: its extra cost at most :data:`OBSTACLE_LIMIT` times the controller's."""
    ratios = obstacle_ratios(obstacles)
    f = obstacles["figures"]
    return Target(
        "obstacles",
        f"{obstacles['scenario']}: distance queries and rows, and the solve's extra cost with them, "
        f"<= {OBSTACLE_LIMIT:g}x a controller evaluation without obstacles",
        f"{ratios['extra_over_controller']:.2f}x ({_median(f['with_obstacles']) - _median(f['without_obstacles']):.1f}"
        f" µs above {_median(f['without_obstacles']):.1f} µs; the distance rows alone "
        f"{ratios['distance_rows_over_controller']:.2f}x)",
        ratios["extra_over_controller"] <= OBSTACLE_LIMIT,
    )


#: The multibody paper run per plant step may take at most this many times the plant block alone.
MULTIBODY_OVERHEAD_LIMIT = 1.25
#: The arm of a model file on a multibody rover per plant step may take at most this many times the paper run's.
MODEL_ARM_STEP_LIMIT = 2.0


def multibody_targets(multibody: dict) -> list[Target]:
    """The multibody targets beyond the paper run's real-time factor, for the figures the data has.

    The whole paper run per plant step against the plant block alone under a fixed command
    (at most :data:`MULTIBODY_OVERHEAD_LIMIT` times), and the real-time factor (>= 5 at a
    1 ms step) with the controller at 1 kHz and of the differential-drive scenario; the Panda on the
    differential drive per plant step against the paper run's (at most :data:`MODEL_ARM_STEP_LIMIT` times;
    not measured, saying why, without its model package).
    """
    targets = []
    if "plant_block" in multibody:
        whole, alone = _median(multibody["step_time"]), _median(multibody["plant_block"]["step_time"])
        ratio = whole / alone
        targets.append(
            Target(
                "multibody_overhead",
                f"multibody paper scenario: whole run <= {MULTIBODY_OVERHEAD_LIMIT:g}x the plant block alone "
                "under a fixed command, per plant step",
                f"{ratio:.2f}x ({whole:.3f} against {alone:.3f} ms per step)",
                ratio <= MULTIBODY_OVERHEAD_LIMIT,
            )
        )
    for key, what in (
        ("controller_1khz", "multibody paper scenario with the controller at 1 kHz"),
        ("diff_drive", "differential-drive multibody scenario"),
    ):
        if key in multibody:
            run = multibody[key]
            factor, step = _median(run["real_time_factor"]), run["time_step"]
            targets.append(
                Target(
                    f"multibody_{key}",
                    f"{what} >= 5x real time at a 1 ms step",
                    f"{factor:.2f}x real time at a {step * 1e3:g} ms step",
                    bool(factor >= 5 and math.isclose(step, 1e-3) and run["success"]),
                )
            )
    if "model_arm" in multibody:
        run = multibody["model_arm"]
        description = (
            f"multibody {run['scenario']} (the Panda of a model file on the differential drive): "
            f"<= {MODEL_ARM_STEP_LIMIT:g}x the paper run per plant step"
        )
        if "step_time" not in run or "step_time" not in multibody:
            targets.append(Target("multibody_model_arm", description, run.get("skipped", "not measured"), None))
        else:
            panda, paper = _median(run["step_time"]), _median(multibody["step_time"])
            ratio = panda / paper
            targets.append(
                Target(
                    "multibody_model_arm",
                    description,
                    f"{ratio:.2f}x ({panda:.3f} against {paper:.3f} ms per step)",
                    bool(ratio <= MODEL_ARM_STEP_LIMIT and run["success"]),
                )
            )
    return targets


def whole_run_targets(runs: list[dict]) -> list[Target]:
    """The whole-run targets: the paper run and the long arm's at most as long as solve_ivp's on the
    plain function, and the paper run's time per derivative evaluation at most twice an isolated one."""
    targets = []
    for run in runs:
        ratios = whole_run_ratios(run)
        ratio = ratios["diagram_over_solve_ivp"]
        what = "kinematic paper run (3 s)" if run["scenario"] == "paper" else f"{run['num_links']}-link arm run (2 s)"
        targets.append(
            Target(
                f"{run['scenario']}_run_vs_solve_ivp",
                f"{what}, logging included: <= 1.0x scipy's solve_ivp RK23 on the plain function, same "
                "tolerance and log times",
                f"{ratio:.2f}x ({_median(run['diagram']) * 1e3:.0f} ms against "
                f"{_median(run['solve_ivp']) * 1e3:.0f} ms)"
                + (
                    f"; the floor of this diagram's Python systems and loggers: {ratios['floor_over_solve_ivp']:.2f}x"
                    if "floor_over_solve_ivp" in ratios
                    else ""
                ),
                ratio <= 1.0,
            )
        )
        if run["scenario"] == "paper":
            per = ratios["per_evaluation_over_isolated"]
            targets.append(
                Target(
                    "paper_run_per_evaluation",
                    "kinematic paper run: wall time per derivative evaluation <= 2x an isolated evaluation",
                    f"{per:.2f}x ({ratios['per_evaluation_us']:.1f} µs against "
                    f"{_median(run['isolated_derivative']):.1f} µs)",
                    per <= 2.0,
                )
            )
    return targets


def sweep_speed_up(sweep: dict) -> float:
    """Throughput of ``workers`` Dask workers over 1: the median of the blocks' ratios (without blocks, of medians)."""
    if "parallel_speed_up" in sweep:
        return sweep["parallel_speed_up"]["median"]
    return _ratio(sweep["parallel"], sweep["serial"])


def sweep_dask_cost(sweep: dict) -> float:
    """What a run costs more on 1 Dask worker than serially in one process (a fraction), median of the blocks."""
    if "dask_time_over_serial" in sweep:
        return sweep["dask_time_over_serial"]["median"] - 1
    return _ratio(sweep["in_process"], sweep["serial"]) - 1


#: A run process is replaced after the run that passes the budget: its memory may pass the budget by this
#: fraction; the worker process, which holds no diagram, may grow by as much.
MEMORY_BUDGET_MARGIN = 0.05


def memory_target(memory: dict) -> Target:
    """Worker memory flat over the memory runs.

    With a budget, flat reads as bounded for the run processes, which hold the diagrams: every run
    process's memory after every run within :data:`MEMORY_BUDGET_MARGIN` of the budget and under it
    at the end; and as flat for the worker processes: at most :data:`MEMORY_BUDGET_MARGIN` growth
    from start to end. And every run a row. Without a budget, as at most 5 % growth from start to end.
    """
    runs = memory["runs_per_worker"]
    if "budget_mb" not in memory:
        growth = memory["largest_growth_fraction"]
        return Target(
            "sweep_memory",
            f"sweep: worker memory flat (<= 5 % growth) over {runs} runs each",
            f"{growth:+.1%} (largest of {len(memory['rss_at_end_mb'])} workers)",
            growth <= 0.05,
        )
    budget, peak, end = memory["budget_mb"], memory["largest_rss_after_a_run_mb"], max(memory["rss_at_end_mb"])
    start = max(memory["rss_at_start_mb"])
    growth = max(
        after / before - 1
        for before, after in zip(memory["worker_rss_at_start_mb"], memory["worker_rss_at_end_mb"], strict=True)
    )
    margin = MEMORY_BUDGET_MARGIN
    return Target(
        "sweep_memory",
        f"sweep: worker memory flat over {runs * len(memory['rss_at_end_mb'])} runs ({runs} on each worker): "
        f"its run process (the diagrams) within the {budget:g} MB "
        f"budget (+{margin:.0%} after a run, then replaced), the worker process <= {margin:.0%} growth, no run lost",
        f"run process: largest {peak:.0f} MB after a run, {end:.0f} MB at the end (start {start:.0f}), "
        f"{memory['replacements']} replaced; worker process {growth:+.1%}; {memory['lost']} lost",
        bool(peak <= budget * (1 + margin) and end <= budget and growth <= margin and memory["lost"] == 0),
    )


def _scaled(figure: dict, factor: float) -> dict:
    """``figure`` with its median, min and max times ``factor``."""
    return {**figure, **{key: figure[key] * factor for key in ("median", "min", "max")}}


def _cell(figure: dict, digits: int = 1) -> str:
    """``median (min-max)``."""
    return f"{figure['median']:.{digits}f} ({figure['min']:.{digits}f}-{figure['max']:.{digits}f})"


def markdown_tables(data: dict) -> str:
    """The benchmark's tables in markdown (medians with min-max over the repeats)."""
    machine = data["machine"]
    lines = [
        f"Machine: {machine['cpu_count']} cores, {machine['cpu_model']}; Python {machine['python']}, "
        f"Drake {machine['drake']}, numpy {machine['numpy']}; {machine['date_utc']}"
        + (" (quick setting: not for numbers)" if data["settings"]["quick"] else ""),
        "",
        "Controller step, microseconds per call, median (min-max); ratios of medians:",
        "",
        "| n | pure solve | port evaluation | port - update - pure | QP unconstrained | QP bounded "
        "| bounded QP / pure | bounded QP / port | unconstrained QP / pure |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for step in data["controller_step"]:
        f, r = step["figures"], step["ratios"]
        lines.append(
            f"| {step['num_links']} | {_cell(f['pure_solve'])} | {_cell(f['port_evaluation'])} "
            f"| {r['port_net_minus_pure_us']:.1f} | {_cell(f['qp_unconstrained'])} | {_cell(f['qp_bounded'])} "
            f"| {r['qp_bounded_over_pure']:.2f} | {r['qp_bounded_over_port']:.2f} "
            f"| {r['qp_unconstrained_over_pure']:.2f} |"
        )
    first = data["controller_step"][0]
    solvers = ", ".join(f"{label}: {name}" for label, name in first["qp_solvers"].items())
    cached = ", ".join(
        f"n = {s['num_links']}: {s['figures']['port_evaluation_cached']['median']:.2f}" for s in data["controller_step"]
    )
    update = ", ".join(
        f"n = {s['num_links']}: {s['figures']['input_update_only']['median']:.2f}" for s in data["controller_step"]
    )
    lines += [
        "",
        f"Drake's default solver picked {solvers}. The port evaluation as timed includes changing the "
        f"configuration input, which invalidates the cache (alone, µs: {update}); *port - update - pure* "
        f"leaves it out. A cached evaluation with no change costs (µs) {cached}.",
        "",
    ]
    if "solver_cost" in data:
        lines += solver_cost_lines(data["solver_cost"])
    loop = data["closed_loop_derivative"]
    lf = loop["figures"]
    lines += [
        "Closed-loop derivative evaluation of the kinematic paper diagram, microseconds per call:",
        "",
        "| diagram (SetContinuousState + EvalTimeDerivatives) | plain numpy function | diagram / plain "
        "| state update alone | cached | max abs difference |",
        "|---|---|---|---|---|---|",
        f"| {_cell(lf['diagram'])} | {_cell(lf['plain'])} | {loop['ratio_diagram_over_plain']:.2f} "
        f"| {_cell(lf['state_update_only'], 2)} | {_cell(lf['diagram_cached'], 2)} "
        f"| {loop['max_abs_difference']:.1e} |",
        "",
        "Full simulations (wall time of AdvanceTo), median (min-max):",
        "",
        "| scenario | plant | integrator | simulated (s) | wall time (s) | real-time factor | steps "
        "| derivative evaluations |",
        "|---|---|---|---|---|---|---|---|",
    ]
    multibody = data["multibody"]
    extra_keys = ("controller_1khz", "diff_drive", "model_arm")
    extra_runs = [multibody[key] for key in extra_keys if "wall_time" in multibody.get(key, {})]
    for run in [*data["paper_simulations"], multibody, *extra_runs]:
        lines.append(
            f"| {run['scenario']} | {run['plant']} | {run['integrator']} | {run['simulated_time']:g} "
            f"| {_cell(run['wall_time'], 3)} | {_cell(run['real_time_factor'])} | {run['num_steps']} "
            f"| {run['num_derivative_evaluations']} |"
        )
    if "plant_block" in multibody:
        block = multibody["plant_block"]
        lines += [
            "",
            f"Multibody paper scenario per plant step (ms): the whole run {_cell(multibody['step_time'], 3)}; "
            f"the plant block alone under the fixed command {block['command']} (arm at rest) for "
            f"{block['simulated_time']:g} s, {_cell(block['step_time'], 3)}.",
        ]
    if "step_time" in multibody.get("model_arm", {}):
        lines.append(
            f"The Panda on the differential drive ({multibody['model_arm']['scenario']}) per plant step (ms): "
            f"{_cell(multibody['model_arm']['step_time'], 3)}."
        )
    model_arm = data.get("model_arm")
    if model_arm and "skipped" not in model_arm:
        ratios = model_arm_ratios(model_arm)
        controller = model_arm["controller_evaluation"]
        lines += [
            "",
            f"An arm of a model file against the paper's planar arm: `{model_arm['scenario']}` "
            f"({model_arm['num_joints']} joints, tip task {model_arm['tip_task']}, solver {model_arm['solver']}; "
            f"its run {model_arm['model_arm_simulated_time']:g} s, {model_arm['model_arm_steps']} steps, "
            f"{model_arm['model_arm_derivative_evaluations']} derivative evaluations), median (min-max):",
            "",
            "| figure | paper | model arm | model arm / paper |",
            "|---|---|---|---|",
            f"| controller evaluation, command port (µs) | {_cell(controller['paper'])} "
            f"| {_cell(controller['model_arm'])} | {ratios['controller_evaluation']:.2f} |",
            f"| whole run, wall time per simulated second, logging included (ms) "
            f"| {_cell(_scaled(model_arm['paper_run_per_simulated_second'], 1e3))} "
            f"| {_cell(_scaled(model_arm['model_arm_run_per_simulated_second'], 1e3))} "
            f"| {ratios['run_per_simulated_second']:.2f} |",
        ]
    if data.get("whole_runs"):
        lines += [
            "",
            "Whole kinematic runs (`simulate`, logging included) against `scipy.integrate.solve_ivp` RK23 on "
            "the plain function (same tolerance, the same log times, the motion split at tau), median (min-max):",
            "",
            "| scenario | links | diagram (ms) | evaluations | per evaluation (µs) | isolated evaluation (µs) "
            "| per evaluation / isolated | solve_ivp (ms) | its evaluations | diagram / solve_ivp "
            "| final states apart |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for run in data["whole_runs"]:
            r = whole_run_ratios(run)
            diagram = {key: run["diagram"][key] * 1e3 for key in ("median", "min", "max")}
            solver = {key: run["solve_ivp"][key] * 1e3 for key in ("median", "min", "max")}
            lines.append(
                f"| {run['scenario']} | {run['num_links']} | {_cell(diagram)} | {run['num_derivative_evaluations']} "
                f"| {r['per_evaluation_us']:.1f} | {_cell(run['isolated_derivative'])} "
                f"| {r['per_evaluation_over_isolated']:.2f} | {_cell(solver)} | {run['solve_ivp_evaluations']} "
                f"| {r['diagram_over_solve_ivp']:.2f} | {run['final_state_difference']:.1e} |"
            )
        floors = [run for run in data["whole_runs"] if "floor" in run]
        if floors:
            lines += [
                "",
                "The floor of this diagram: the same Python systems and ports with empty calcs (one derivative "
                "evaluation, one Python port read by a logger), plus the plain function's math at every "
                "evaluation and the diagnostics' own math (smallest singular value and `det J`) at every "
                "sample. It leaves out the integrator and the memory update, so a run of this diagram "
                "cannot be faster:",
                "",
                "| scenario | empty evaluation (µs) | plain function (µs) | empty Python port (µs) "
                "| diagnostics' math (µs) | evaluations | log samples x Python loggers | floor (ms) "
                "| floor / solve_ivp |",
                "|---|---|---|---|---|---|---|---|---|",
            ]
            for run in floors:
                floor, r = run["floor"], whole_run_ratios(run)
                lines.append(
                    f"| {run['scenario']} | {_cell(floor['evaluation'])} | {_cell(floor['plain_evaluation'])} "
                    f"| {_cell(floor['python_port'])} | {_cell(floor['diagnostics_math'])} "
                    f"| {run['num_derivative_evaluations']} "
                    f"| {floor['log_samples']} x {floor['python_loggers']} | {r['floor_ms']:.1f} "
                    f"| {r['floor_over_solve_ivp']:.2f} |"
                )
        logged = [run for run in data["whole_runs"] if "logging" in run]
        if logged:
            lines += [
                "",
                "What logging takes: `Initialize` and `AdvanceTo` of the same diagram logging every signal, the "
                "configuration alone and nothing (a step ends at every log sample), median (min-max):",
                "",
                "| scenario | every signal (ms) | steps | configuration alone (ms) | steps | nothing (ms) | steps "
                "| share of logging |",
                "|---|---|---|---|---|---|---|---|",
            ]
            for run in logged:
                cells = []
                for case in ("all", "configuration", "none"):
                    advance = {key: run["logging"][case]["advance"][key] * 1e3 for key in ("median", "min", "max")}
                    cells += [_cell(advance), str(run["logging"][case]["num_steps"])]
                share = whole_run_ratios(run)["logging_share"]
                lines.append(f"| {run['scenario']} | " + " | ".join(cells) + f" | {share:.0%} |")
    sweep = data["sweep"]
    failures = ", ".join(f"{count} {kind}" for kind, count in sweep["failures"].items())
    lines += [
        "",
        f"Sweep of {sweep['count']} random reaching tasks (seed {sweep['seed']}, 1-3 links, "
        f"{sweep['simulated_time_each']:g} s each, RK3 at 1e-6) through `roverarm_drake.apps.study`: "
        f"{sweep['completed']} ran to the end, {sweep['targets_reached']} reached their targets "
        f"({failures or 'no failures'}; {sweep['total_simulated_time']:.1f} s simulated in all)"
        + ("" if sweep["same_outcomes_serial_and_parallel"] else " (in-process and Dask outcomes DIFFER)")
        + ".",
        "",
        "| engine | runs per second | speed-up over 1 worker |",
        "|---|---|---|",
    ]
    if "in_process" in sweep:
        lines.append(
            f"| one process, serially | {_cell(sweep['in_process'], 2)} "
            f"| {_ratio(sweep['in_process'], sweep['serial']):.2f} |"
        )
    lines += [
        f"| 1 Dask worker | {_cell(sweep['serial'], 2)} | 1 |",
        f"| {sweep['workers']} Dask workers | {_cell(sweep['parallel'], 2)} | {sweep['speed_up']:.2f} |",
    ]
    if "blocks" in sweep:
        lines += [
            "",
            f"The three ran the same runs in turns, in {len(sweep['blocks'])} block(s) of up to {max(sweep['blocks'])} "
            f"runs (medians, min-max over the blocks); per block, 1 Dask worker over one process: "
            f"{_cell(sweep['dask_time_over_serial'], 3)} times the time, {sweep['workers']} workers over 1: "
            f"{_cell(sweep['parallel_speed_up'], 2)} times the throughput.",
        ]
    if "memory" in sweep:
        memory = sweep["memory"]
        before = ", ".join(f"{mb:.0f}" for mb in memory["rss_at_start_mb"])
        after = ", ".join(f"{mb:.0f}" for mb in memory["rss_at_end_mb"])
        workers_before = ", ".join(f"{mb:.0f}" for mb in memory["worker_rss_at_start_mb"])
        workers_after = ", ".join(f"{mb:.0f}" for mb in memory["worker_rss_at_end_mb"])
        lines += [
            "",
            f"Memory (RSS, MB) of each worker's run process, which holds the diagrams, new after one run: "
            f"{before}; after {memory['runs_per_worker']} more runs each ({memory['simulated_time_each']:g} s "
            f"simulated): {after} (budget {memory['budget_mb']:g} MB: {memory['replacements']} replaced; largest "
            f"after a run {memory['largest_rss_after_a_run_mb']:.0f} MB). The worker processes: {workers_before}, "
            f"then {workers_after}.",
        ]
    lines += [
        "",
        "Targets (information, not tests):",
        "",
        "| target | measured | met |",
        "|---|---|---|",
    ]
    for target in data["targets"]:
        met = {True: "yes", False: "**no**", None: "not measured"}[target["met"]]
        lines.append(f"| {target['description']} | {target['measured']} | {met} |")
    return "\n".join(lines) + "\n"


def solver_cost_lines(cost: dict) -> list[str]:
    """The table of the controller's qp evaluation against its dls evaluation (markdown lines)."""
    f, r = cost["figures"], solver_cost_ratios(cost)
    lines = [
        f"Controller solvers on the same {cost['states']} states of the {cost['scenario']} run, microseconds per "
        "command evaluation, median (min-max); the plain QP (a MathematicalProgram per solve) as a function call:",
        "",
        "| limits | dls | qp | qp / dls | plain QP | plain QP / dls | qp - plain QP, largest rate difference |",
        "|---|---|---|---|---|---|---|",
    ]
    for case, words in SOLVER_COST_CASES.items():
        lines.append(
            f"| {words} | {_cell(f[f'dls_{case}'])} | {_cell(f[f'qp_{case}'])} | {r[f'qp_over_dls_{case}']:.2f} "
            f"| {_cell(f[f'qp_plain_{case}'])} | {r[f'plain_qp_over_dls_{case}']:.2f} "
            f"| {cost['qp_max_abs_rate_difference_to_plain'][case]:.1e} |"
        )
    return [*lines, ""]


def plot_controller_step(data: dict, path: Path) -> Path:
    """Controller step time against n (log y): pure solve, port evaluation and both QPs, min-max bars."""
    # Local import: matplotlib is only needed for the plot.
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = data["controller_step"]
    n = [step["num_links"] for step in steps]
    figure, axes = plt.subplots(figsize=(6.4, 4.2))
    for key, label, marker in (
        ("pure_solve", "pure solve (ConfigurationControlLaw.solve)", "o"),
        ("port_evaluation", "command port evaluation (live context)", "s"),
        ("qp_unconstrained", "MathematicalProgram QP, unconstrained", "^"),
        ("qp_bounded", "MathematicalProgram QP, rate bounds", "v"),
    ):
        medians = [step["figures"][key]["median"] for step in steps]
        low = [m - step["figures"][key]["min"] for m, step in zip(medians, steps, strict=True)]
        high = [step["figures"][key]["max"] - m for m, step in zip(medians, steps, strict=True)]
        axes.errorbar(n, medians, yerr=[low, high], marker=marker, capsize=3, label=label)
    axes.set_yscale("log")
    axes.set_xlabel("arm links n (J is (n + 3) x (n + 3))")
    axes.set_ylabel("time per controller step (µs)")
    axes.set_xticks(n)
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize=8)
    axes.set_title(f"controller step, median and min-max of {steps[0]['figures']['pure_solve']['repeats']} repeats")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


def write_report(data: dict, folder: Path) -> str:
    """Add ratios and targets to ``data``; write ``bench.json``, ``bench.md`` and the plot into ``folder``.

    Returns:
        The markdown tables.
    """
    folder.mkdir(parents=True, exist_ok=True)
    add_ratios(data)
    tables = markdown_tables(data)
    (folder / JSON_NAME).write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    (folder / TABLE_NAME).write_text(tables)
    plot_controller_step(data, folder / PLOT_NAME)
    return tables


def tables_from_json(path: Path) -> str:
    """The markdown tables of a ``bench.json`` written by :func:`write_report` (ratios and targets recomputed)."""
    return markdown_tables(add_ratios(json.loads(Path(path).read_text())))


def write_markdown_page(tables: str, page: Path) -> Path:
    """Put ``tables`` into the ``bench`` generated block of the markdown file ``page``."""
    return write_generated_block(page, BLOCK_NAME, tables)
