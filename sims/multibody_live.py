"""Watch the physical rover live in Meshcat: the paper's motion on the multibody plant.

Run:  python sims/multibody_live.py [--scenario paper_multibody] [--duration S] [--realtime-rate 1.0]
It prints the Meshcat URL (http://localhost:7000 or the next free port). In a terminal it
waits for Enter before the run (open the URL first) and again after it, while the browser
can replay the run ("Open Controls", then "Animations"); the server stops when the script
exits. Without a terminal on standard input it runs at once and then exits, or keeps the
server for ``--linger`` seconds. For an offline HTML file of a run, use the CLI's --html.
"""

import argparse
import math
import sys
import time

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.run.visualization import start_quiet_meshcat
from roverarm_drake.scenario.schema import ScenarioError, load_scenario


def _wait_for_enter(prompt: str) -> None:
    try:
        input(prompt)
    except EOFError:  # standard input closed: nothing more to wait for
        print()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_multibody")
    parser.add_argument("--duration", type=float, help="simulated time (s); default: the scenario's")
    parser.add_argument("--realtime-rate", type=float, default=1.0, help="0 runs as fast as possible")
    parser.add_argument(
        "--linger",
        type=float,
        default=0.0,
        help="without a terminal: keep the Meshcat server this many seconds after the run (default 0: exit at once)",
    )
    arguments = parser.parse_args()
    if not (math.isfinite(arguments.linger) and arguments.linger >= 0):
        parser.error(f"--linger: must be a finite number >= 0 s, got {arguments.linger}")
    try:
        scenario = load_scenario(arguments.scenario)
    except ScenarioError as error:
        parser.error(str(error))
    interactive = sys.stdin.isatty()

    meshcat = start_quiet_meshcat()
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    if interactive:
        _wait_for_enter("Open the URL in a browser, then press Enter to start the run... ")
    built = make_multibody_diagram(scenario, meshcat=meshcat)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    simulator.set_target_realtime_rate(arguments.realtime_rate)
    built.visualizer.StartRecording()
    simulator.AdvanceTo(arguments.duration or scenario.simulation_duration)
    built.visualizer.StopRecording()
    built.visualizer.PublishRecording()  # a browser that connects now can still replay the run
    context = simulator.get_context()
    tip = built.plant.GetOutputPort("end_effector_position").Eval(built.plant.GetMyContextFromRoot(context))
    print(f"t = {context.get_time():.3f} s, end-effector at x_e = {tip[0]:.4f} m, y_e = {tip[1]:.4f} m", flush=True)

    if interactive:
        _wait_for_enter("Press Enter to stop the Meshcat server and exit... ")
    elif arguments.linger > 0:
        print(f"No terminal to wait on: keeping the Meshcat server for {arguments.linger:g} s.", flush=True)
        time.sleep(arguments.linger)
    else:
        print("No terminal to wait on: exiting now, and the Meshcat server with it (--linger S keeps it S s).")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        print("\nInterrupted: the Meshcat server stops.", file=sys.stderr)
        sys.exit(130)
