"""A sweep's database and report when something is wrong with them: a full disk, a corrupted or older
database, a row that is not JSON, a run without a time to target, a page that is no markdown."""

from __future__ import annotations

import csv
import os
import sqlite3
from pathlib import Path

import pytest

from roverarm_drake.apps.study import store as store_module
from roverarm_drake.apps.study.report import write_reports
from roverarm_drake.apps.study.runner import ROW_FIELDS
from roverarm_drake.apps.study.spec import load_spec, parse_spec
from roverarm_drake.apps.study.store import DATABASE_NAME, StoreError, SweepStore, stored_fingerprint

from .conftest import assert_one_line_error
from .test_sweep_cli import TINY, _sweep, tiny_spec  # noqa: F401 - the fixture

SPEC = parse_spec(TINY)


def _row(sample: int, variant: str, success: bool = True, time_to_target: float | None = 1.0) -> dict:
    """A stored row as a run gives it (the numbers are made up; the report reads them)."""
    row = dict.fromkeys(ROW_FIELDS)
    row.update(
        sample=sample,
        variant=variant,
        parameters={"limits.max_steering_angle": 0.6 + 0.1 * sample, "motion.end_effector_target": [0.6, 0.4]},
        success=success,
        failure_kind=None if success else "not reached",
        time_to_target=time_to_target if success else None,
        final_task_errors=[1e-4, 2e-4],
        max_abs_final_task_error=2e-4,
        final_time=1.5,
        wall_time=0.1,
        num_steps=100,
    )
    return row


def _filled_store(folder: Path, fingerprint: str, count: int = 4) -> SweepStore:
    store = SweepStore(folder, fingerprint, TINY)
    for sample in range(count):
        store.add(_row(sample, "dls"))
    return store


def test_a_run_reached_without_a_time_to_target_is_reported_and_not_drawn(tmp_path):
    # Reached at the end, while its last logged sample was still outside the tolerance: no time to target.
    rows = [_row(0, "dls", time_to_target=None), _row(0, "qp", time_to_target=1.2)]
    rows += [_row(1, "dls", time_to_target=1.0), _row(1, "qp", time_to_target=1.4)]
    written = write_reports(SPEC, rows, [], tmp_path)
    with open(written["csv"], newline="") as stream:
        table = {line["variant"]: line for line in csv.DictReader(stream)}
    assert table["dls"]["successes"] == "2" and table["dls"]["successes_without_time"] == "1"
    assert float(table["dls"]["median_time_to_target"]) == pytest.approx(1.0, abs=1e-9)
    assert float(table["qp"]["median_time_to_target"]) == pytest.approx(1.3, abs=1e-9)
    assert "nan" not in written["csv"].read_text().lower()
    text = written["markdown"].read_text()
    assert "Reached without a time to target" in text and "dls 1" in text and "nan" not in text.lower()
    assert written["paired time to target"].read_bytes()[:4] == b"\x89PNG"


def test_a_full_disk_keeps_the_stored_rows_and_the_sweep_resumes(tmp_path):
    store = _filled_store(tmp_path, "f" * 16)
    # SQLite's own "database or disk is full": the file may not grow past its pages now.
    pages = store.connection.execute("PRAGMA page_count").fetchone()[0]
    store.connection.execute(f"PRAGMA max_page_count = {pages}")
    with pytest.raises(StoreError, match=r"cannot write .*sweep.sqlite.*full.*the \d+ runs stored stay") as error:
        for sample in range(4, 10_000):
            store.add(_row(sample, "dls"))
    assert len(str(error.value).splitlines()) == 1
    stored = store.count()
    store.close()
    assert stored >= 4
    again = SweepStore(tmp_path, "f" * 16, TINY)  # resumes: the rows stored before the disk filled
    assert again.count() == stored and {(s, "dls") for s in range(4)} <= again.done()
    again.close()


