"""load_yaml_data reads YAML as pydrake's yaml_load does (the sweep's fast parse of each run's text)."""

from pathlib import Path

import pytest
import yaml
from pydrake.common.yaml import yaml_load

from roverarm_drake.scenario.yaml_data import load_yaml_data

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted([*ROOT.glob("roverarm_drake/scenarios/*.yaml"), *ROOT.glob("sims/**/*.yaml")])


@pytest.mark.parametrize("path", SHIPPED, ids=lambda path: path.name)
def test_same_data_as_pydrake_on_shipped_yaml(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    expected = yaml_load(data=text)
    got = load_yaml_data(text)
    assert got == expected
    assert repr(got) == repr(expected)  # the same types and key order, floats to the last bit


def test_tags_underscore_keys_and_scalars() -> None:
    text = (
        "_anchor: &a {x: 1}\n"
        "drive: !Ackermann {length: 0.3, rates: [1e-05, 2.5, .inf]}\n"
        "names: [yes, 'no', ~, 0x10]\n"
        "copy: *a\n"
    )
    expected = yaml_load(data=text)
    assert load_yaml_data(text) == expected
    assert load_yaml_data(text)["drive"]["_tag"] == "!Ackermann"
    assert "_anchor" not in load_yaml_data(text)


def test_bad_yaml_raises_yaml_error() -> None:
    with pytest.raises(yaml.YAMLError):
        load_yaml_data("a: [1, 2\n")
