"""The README's Python examples run as written."""

from __future__ import annotations

import re

import pytest

from .conftest import REPO

BLOCKS = re.findall(r"```python\n(.*?)```", (REPO / "README.md").read_text(), flags=re.S)


@pytest.mark.parametrize("block", BLOCKS, ids=[f"block{k}" for k in range(len(BLOCKS))])
def test_readme_example_runs(block):
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    if "log" in namespace:
        # The retuned run ends at the target.
        assert abs(namespace["log"].data()[0, -1] - 0.6518) < 1e-5
    if "controller" in namespace and "geometry" in namespace:
        assert namespace["controller"].law.num_rows == 5
