"""Reproduce the simulation of section 3 of the paper, with the paper's Euler and with RK3.

Run:  python sims/reproduce_paper.py [--out results/reproduction] [--no-figures] [--markdown docs/reproduction.md]

Writes each run's trajectory.csv, summary.json and Figures 3a-3d, prints the
reproduction table and, with --markdown, writes it into that page's
``reproduction`` generated block.
"""

import argparse
from pathlib import Path

from roverarm_drake.apps.doc_blocks import write_generated_block
from roverarm_drake.run.plotting import plot_figures
from roverarm_drake.run.reproduction import BLOCK_NAME, format_table, run_reproduction
from roverarm_drake.run.results import summarize, write_summary_json, write_trajectory_csv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/reproduction", help="output folder")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument("--markdown", type=Path, help="write the table into this page's generated block")
    arguments = parser.parse_args()
    rows = []
    for result, row in run_reproduction():
        folder = Path(arguments.out) / result.scenario_name
        write_trajectory_csv(result, folder / "trajectory.csv")
        write_summary_json(summarize(result), folder / "summary.json")
        if not arguments.no_figures:
            plot_figures(result, folder)
        rows.append(row)
    table = format_table(rows)
    print(table)
    if arguments.markdown:
        print(f"wrote the table into {write_generated_block(arguments.markdown, BLOCK_NAME, table)}")


if __name__ == "__main__":
    main()
