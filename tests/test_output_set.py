"""Output sets: staged and moved in together, run.json last, symlinks replaced and never followed."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from roverarm_drake.apps.cli import main
from roverarm_drake.run.output_set import MANIFEST_NAME, STAGING_PREFIX, OutputError, OutputSet


def run_main(args: list[str], capsys) -> tuple[int, str, str]:
    status = main(args)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def leftovers(folder: Path) -> list[str]:
    """Staging folders and temporary files anywhere under ``folder``."""
    return [str(p) for p in folder.rglob("*") if p.name.startswith(STAGING_PREFIX) or p.name.endswith(".tmp")]


def test_a_set_replaces_the_previous_one_and_keeps_other_files(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("keep me\n")
    status, _, err = run_main(["simulate", "paper", "--out", str(out), "--duration", "1.05"], capsys)
    assert status == 0, err
    first = json.loads((out / MANIFEST_NAME).read_text())
    assert "fig3a_end_effector_path.png" in first["files"] and first["complete"] and not first["interrupted"]
    assert all((out / name).stat().st_size > 0 for name in first["files"])
    status, _, err = run_main(["simulate", "paper", "--out", str(out), "--duration", "1.1", "--no-figures"], capsys)
    assert status == 0, err
    second = json.loads((out / MANIFEST_NAME).read_text())
    # The figures of the first run are gone with it; the file nobody listed stays.
    assert not list(out.glob("*.png"))
    assert sorted(second["files"]) == sorted(
        p.name for p in out.iterdir() if p.name not in ("notes.txt", MANIFEST_NAME)
    )
    assert (out / "notes.txt").read_text() == "keep me\n"
    assert json.loads((out / "summary.json").read_text())["final_time"] == pytest.approx(1.1, abs=1e-12)
    assert leftovers(out) == []


def test_planted_symlinks_are_replaced_not_followed(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    outside = tmp_path / "outside"
    outside.mkdir()
    names = ["diagram.dot", "diagram.svg", "summary.json", "fig3a_end_effector_path.png"]
    for name in names:
        (outside / name).write_text("outside, not to be touched\n")
        (out / name).symlink_to(outside / name)
    status, _, err = run_main(["simulate", "paper", "--out", str(out), "--duration", "1.05"], capsys)
    assert status == 0, err
    written = json.loads((out / MANIFEST_NAME).read_text())["files"]
    assert {"diagram.dot", "summary.json", "fig3a_end_effector_path.png"} <= set(written)
    for name in names:
        assert (outside / name).read_text() == "outside, not to be touched\n", name
        if name in written:  # diagram.svg only with Graphviz
            assert stat.S_ISREG((out / name).lstat().st_mode) and (out / name).stat().st_size > 0, name


def test_a_symlinked_subfolder_is_replaced_by_a_real_one(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (out / "kinematic").symlink_to(elsewhere, target_is_directory=True)
    with OutputSet(out) as output:
        output.path("kinematic/summary.json").write_text("{}\n")
        output.commit()
    assert not (out / "kinematic").is_symlink() and (out / "kinematic" / "summary.json").is_file()
    assert list(elsewhere.iterdir()) == []


def test_an_uncommitted_set_leaves_the_folder_as_it_was(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("old\n")
    with pytest.raises(RuntimeError), OutputSet(out) as output:
        output.path("summary.json").write_text("new\n")
        raise RuntimeError("a failure before the commit")
    assert (out / "summary.json").read_text() == "old\n" and sorted(p.name for p in out.iterdir()) == ["summary.json"]
    fresh = tmp_path / "fresh"
    with OutputSet(fresh):
        pass
    assert not fresh.exists()


def test_a_folder_in_the_way_is_refused_before_anything_moves(tmp_path):
    out = tmp_path / "out"
    (out / "summary.json").mkdir(parents=True)
    (out / MANIFEST_NAME).write_text('{"files": ["trajectory.csv"]}\n')
    (out / "trajectory.csv").write_text("old\n")
    with pytest.raises(OutputError, match=r"summary\.json"), OutputSet(out) as output:
        output.path("trajectory.csv").write_text("new\n")
        output.path("summary.json").write_text("{}\n")
        output.commit()
    assert (out / "trajectory.csv").read_text() == "old\n" and (out / MANIFEST_NAME).is_file()
    assert leftovers(out) == []


def test_staging_left_by_a_killed_process_is_removed(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    orphan = out / f"{STAGING_PREFIX}{int(dead.stdout)}-abc"
    orphan.mkdir()
    (orphan / "trajectory.csv").write_text("half\n")
    mine = out / f"{STAGING_PREFIX}{os.getpid()}-live"
    mine.mkdir()
    with OutputSet(out) as output:
        output.commit()
    assert not orphan.exists() and mine.is_dir()


def test_a_broken_dot_costs_only_the_svg(tmp_path, capsys, monkeypatch):
    bin_folder = tmp_path / "bin"
    bin_folder.mkdir()
    dot = bin_folder / "dot"
    dot.write_text("#!/bin/sh\necho 'dot: cannot load plugins' >&2\nexit 3\n")
    dot.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_folder}{os.pathsep}{os.environ['PATH']}")
    out = tmp_path / "out"
    status, _, err = run_main(["simulate", "paper", "--out", str(out), "--duration", "1.05", "--no-figures"], capsys)
    assert status == 0, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Graphviz 'dot' failed" in lines[0] and "cannot load plugins" in lines[0]
    assert (out / "diagram.dot").stat().st_size > 0 and not (out / "diagram.svg").exists()
    status, _, err = run_main(["diagrams", "--out", str(tmp_path / "diagrams")], capsys)
    assert status == 0 and "Traceback" not in err
    assert sorted(p.name for p in (tmp_path / "diagrams").glob("*.dot")) == [
        "diff_drive_kinematic_diagram.dot",
        "diff_drive_multibody_diagram.dot",
        "kinematic_diagram.dot",
        "multibody_diagram.dot",
        "multibody_plant_block.dot",
        "omni_kinematic_diagram.dot",
    ]


def test_model_out_is_written_atomically_through_a_symlink_name(tmp_path, capsys):
    target = tmp_path / "elsewhere.sdf"
    target.write_text("not to be touched\n")
    link = tmp_path / "model.sdf"
    link.symlink_to(target)
    status, _, err = run_main(["model", "paper", "--out", str(link)], capsys)
    assert status == 0, err
    assert target.read_text() == "not to be touched\n"
    assert not link.is_symlink() and link.read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize("listed", ["lnk/victim.txt", "real/lnk/victim.txt"])
def test_a_stale_file_behind_a_symlinked_folder_is_never_deleted(tmp_path, listed):
    out = tmp_path / "out"
    (out / "real").mkdir(parents=True)
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "victim.txt").write_text("outside, not to be touched\n")
    (out / Path(listed).parent).symlink_to(outside, target_is_directory=True)
    (out / MANIFEST_NAME).write_text(json.dumps({"files": [listed, "old.txt"]}) + "\n")
    (out / "old.txt").write_text("stale\n")
    with OutputSet(out) as output:
        output.path("summary.json").write_text("{}\n")
        output.commit()
    assert (outside / "victim.txt").read_text() == "outside, not to be touched\n"
    assert not (out / "old.txt").exists()  # a stale file of the set itself still goes


def test_simulate_never_deletes_through_a_planted_symlinked_folder(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "victim.txt").write_text("outside, not to be touched\n")
    (out / "lnk").symlink_to(outside, target_is_directory=True)
    (out / MANIFEST_NAME).write_text('{"files": ["lnk/victim.txt"]}\n')
    status, _, err = run_main(["simulate", "paper", "--out", str(out), "--duration", "0.1", "--no-figures"], capsys)
    assert status == 1 and "targets not reached" in err  # a short run, its set written all the same
    assert "summary.json" in json.loads((out / MANIFEST_NAME).read_text())["files"]
    assert (outside / "victim.txt").read_text() == "outside, not to be touched\n"
