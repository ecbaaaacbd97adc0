"""Regenerate the figures the README shows (docs/figures/), from the shipped scenarios.

Run:  python sims/make_readme_figures.py
"""

from pathlib import Path

from roverarm_drake.plotting import plot_figures
from roverarm_drake.scenario import load_scenario
from roverarm_drake.simulation import simulate

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


def main() -> None:
    for name in ("paper", "three_link"):
        for path in plot_figures(simulate(load_scenario(name), name=name), FIGURES, prefix=f"{name}_"):
            print(f"wrote {path}")


if __name__ == "__main__":
    main()