def test_a_database_that_cannot_be_made_leaves_nothing_that_blocks_a_resume(tmp_path, monkeypatch):
    connect = sqlite3.connect

    def full_disk(*arguments, **options):
        connection = connect(*arguments, **options)
        connection.execute("PRAGMA max_page_count = 1")  # a full disk: no table fits
        return connection

    monkeypatch.setattr(store_module.sqlite3, "connect", full_disk)
    with pytest.raises(StoreError, match="full"):
        SweepStore(tmp_path, "f" * 16, TINY)
    assert sorted(os.listdir(tmp_path)) == [] and stored_fingerprint(tmp_path) is None
    monkeypatch.undo()
    store = _filled_store(tmp_path, "f" * 16, count=1)
    assert store.count() == 1
    store.close()


def test_an_empty_database_file_is_no_sweep_and_is_made_anew(tmp_path):
    # What an interrupted creation left before databases were made whole beside their place.
    (tmp_path / DATABASE_NAME).write_bytes(b"")
    assert stored_fingerprint(tmp_path) is None
    store = _filled_store(tmp_path, "f" * 16, count=2)
    assert store.count() == 2 and stored_fingerprint(tmp_path) == "f" * 16
    store.close()


def _corrupt_pages(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2 :] = b"\xa5" * (len(data) - len(data) // 2)
    path.write_bytes(bytes(data))


def _older_schema(path: Path) -> None:
    with sqlite3.connect(path) as connection:
        connection.execute("ALTER TABLE runs DROP COLUMN max_slip_ratio")
    connection.close()


def _not_json(path: Path) -> None:
    with sqlite3.connect(path) as connection:
        connection.execute("UPDATE runs SET parameters = '{not json' WHERE sample = 2")
    connection.close()


@pytest.mark.parametrize(
    ("damage", "says"),
    [
        (lambda path: path.write_bytes(b"\xa5" * 4096 + path.read_bytes()[4096:]), "is not a sweep's database"),
        (_corrupt_pages, "cannot be read"),
        (_older_schema, "another version"),
        (_not_json, "parameters of run (sample 2"),
    ],
    ids=["header", "pages", "older_schema", "not_json"],
)
def test_a_damaged_database_is_refused_with_one_line_and_kept(damage, says, tiny_spec, tmp_path):  # noqa: F811
    folder = tmp_path / "out"
    store = _filled_store(folder, load_spec(tiny_spec).fingerprint(), count=40)
    store.connection.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    store.close()
    database = folder / DATABASE_NAME
    damage(database)
    before = database.read_bytes()
    completed = _sweep(str(tiny_spec), "--out", str(folder), "--workers", "1", timeout=120)
    assert_one_line_error(completed, str(database))
    assert says in completed.stderr
    assert database.read_bytes() == before
    assert not any((folder / name).exists() for name in ("summary.md", "summary.csv"))


@pytest.mark.parametrize(
    ("option", "page"),  # both options read their page with the same check: each page once, options alternating
    [
        ("--markdown", "fifo"),
        ("--table", "/dev/zero"),
        ("--markdown", "latin1"),
        ("--table", "database"),
        ("--markdown", "link_to_database"),
    ],
)
def test_a_page_that_is_no_markdown_text_is_refused_before_anything_runs(option, page, tiny_spec, tmp_path):  # noqa: F811
    folder = tmp_path / "out"
    store = _filled_store(folder, load_spec(tiny_spec).fingerprint(), count=2)
    store.close()
    database = (folder / DATABASE_NAME).read_bytes()
    path = tmp_path / "page.md"
    if page == "fifo":
        os.mkfifo(path)
    elif page == "latin1":
        path.write_bytes("# Études\n".encode("latin-1"))
    elif page == "database":
        path = folder / DATABASE_NAME
    elif page == "link_to_database":
        path.symlink_to(folder / DATABASE_NAME)
    else:
        path = Path(page)
    completed = _sweep(str(tiny_spec), "--out", str(folder), option, str(path), "--workers", "1", timeout=120)
    assert_one_line_error(completed, option)
    assert (folder / DATABASE_NAME).read_bytes() == database
    assert sorted(p.name for p in folder.iterdir() if not p.name.startswith(DATABASE_NAME)) == []
