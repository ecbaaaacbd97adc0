"""docs/cli.md names every command of ``roverarm-drake``, each option of it, and the exit statuses of ``sweep``."""

from __future__ import annotations

import argparse
import re

import pytest

from roverarm_drake.apps.cli import make_parser

from .conftest import REPO

PAGE = (REPO / "docs" / "cli.md").read_text()


def _commands() -> dict[str, argparse.ArgumentParser]:
    (commands,) = [a for a in make_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(commands.choices)


@pytest.mark.parametrize("command", sorted(_commands()))
def test_the_page_gives_each_command_its_usage_line_and_each_of_its_options(command):
    usage = re.search(r"^roverarm-drake " + command + r" .*$", PAGE, flags=re.MULTILINE)
    assert usage, f"docs/cli.md has no usage line for {command}"
    options = [o for a in _commands()[command]._actions for o in a.option_strings if o not in ("-h", "--help")]
    for option in options:
        assert option in usage.group(0), f"{command} {option} is not in its usage line"
        assert f"`{option}" in PAGE, f"docs/cli.md does not describe {command} {option}"


def test_the_page_gives_the_exit_statuses_of_sweep():
    section = PAGE.split("## sweep", 1)[1].split("\n## ", 1)[0]
    statuses = re.findall(r"^\| (\d+) \|", section, flags=re.MULTILINE)
    assert statuses == ["0", "1", "2", "130"], statuses
