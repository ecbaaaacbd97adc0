"""Where the multibody paper scenario's time goes: the plant block alone, the whole diagram, and
the controller's sample period and the log period varied. Prints a markdown table (medians of 3 runs).

Run:  python sims/multibody_time_budget.py [--markdown docs/multibody.md]

With --markdown the result goes into that page's ``multibody-time-budget`` generated block.
"""

import argparse
import dataclasses
import statistics
from pathlib import Path

from roverarm_drake.apps.bench import plant_block_step_time
from roverarm_drake.apps.doc_blocks import write_generated_block
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.run.results import summarize
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import Scenario, load_scenario

REPEATS = 3


def plant_block_alone(scenario: Scenario) -> float:
    """Wall time per plant step (ms) of the plant block alone under the bench's fixed command, over 1 s."""
    return 1e3 * statistics.median(plant_block_step_time(scenario) for _ in range(REPEATS))


def whole_run(scenario: Scenario) -> tuple[float, float, float]:
    """``(ms per plant step, real-time factor, largest tracking error in mm)`` of full runs."""
    results = [
        simulate(scenario, name="paper_multibody", plant="multibody", make_diagram=make_multibody_diagram)
        for _ in range(REPEATS)
    ]
    wall = statistics.median(r.wall_time for r in results)
    error = summarize(results[-1])["max_end_effector_tracking_error_during_motion"]
    return wall / results[-1].num_steps * 1e3, results[-1].final_time / wall, error * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", type=Path, help="write the result into this page's generated block")
    arguments = parser.parse_args()
    scenario = load_scenario("paper_multibody")
    lines = [
        f"The plant block alone under a fixed command: {plant_block_alone(scenario):.3f} ms per plant step.",
        "",
        "| controller sample period | log period | ms per plant step | real-time factor | tracking error (mm) |",
        "|---|---|---|---|---|",
    ]
    variants = [(0.01, 0.02), (0.005, 0.02), (0.001, 0.02), (0.01, 0.01)]
    for sample_period, log_period in variants:
        controller = dataclasses.replace(scenario.controller, sample_period=sample_period)
        variant = dataclasses.replace(scenario, controller=controller, log_period=log_period)
        per_step, factor, error = whole_run(variant)
        lines.append(
            f"| {sample_period * 1e3:g} ms | {log_period * 1e3:g} ms | {per_step:.3f} | {factor:.2f} | {error:.3g} |"
        )
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if arguments.markdown:
        print(f"wrote it into {write_generated_block(arguments.markdown, 'multibody-time-budget', text)}")


if __name__ == "__main__":
    main()
