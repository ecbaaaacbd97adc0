"""A three-link arm on a rover, built and simulated through the public Python API.

Run:  python sims/three_link_arm.py [--duration 4.0] [--out results/three_link]

Loads sims/scenarios/three_link.yaml, builds the diagram by hand (source,
controller, kinematic plant), simulates it with the scenario's integrator and
prints how close each task came to its target.
"""

import argparse
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from roverarm_drake import load_scenario, make_kinematic_diagram
from roverarm_drake.run.plotting import plot_figures
from roverarm_drake.run.results import summarize, write_summary_json, write_trajectory_csv
from roverarm_drake.run.simulation import simulate

SCENARIO = Path(__file__).parent / "scenarios" / "three_link.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None, help="simulated time (s)")
    parser.add_argument("--out", default=None, help="write trajectory, summary and figures here")
    arguments = parser.parse_args()
    scenario = load_scenario(SCENARIO)
    duration = arguments.duration or scenario.simulation_duration

    # The diagram by hand, the way a user would drive it.
    built = make_kinematic_diagram(scenario)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    simulator.AdvanceTo(duration)
    controller_context = built.controller.GetMyContextFromRoot(simulator.get_context())
    task = built.controller.GetOutputPort("task").Eval(controller_context)
    target = np.array([*scenario.motion.end_effector_target, *scenario.motion.extra_task_target])
    print(f"three-link arm after {duration:g} s:")
    names = ["x_e (m)", "y_e (m)"] + [f"{t.label} (rad)" for t in scenario.extra_tasks]
    for name, value, goal in zip(names, task, target, strict=True):
        print(f"  {name:24s} {value:+.6f}   target {goal:+.6f}   error {value - goal:+.2e}")

    if arguments.out:
        result = simulate(scenario, name="three_link", duration=duration)
        folder = Path(arguments.out)
        write_trajectory_csv(result, folder / "trajectory.csv")
        write_summary_json(summarize(result), folder / "summary.json")
        plot_figures(result, folder)


if __name__ == "__main__":
    main()
