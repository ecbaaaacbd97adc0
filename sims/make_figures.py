"""Draw the paper's and the three-link arm's figures (3a-3d and the rover controls) into docs/figures/.

Run:  python sims/make_figures.py [--out docs/figures]
"""

import argparse
from pathlib import Path

from roverarm_drake.run.plotting import plot_figures
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import load_scenario

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=FIGURES, help="output folder")
    arguments = parser.parse_args()
    for name in ("paper", "three_link"):
        for path in plot_figures(simulate(load_scenario(name), name=name), arguments.out, prefix=f"{name}_"):
            print(f"wrote {path}")


if __name__ == "__main__":
    main()
