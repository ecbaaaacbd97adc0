"""The Python examples of the README and the docs pages run as written (their own asserts check the results)."""

from __future__ import annotations

import re

import pytest

from .conftest import REPO

PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
BLOCKS = [
    (page, block)
    for page in PAGES
    for block in re.findall(r"^```python\n(.*?)^```", page.read_text(), flags=re.S | re.M)
]


def test_the_pages_have_examples():
    assert {page.name for page, _ in BLOCKS} >= {"README.md", "api.md", "development.md"}
    # docs/api.md's gradient example: the blocks by name, and a Simulator_[AutoDiffXd] run.
    assert any(
        page.name == "api.md" and "GetSubsystemByName" in block and "Simulator_[AutoDiffXd]" in block
        for page, block in BLOCKS
    )


@pytest.mark.parametrize(("page", "block"), BLOCKS, ids=[f"{page.name}-{k}" for k, (page, _) in enumerate(BLOCKS)])
def test_example_runs(page, block):
    namespace: dict = {}
    exec(compile(block, str(page.relative_to(REPO)), "exec"), namespace)
    if "controller" in namespace and "geometry" in namespace:
        # docs/development.md: the new task is one more row of J.
        assert namespace["controller"].law.num_rows == 5
