"""Regenerate every committed artifact: diagrams, SDFormat models, figures and the generated doc tables.

Run:  python sims/regenerate_artifacts.py [--bench] [--time-budget]

Runs, from the repository root, the commands that write each artifact:

- ``roverarm-drake diagrams --out diagrams`` (``.dot``, and ``.svg`` with Graphviz);
- ``roverarm-drake model paper_multibody`` into ``roverarm_drake/multibody/models/``;
- ``sims/make_figures.py``, ``sims/capabilities.py`` and ``sims/multibody_comparison.py`` (also the README's table)
  into ``docs/figures/`` and the generated blocks of ``docs/capabilities.md`` and ``docs/multibody.md``;
- ``sims/reproduce_paper.py`` into the generated block of ``docs/reproduction.md``;
- ``sims/tip_only_figure.py`` into ``docs/figures/sweep_reaching_planar_why.png`` (docs/sweeps.md);
- the Meshcat screenshot ``docs/figures/paper_multibody_meshcat.png`` (when Chromium is installed);
- the tables of ``docs/performance.md`` from the committed ``docs/bench.json``.

With ``--bench`` it first measures the full benchmark (about a minute on 2 cores;
run it on an idle machine), replacing ``docs/bench.json`` and
``docs/figures/controller_step_vs_n.png``. With ``--time-budget`` it also measures
``sims/multibody_time_budget.py`` into ``docs/multibody.md``. Both are timings, so
they are left out by default.
"""

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
FIGURES = DOCS / "figures"
MODELS = ROOT / "roverarm_drake" / "multibody" / "models"
CLI = [sys.executable, "-m", "roverarm_drake"]


def run(*command: object) -> None:
    """Run one command (its words as arguments) from the repository root, echoing it; stop on failure."""
    print("+", " ".join(str(part) for part in command), flush=True)
    subprocess.run([str(part) for part in command], cwd=ROOT, check=True)


def meshcat_screenshot(scratch: Path) -> None:
    """Record the multibody run as HTML and let headless Chromium draw it into docs/figures/."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        print("chromium is not installed: kept docs/figures/paper_multibody_meshcat.png as it is")
        return
    html = scratch / "animation.html"
    out = scratch / "meshcat"
    run(*CLI, "simulate", "paper_multibody", "--plant", "multibody", "--no-figures", "--out", out, "--html", html)
    screenshot = scratch / "meshcat.png"
    browser = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader"]
    browser += ["--window-size=800,600", "--virtual-time-budget=5000", f"--screenshot={screenshot}", html.as_uri()]
    try:
        subprocess.run([str(part) for part in browser], check=True, capture_output=True, timeout=120)
    except (subprocess.SubprocessError, OSError) as error:
        print(f"chromium did not draw the screenshot ({error}): kept the committed one")
        return
    shutil.copyfile(screenshot, FIGURES / "paper_multibody_meshcat.png")
    print(f"wrote {FIGURES / 'paper_multibody_meshcat.png'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bench", action="store_true", help="also measure the full benchmark (docs/bench.json)")
    parser.add_argument("--time-budget", action="store_true", help="also measure the multibody time budget")
    arguments = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="roverarm-artifacts-") as name:
        scratch = Path(name)
        run(*CLI, "diagrams", "--out", "diagrams")
        run(*CLI, "model", "paper_multibody", "--out", MODELS / "paper_multibody_rover.sdf")
        run(*CLI, "model", "paper_multibody", "--ground", "--out", MODELS / "ground.sdf")
        run(sys.executable, "sims/make_figures.py", "--out", FIGURES)
        reproduction = scratch / "reproduction"
        run(
            sys.executable,
            "sims/reproduce_paper.py",
            "--out",
            reproduction,
            "--no-figures",
            "--markdown",
            DOCS / "reproduction.md",
        )
        run(sys.executable, "sims/capabilities.py", "--figures", FIGURES, "--markdown", DOCS / "capabilities.md")
        run(sys.executable, "sims/tip_only_figure.py", "--out", FIGURES / "sweep_reaching_planar_why.png")
        comparison = FIGURES / "paper_multibody_comparison.png"
        run(sys.executable, "sims/multibody_comparison.py", "--markdown", DOCS / "multibody.md", "--figure", comparison)
        run(sys.executable, "sims/multibody_comparison.py", "--readme", ROOT / "README.md")
        from roverarm_drake.model.multibody_arm import installed_packages

        if "example-robot-data" in installed_packages():  # the Panda's and TIAGo's tables need the robots extra
            for robot in ("panda_on_diff_drive_multibody", "tiago_reach_multibody"):
                scenario = ("--scenario", robot)
                run(sys.executable, "sims/multibody_comparison.py", *scenario, "--markdown", DOCS / "multibody.md")
        meshcat_screenshot(scratch)
        if arguments.time_budget:
            run(sys.executable, "sims/multibody_time_budget.py", "--markdown", DOCS / "multibody.md")
        if arguments.bench:
            run(*CLI, "bench", "--out", scratch / "bench", "--markdown", DOCS / "performance.md")
            shutil.copyfile(scratch / "bench" / "bench.json", DOCS / "bench.json")
            shutil.copyfile(scratch / "bench" / "controller_step_vs_n.png", FIGURES / "controller_step_vs_n.png")
            print(f"wrote {DOCS / 'bench.json'} and {FIGURES / 'controller_step_vs_n.png'}")
        else:
            # The committed measurement, written out again by the same generator as the bench's own tables.
            from roverarm_drake.apps.bench_report import tables_from_json, write_markdown_page

            page = write_markdown_page(tables_from_json(DOCS / "bench.json"), DOCS / "performance.md")
            print(f"wrote the tables of {DOCS / 'bench.json'} into {page}")


if __name__ == "__main__":
    main()
