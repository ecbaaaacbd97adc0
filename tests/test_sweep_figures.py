"""The sweep's success-by-parameter figure: units, readable bin labels, no line across a bin without runs."""

from __future__ import annotations

import numpy as np
import pytest

from roverarm_drake.apps.study.report import paired_times_figure, plot_paired_times, success_by_parameter_figure
from roverarm_drake.apps.study.spec import parse_spec

from .test_sweep_cli import TINY
from .test_sweep_store import _row

SPEC = parse_spec(TINY)


@pytest.fixture(scope="module")
def rows() -> list[dict]:
    """60 samples under dls and qp: a heading offset in [-0.6, 0.6] rad with no draw in one bin, two steering
    limits, two solvers and 2 to 4 links."""
    generator = np.random.default_rng(0)
    offsets = generator.uniform(-0.6, 0.6, 60)
    offsets[(offsets > -0.2) & (offsets < 0.0)] = 0.5  # the third of six equal bins gets no run
    offsets[:2] = (-0.6, 0.6)  # the range's ends, so that the bins are those
    made = []
    for sample, offset in enumerate(offsets):
        for variant in ("dls", "qp"):
            row = _row(sample, variant, success=bool(generator.random() < 0.6), time_to_target=1.0 + 0.01 * sample)
            row["parameters"] = {
                "reaching.heading_offset": float(offset),
                "limits.max_steering_angle": (0.6, 2.0)[sample % 2],
                "controller.solver": ("dls", "qp")[sample % 2],
                "reaching.num_links": 2 + sample % 3,
            }
            made.append(row)
    return made


@pytest.fixture(scope="module")
def panels(rows) -> dict:
    figure = success_by_parameter_figure(SPEC, rows)
    return {axis.get_xlabel(): axis for axis in figure.axes}


def test_each_panel_names_its_parameter_with_its_unit(panels):
    assert set(panels) == {
        "reaching.heading_offset (rad)",
        "limits.max_steering_angle (rad)",
        "controller.solver",  # a category: no unit
        "reaching.num_links (count)",
    }
    for axis in panels.values():
        assert "success rate" in axis.get_ylabel() or axis.get_ylabel() == ""


def test_bin_labels_are_short_lines_with_their_runs_and_a_minus_sign(panels):
    axis = panels["reaching.heading_offset (rad)"]
    labels = [tick.get_text() for tick in axis.get_xticklabels()]
    assert len(labels) == 6 and labels[0].startswith("\u22120.6 to\n\u22120.4")
    assert all(tick.get_rotation() == 0 for tick in axis.get_xticklabels())
    for label in labels:
        assert "--" not in label and max(len(line) for line in label.splitlines()) <= 12, label
    assert labels[2].endswith("(0 runs)")
    runs = sum(int(label.rsplit("(", 1)[1].split()[0]) for label in labels)
    assert runs == 60  # runs per variant, each sample once


def _drawn_lines(axis) -> list:
    return [line for line in axis.get_lines() if line.get_linestyle() not in ("None", "none", "")]


def test_no_line_crosses_a_bin_without_runs_and_categories_are_not_joined(panels):
    axis = panels["reaching.heading_offset (rad)"]
    lines = _drawn_lines(axis)
    assert lines, "numbers are joined bin to bin"
    for line in lines:
        x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        assert np.all(np.isfinite(y)) and np.all((y >= 0) & (y <= 1))
        bins = np.round(x).astype(int)
        assert 2 not in bins and np.all(np.diff(bins) == 1), bins  # consecutive bins, none over the empty one
    assert _drawn_lines(panels["controller.solver"]) == []


def test_the_paired_figure_names_its_quantities_and_units(rows, tmp_path):
    (axis,) = paired_times_figure(SPEC, rows).axes
    assert axis.get_xlabel() == "time to target under dls (s)"
    assert axis.get_ylabel() == "time to target under qp (s)"
    assert plot_paired_times(SPEC, rows, tmp_path / "paired.png").read_bytes()[:4] == b"\x89PNG"
