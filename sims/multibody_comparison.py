"""Both plants on a multibody scenario: the requirement table, the comparison table and figure.

Run:  python sims/multibody_comparison.py [--scenario NAME] [--markdown docs/multibody.md] [--figure FILE]
      python sims/multibody_comparison.py --readme README.md

Simulates ``paper_multibody`` (or ``--scenario``, for example ``diff_drive_multibody``)
on the kinematic and on the multibody plant (as ``roverarm-drake compare`` does),
prints the multibody run's numbers against their requirements and both runs side
by side and, with --markdown, writes the two tables into that page's
``multibody-requirements`` and ``multibody-comparison`` generated blocks (for
another scenario, ``multibody-requirements-NAME`` and ``multibody-comparison-NAME``).
With --readme it runs both shipped physical rovers instead and writes their targets
table into that page's ``multibody-targets`` block.
"""

import argparse
from pathlib import Path

from roverarm_drake.apps.doc_blocks import write_generated_block
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.run.comparison import (
    comparison_table,
    largest_p_distance,
    plot_comparison,
    requirements_rows,
    rover_targets_table,
)
from roverarm_drake.run.results import summarize
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import load_scenario

DEFAULT = "paper_multibody"
#: The shipped physical rovers of the README's targets table, by column heading.
ROVERS = {
    "car-like (`paper_multibody`)": "paper_multibody",
    "differential drive (`diff_drive_multibody`)": "diff_drive_multibody",
}


def both_plants(name: str) -> dict:
    """The scenario ``name`` simulated on the kinematic and on the multibody plant, by plant."""
    scenario = load_scenario(name)
    return {
        "kinematic": simulate(scenario, name=name, plant="kinematic"),
        "multibody": simulate(scenario, name=name, plant="multibody", make_diagram=make_multibody_diagram),
    }


def write_readme_table(page: Path) -> None:
    """Both shipped physical rovers against their targets, into ``page``'s ``multibody-targets`` block."""
    columns = {}
    for heading, name in ROVERS.items():
        runs = both_plants(name)
        columns[heading] = (summarize(runs["multibody"]), largest_p_distance(runs["kinematic"], runs["multibody"]))
    table = rover_targets_table(columns)
    print(table, end="")
    print(f"wrote the table into {write_generated_block(page, 'multibody-targets', table)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=DEFAULT, help=f"a shipped multibody scenario (default {DEFAULT})")
    parser.add_argument("--markdown", type=Path, help="write the tables into this page's generated blocks")
    parser.add_argument("--figure", type=Path, help="draw the comparison figure into this PNG file")
    parser.add_argument("--readme", type=Path, help="write both physical rovers' targets table into this page")
    arguments = parser.parse_args()
    if arguments.readme:
        write_readme_table(arguments.readme)
        return
    name = arguments.scenario
    runs = both_plants(name)
    header = f"| quantity ({name}.yaml, multibody plant) | required | measured |\n|---|---|---|\n"
    suffix = "" if name == DEFAULT else f"-{name}"
    summaries = {plant: summarize(result) for plant, result in runs.items()}
    requirements = header + "\n".join(requirements_rows(summaries["multibody"])) + "\n"
    comparison = comparison_table(summaries)
    print(requirements + "\n" + comparison)
    if arguments.markdown:
        write_generated_block(arguments.markdown, f"multibody-requirements{suffix}", requirements)
        written = write_generated_block(arguments.markdown, f"multibody-comparison{suffix}", comparison)
        print(f"wrote the tables into {written}")
    if arguments.figure:
        print(f"wrote {plot_comparison(runs, arguments.figure)}")


if __name__ == "__main__":
    main()
