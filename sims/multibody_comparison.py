"""Both plants on the multibody paper scenario: the requirement table, the comparison table and figure.

Run:  python sims/multibody_comparison.py [--markdown docs/multibody.md] [--figure FILE]

Simulates ``paper_multibody`` on the kinematic and on the multibody plant (as
``roverarm-drake compare`` does), prints the multibody run's numbers against
their requirements and both runs side by side and, with --markdown, writes the
two tables into that page's ``multibody-requirements`` and
``multibody-comparison`` generated blocks.
"""

import argparse
from pathlib import Path

from roverarm_drake.comparison import comparison_table, plot_comparison, requirements_rows
from roverarm_drake.doc_blocks import write_generated_block
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.results import summarize
from roverarm_drake.scenario import load_scenario
from roverarm_drake.simulation import simulate

REQUIREMENTS_HEADER = "| quantity (paper_multibody.yaml, multibody plant) | required | measured |\n|---|---|---|\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", type=Path, help="write the tables into this page's generated blocks")
    parser.add_argument("--figure", type=Path, help="draw the comparison figure into this PNG file")
    arguments = parser.parse_args()
    scenario = load_scenario("paper_multibody")
    runs = {
        "kinematic": simulate(scenario, name="paper_multibody", plant="kinematic"),
        "multibody": simulate(scenario, name="paper_multibody", plant="multibody", make_diagram=make_multibody_diagram),
    }
    summaries = {plant: summarize(result) for plant, result in runs.items()}
    requirements = REQUIREMENTS_HEADER + "\n".join(requirements_rows(summaries["multibody"])) + "\n"
    comparison = comparison_table(summaries)
    print(requirements + "\n" + comparison)
    if arguments.markdown:
        write_generated_block(arguments.markdown, "multibody-requirements", requirements)
        print(f"wrote the tables into {write_generated_block(arguments.markdown, 'multibody-comparison', comparison)}")
    if arguments.figure:
        print(f"wrote {plot_comparison(runs, arguments.figure)}")


if __name__ == "__main__":
    main()
