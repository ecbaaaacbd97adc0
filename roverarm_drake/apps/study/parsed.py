"""Scenario text parsed once per process: the runs of a sweep that share a text share its parse.

A reaching task's text is parsed to check its start, and then again to run it, once for each
variant; :func:`parse_scenario_once` parses the last few texts once and hands out copies.
"""

from __future__ import annotations

import copy
import functools

from roverarm_drake.scenario.schema import Scenario, parse_scenario

#: Texts whose parse is kept (a sweep's run needs only its own, and its task's).
KEPT_TEXTS = 8


@functools.lru_cache(maxsize=KEPT_TEXTS)
def _parsed(text: str) -> Scenario:
    return parse_scenario(text)


def parse_scenario_once(text: str) -> Scenario:
    """:func:`~roverarm_drake.scenario.schema.parse_scenario` of ``text``: a copy of the kept parse when the
    text was parsed lately, so no caller sees another's changes. A refused text is parsed again each
    time, and raises the same :class:`~roverarm_drake.scenario.schema.ScenarioError`."""
    return copy.deepcopy(_parsed(text))
