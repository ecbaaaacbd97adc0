"""The figures' text and drawing order: legends by column name, every axis with its quantity and unit,
the desired paths drawn over the actual ones."""

from __future__ import annotations

import re

import pytest

from roverarm_drake.run.plotting import FIGURE_FILES, make_figures
from roverarm_drake.run.results import task_column_names

#: A label that states a unit: "quantity (unit)".
WITH_UNIT = re.compile(r"^\S.* \((cm|deg|deg/s|cm/s|s|rad/s|m|rad|cm\^2|[^()]+)\)$")


@pytest.fixture(scope="module")
def paper_figures(simulate_scenario):
    result = simulate_scenario("paper")
    return result, make_figures(result)


def test_the_extra_tasks_are_named_by_their_columns(paper_figures):
    result, figures = paper_figures
    (axes,) = figures["3b"].axes
    labels = [text.get_text() for text in axes.get_legend().get_texts()]
    assert labels == [f"{name} (deg)" for name in task_column_names(result.tasks)] + ["desired"], labels
    assert labels[:2] == ["RoverHeading (deg)", "ElbowAngle_2 (deg)"]
    assert not any("(" in label.split(" ")[0] for label in labels)  # no repr like RoverHeading()
    assert axes.get_ylabel() == "extra task value (deg)"


def test_every_axis_says_its_quantity_and_unit(paper_figures, simulate_scenario):
    _, figures = paper_figures
    differential = make_figures(simulate_scenario("diff_drive"))
    assert set(figures) == set(FIGURE_FILES)
    for figure in [*figures.values(), differential["controls"]]:
        for axes in figure.axes:
            assert WITH_UNIT.match(axes.get_ylabel()), axes.get_ylabel()
            shared = axes.get_shared_x_axes().get_siblings(axes)
            xlabels = [other.get_xlabel() for other in shared]
            assert any(WITH_UNIT.match(label) for label in xlabels), xlabels
    assert differential["controls"].axes[1].get_ylabel() == "yaw rate omega (deg/s)"
    assert figures["controls"].axes[1].get_ylabel() == "steering angle gamma (deg)"


def test_the_desired_paths_are_drawn_dashed_over_the_actual_ones(paper_figures):
    result, figures = paper_figures
    for key, actual_of in (("3a", lambda line: line.get_label() == "end effector E"), ("3b", None)):
        (axes,) = figures[key].axes
        lines = [line for line in axes.get_lines() if len(line.get_xdata()) == len(result.times)]
        desired = [line for line in lines if line.get_linestyle() == "--"]
        actual = [line for line in lines if line.get_linestyle() == "-" and (actual_of is None or actual_of(line))]
        assert desired and actual, key
        assert min(line.get_zorder() for line in desired) > max(line.get_zorder() for line in actual), key
        # A dashed line of another colour than the one under it: the desired path stays visible on it.
        assert all(line.get_color() == "k" for line in desired)
        assert all(line.get_color() != "k" for line in actual)


def test_microseconds_are_written_as_such_in_the_bench_tables_and_plot():
    """The tables and targets of docs/performance.md, from docs/bench.json: µs, never "us"."""
    from roverarm_drake.apps.bench_report import tables_from_json

    from .conftest import REPO

    tables = tables_from_json(REPO / "docs" / "bench.json")
    assert "µs" in tables and not re.search(r"(?<![A-Za-z_])us(?![A-Za-z_])", tables), tables
