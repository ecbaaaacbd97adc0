"""Watch the physical rover live in Meshcat: the paper's motion on the multibody plant.

Run:  python sims/multibody_live.py [--scenario paper_multibody] [--duration S] [--realtime-rate 1.0]
then open the printed URL (http://localhost:7000) in a browser.
For an offline HTML file of the same run, use the CLI's --html instead.
"""

import argparse

from pydrake.geometry import StartMeshcat
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_multibody")
    parser.add_argument("--duration", type=float, help="simulated time (s); default: the scenario's")
    parser.add_argument("--realtime-rate", type=float, default=1.0, help="0 runs as fast as possible")
    arguments = parser.parse_args()

    scenario = load_scenario(arguments.scenario)
    meshcat = StartMeshcat()
    built = make_multibody_diagram(scenario, meshcat=meshcat)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    simulator.set_target_realtime_rate(arguments.realtime_rate)
    simulator.AdvanceTo(arguments.duration or scenario.simulation_duration)
    context = simulator.get_context()
    tip = built.plant.GetOutputPort("end_effector_position").Eval(built.plant.GetMyContextFromRoot(context))
    print(f"t = {context.get_time():.3f} s, end-effector at x_e = {tip[0]:.4f} m, y_e = {tip[1]:.4f} m")


if __name__ == "__main__":
    main()
