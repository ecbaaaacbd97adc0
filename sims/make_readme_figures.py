"""Regenerate the figures the README shows (docs/figures/), from the shipped scenarios.

Run:  python sims/make_readme_figures.py
"""

from pathlib import Path

from roverarm_drake.comparison import plot_comparison
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.plotting import plot_figures
from roverarm_drake.scenario import load_scenario
from roverarm_drake.simulation import simulate

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


def main() -> None:
    for name in ("paper", "three_link"):
        for path in plot_figures(simulate(load_scenario(name), name=name), FIGURES, prefix=f"{name}_"):
            print(f"wrote {path}")
    scenario = load_scenario("paper_multibody")
    runs = {
        "kinematic": simulate(scenario, name="paper_multibody"),
        "multibody": simulate(scenario, name="paper_multibody", plant="multibody", make_diagram=make_multibody_diagram),
    }
    print(f"wrote {plot_comparison(runs, FIGURES / 'paper_multibody_comparison.png')}")


if __name__ == "__main__":
    main()
