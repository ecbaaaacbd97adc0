"""The docs pages: generated blocks equal what their generators give, and every referenced file exists.

The prose is not tested; the tables between ``<!-- begin generated: NAME -->`` and
``<!-- end generated -->`` are, against the generator that writes them.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from roverarm_drake.apps.bench_report import (
    BLOCK_NAME,
    add_ratios,
    markdown_tables,
    tables_from_json,
    write_markdown_page,
)
from roverarm_drake.apps.doc_blocks import (
    block_names,
    generated_block,
    replace_generated_block,
    write_generated_block,
)
from roverarm_drake.run.reproduction import format_table, reproduction_row

from .conftest import REPO, SCENARIOS, assert_one_line_error, missing_model_packages

DOCS = REPO / "docs"
PAGE = """# A page

Prose before.

<!-- begin generated: table -->
| old |
<!-- end generated -->

Prose after.
"""


def _page(name: str) -> str:
    return (DOCS / name).read_text()


NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def assert_same_numbers(committed: str, generated: str, rel: float = 0.02, tiny: float = 1e-6) -> None:
    """The same text around the numbers, and each number within ``rel`` (values below ``tiny`` agree as round-off).

    The tolerance absorbs the last printed digit changing between Drake versions and platforms.
    """
    assert NUMBER.sub("#", committed) == NUMBER.sub("#", generated), (committed, generated)
    for a, b in zip(NUMBER.findall(committed), NUMBER.findall(generated), strict=True):
        assert math.isclose(float(a), float(b), rel_tol=rel, abs_tol=tiny), (a, b, generated)


def _table_rows(block: str) -> dict[str, list[str]]:
    """Table rows of a markdown block, by their first cell."""
    rows = {}
    for line in block.splitlines():
        if line.startswith("|") and not line.startswith("|---"):
            cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
            rows[cells[0]] = cells
    return rows


def test_a_block_is_replaced_and_the_prose_kept(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(PAGE)
    write_generated_block(page, "table", "| new |\n|---|\n| 1 |")
    text = page.read_text()
    assert generated_block(text, "table") == "| new |\n|---|\n| 1 |\n"
    assert text.startswith("# A page\n\nProse before.\n\n") and text.endswith("\n\nProse after.\n")
    assert replace_generated_block(text, "table", "| new |\n|---|\n| 1 |\n") == text
    assert block_names(text) == ["table"]
    with pytest.raises(KeyError, match="missing"):
        replace_generated_block(text, "missing", "x")


def test_every_docs_block_is_closed():
    for page in [REPO / "README.md", *DOCS.glob("*.md")]:
        text = page.read_text()
        for name in block_names(text):
            generated_block(text, name)  # raises when the end marker is missing
        assert text.splitlines().count("<!-- end generated -->") == len(block_names(text)), page


def test_performance_tables_are_those_of_docs_bench_json():
    """docs/performance.md quotes the committed benchmark run, as the bench's own generator writes it."""
    data = json.loads((DOCS / "bench.json").read_text())
    targets = data.pop("targets")
    tables = markdown_tables(add_ratios(data))
    assert data["targets"] == targets, "docs/bench.json's targets are not what its figures give"
    assert generated_block(_page("performance.md"), BLOCK_NAME) == tables
    assert tables_from_json(DOCS / "bench.json") == tables


def test_bench_generator_writes_the_tables_into_a_page(tmp_path):
    page = tmp_path / "performance.md"
    page.write_text(PAGE.replace("generated: table", f"generated: {BLOCK_NAME}"))
    tables = tables_from_json(DOCS / "bench.json")
    write_markdown_page(tables, page)
    assert generated_block(page.read_text(), BLOCK_NAME) == tables
    assert "| n | pure solve | port evaluation |" in tables


