"""The paper's simulation (section 3), run with both integrators, as one table.

Used by ``sims/reproduce_paper.py``, which writes the table into
``docs/reproduction.md``, and by the tests that keep that table true.
"""

from __future__ import annotations

import numpy as np

from roverarm_drake.run.results import summarize
from roverarm_drake.run.simulation import SimulationResult, integrator_label, simulate
from roverarm_drake.scenario.schema import load_scenario

#: Name of the generated block of ``docs/reproduction.md`` that holds the table.
BLOCK_NAME = "reproduction"

#: The two runs of the paper's case: the paper's fixed-step Euler, and error-controlled RK3.
PAPER_SCENARIOS = ("paper_euler", "paper")

TABLE_HEADER = (
    "| scenario | integrator | E error at tau (mm) | E error at 3 s (mm) | max distance from line (mm) "
    "| phi at tau (deg) | psi at tau (deg) | max abs NH residual (m/s) | max abs rear lateral speed (m/s) "
    "| steps | wall time (s) |"
)


def reproduction_row(result: SimulationResult) -> dict[str, float | str]:
    """The table's numbers for one run (SI inside, mm and deg for the table)."""
    summary = summarize(result)
    motion_end = np.asarray(summary["at_motion_end"]["task"])
    integrator = integrator_label(result.scenario, result.plant)
    return {
        "scenario": result.scenario_name,
        "integrator": integrator,
        "error_at_tau_mm": summary["at_motion_end"]["end_effector_error"] * 1e3,
        "error_at_end_mm": summary["at_final_time"]["end_effector_error"] * 1e3,
        "max_line_distance_mm": summary["max_path_deviation_from_straight_line"] * 1e3,
        "phi_at_tau_deg": float(np.degrees(motion_end[2])),
        "psi_at_tau_deg": float(np.degrees(motion_end[3])),
        "max_residual": summary["max_abs_nonholonomic_residual"],
        "max_lateral_speed": summary["max_abs_rear_axle_lateral_speed"],
        "steps": summary["num_steps"],
        "wall_time_s": summary["wall_time"],
    }


def format_row(row: dict[str, float | str]) -> str:
    """One markdown table row."""
    return (
        f"| {row['scenario']} | {row['integrator']} | {row['error_at_tau_mm']:.3g} | {row['error_at_end_mm']:.3g} "
        f"| {row['max_line_distance_mm']:.3g} | {row['phi_at_tau_deg']:.6f} | {row['psi_at_tau_deg']:.6f} "
        f"| {row['max_residual']:.1e} | {row['max_lateral_speed']:.1e} | {row['steps']} | {row['wall_time_s']:.3f} |"
    )


def run_reproduction() -> list[tuple[SimulationResult, dict[str, float | str]]]:
    """Simulate both paper scenarios; returns each result with its table row."""
    runs = []
    for name in PAPER_SCENARIOS:
        result = simulate(load_scenario(name), name=name)
        runs.append((result, reproduction_row(result)))
    return runs


def format_table(rows: list[dict[str, float | str]]) -> str:
    """The markdown table of the reproduction."""
    separator = "|" + "---|" * (TABLE_HEADER.count("|") - 1)
    return "\n".join([TABLE_HEADER, separator, *(format_row(row) for row in rows)])