def test_bench_refuses_a_page_without_its_block_before_measuring(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(PAGE)
    out = tmp_path / "out"
    completed = subprocess.run(
        [sys.executable, "-m", "roverarm_drake", "bench", "--out", str(out), "--quick", "--markdown", str(page)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert_one_line_error(completed, "--markdown")
    assert not out.exists() and page.read_text() == PAGE


@pytest.mark.parametrize("run", ["paper_rk3", "paper_euler"])
def test_reproduction_table_states_the_current_numbers(run, request):
    """docs/reproduction.md's table is the generator's output for the current code (wall time aside)."""
    result = request.getfixturevalue(run)
    row = reproduction_row(result)
    committed = _table_rows(generated_block(_page("reproduction.md"), "reproduction"))[result.scenario_name]
    generated = _table_rows(format_table([row]))[result.scenario_name]
    # Every cell but the wall time; the residuals are round-off, so any value below 1e-14 agrees.
    assert_same_numbers(" | ".join(committed[:-1]), " | ".join(generated[:-1]), tiny=1e-14)
    assert re.fullmatch(r"[0-9.]+", committed[-1])
    # The numbers the issue asks for, as the table states them (mm, deg).
    if result.scenario_name == "paper":
        assert float(committed[2]) < 0.01 and float(committed[4]) < 0.01
        assert_allclose([float(committed[5]), float(committed[6])], [30.0, 90.0], atol=1e-3)


def _rewritten_by(script: str, name: str, folder: Path, option: str = "--markdown") -> Path:
    """A copy of docs/``name`` (of the README for ``README.md``) in ``folder``, rewritten by
    ``sims/script --markdown`` (or ``option``)."""
    page = folder / name
    page.write_text((REPO / name).read_text() if name == "README.md" else _page(name))
    completed = subprocess.run(
        [sys.executable, str(REPO / "sims" / script), option, str(page)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stderr
    return page


def test_capabilities_table_is_what_the_script_writes(tmp_path):
    missing = sorted({name for path in SCENARIOS.glob("*.yaml") for name in missing_model_packages(path)})
    if missing:
        pytest.skip(f"the table has a row of every shipped scenario: needs {', '.join(missing)} (the robots extra)")
    page = _rewritten_by("capabilities.py", "capabilities.md", tmp_path)
    generated = generated_block(page.read_text(), "capabilities")
    assert_same_numbers(generated_block(_page("capabilities.md"), "capabilities"), generated, tiny=1e-8)
    # The table of every shipped scenario's exit status and verdict (errors near round-off agree below 1e-8).
    outcomes = generated_block(page.read_text(), "outcomes")
    assert_same_numbers(generated_block(_page("capabilities.md"), "outcomes"), outcomes, tiny=1e-8)
    shipped = {path.stem for path in (REPO / "sims" / "scenarios").glob("*.yaml")}
    assert {row.strip("`") for row in _table_rows(outcomes)} - {"scenario"} == shipped


def test_multibody_tables_are_what_the_script_writes(tmp_path):
    """sims/multibody_comparison.py rewrites both blocks of docs/multibody.md with the same numbers (timings aside)."""
    page = _rewritten_by("multibody_comparison.py", "multibody.md", tmp_path)
    written, committed = page.read_text(), _page("multibody.md")
    requirements = generated_block(written, "multibody-requirements")
    assert_same_numbers(generated_block(committed, "multibody-requirements"), requirements)
    measured = _table_rows(requirements)["E distance from the target 1 s after the motion ends"]
    assert float(measured[2].split()[0]) < 2.0  # the requirement the page states, in mm
    rows, committed_rows = (_table_rows(generated_block(text, "multibody-comparison")) for text in (written, committed))
    timings = {"wall time (s)", "real-time factor (simulated s per wall s)"}
    assert set(rows) == set(committed_rows)
    for label in set(rows) - timings:
        assert_same_numbers(" | ".join(committed_rows[label]), " | ".join(rows[label]), tiny=1e-9)


def test_the_readme_rover_targets_table_is_what_the_script_writes(tmp_path):
    """sims/multibody_comparison.py --readme rewrites the README's targets table with the same numbers."""
    page = _rewritten_by("multibody_comparison.py", "README.md", tmp_path, "--readme")
    written = generated_block(page.read_text(), "multibody-targets")
    assert_same_numbers(generated_block((REPO / "README.md").read_text(), "multibody-targets"), written)
    rows = _table_rows(written)
    assert set(rows) >= {"tip from the target 1 s after the motion", "P's path from the kinematic plant's"}
    for label in ("tip from the target 1 s after the motion", "P's path from the kinematic plant's"):
        assert all(float(cell.split()[0]) < 2.0 for cell in rows[label][2:]), label  # both rovers, in mm


def test_the_readme_study_table_is_the_one_of_docs_sweeps():
    """Both pages hold the block that ``roverarm-drake sweep`` wrote from the same stored runs: the same
    summary, the README's without the plots."""

    def block(text: str) -> list[str]:
        inside = text.split("<!-- sweep:reaching_planar -->", 1)[1].split("<!-- /sweep:reaching_planar -->", 1)[0]
        return [line for line in inside.splitlines() if line and not line.startswith("![")]

    readme, sweeps = block((REPO / "README.md").read_text()), block(_page("sweeps.md"))
    assert readme == sweeps and any(line.startswith("| tip_only |") for line in readme)


# References to files: markdown links, and backticked paths that name a file of the repository.
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")
PATH = re.compile(r"`((?:\.\./)?(?:sims|docs|diagrams|tests|roverarm_drake|\.ci)/[^`\s*{}]+)`")
MISSING_DOCS = re.compile(r"\bERRATA\b|\bDESIGN\.md|\.\./shared")


def _pages():
    return [REPO / "README.md", *sorted(DOCS.glob("*.md"))]


@pytest.mark.parametrize("page", _pages(), ids=lambda path: path.name)
def test_every_referenced_file_exists(page):
    text = page.read_text()
    missing = []
    for target in LINK.findall(text):
        if re.match(r"[a-z]+://", target):
            continue
        if not (page.parent / target).exists():
            missing.append(target)
    for target in PATH.findall(text):
        target = target.rstrip(".,;:")
        # Paths are written from the repository root, or relative to the page.
        if not ((REPO / target).exists() or (page.parent / target).exists()):
            missing.append(target)
    assert not missing, f"{page.name} refers to files the repository lacks: {missing}"


def test_no_tracked_file_cites_documents_outside_the_repository():
    tracked = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True).stdout
    offenders = []
    for name in tracked.splitlines():
        path = REPO / name
        if not path.is_file() or path.suffix in {".png", ".svg", ".json"} or name == "tests/test_docs.py":
            continue
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        offenders += [f"{name}: {match}" for match in MISSING_DOCS.findall(text)]
    assert not offenders, offenders


def test_the_reference_checks_catch_a_missing_file(tmp_path):
    """The two checks above fail on what they are meant to catch."""
    # The names are built from pieces, so that this file itself names no file outside the repository.
    errata, design, shared = "ERR" + "ATA", "DES" + "IGN.md", ".." + "/shared"
    text = f"see [the page](nothing_here.md), `sims/nothing_here.py` and {errata}.md item 3"
    assert LINK.findall(text) == ["nothing_here.md"]
    assert PATH.findall(text) == ["sims/nothing_here.py"]
    assert MISSING_DOCS.findall(text) == [errata]
    assert MISSING_DOCS.findall(f"{design} section 4, {shared}/paper") == [design, shared]
    assert not np.any([(tmp_path / "nothing_here.md").exists(), (REPO / "sims/nothing_here.py").exists()])


def test_readme_is_a_first_page_that_links_every_docs_page():
    readme = (REPO / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    linked = {target for target in LINK.findall(readme) if target.startswith("docs/") and target.endswith(".md")}
    assert linked == {f"docs/{page.name}" for page in DOCS.glob("*.md")}
    assert len(re.findall(r"!\[", readme)) == 1, "the README shows one figure"
