"""A sweep's results in SQLite (``DIR/sweep.sqlite``): one row per finished run, each in its own transaction.

The database holds the spec's fingerprint and text; a sweep resumes by
skipping the ``(sample, variant)`` pairs it already holds. SQLite's journal
(WAL) makes each row all or nothing, so a killed sweep (SIGINT or SIGKILL)
loses only the runs in flight.
"""

from __future__ import annotations

import json
import math
import sqlite3
import time
from contextlib import closing
from pathlib import Path

#: The database's file name inside the sweep's folder.
DATABASE_NAME = "sweep.sqlite"

_JSON_COLUMNS = ("parameters", "final_task_errors")
_COLUMNS = {
    "sample": "INTEGER NOT NULL",
    "variant": "TEXT NOT NULL",
    "parameters": "TEXT NOT NULL",
    "success": "INTEGER NOT NULL",
    "failure_kind": "TEXT",
    "failure_message": "TEXT",
    "time_to_target": "REAL",
    "final_task_errors": "TEXT",
    "max_abs_final_task_error": "REAL",
    "max_abs_joint_rate": "REAL",
    "max_abs_steering_angle": "REAL",
    "max_abs_speed": "REAL",
    "max_abs_no_slip_residual": "REAL",
    "max_slip_ratio": "REAL",
    "min_singularity_measure": "REAL",
    "min_limit_scaling": "REAL",
    "final_time": "REAL",
    "wall_time": "REAL",
    "num_steps": "INTEGER",
}


class StoreError(ValueError):
    """A folder that holds another sweep, or a file that is not a sweep's database."""


def _refuse_symlinks(folder: Path) -> None:
    """A database (or its WAL files) planted as a symlink would be written through: refuse it."""
    for name in (DATABASE_NAME, f"{DATABASE_NAME}-wal", f"{DATABASE_NAME}-shm"):
        if (Path(folder) / name).is_symlink():
            raise StoreError(f"--out: {Path(folder) / name} is a symlink; a sweep never writes through one")


def stored_fingerprint(folder: Path) -> str | None:
    """The fingerprint of the sweep in ``folder``, None if it holds none (reads only).

    Raises:
        StoreError: ``sweep.sqlite`` is there but is not a sweep's database, or it (or its WAL
            files) is a symlink.
    """
    _refuse_symlinks(folder)
    path = Path(folder) / DATABASE_NAME
    if not path.is_file():
        return None
    try:
        with closing(sqlite3.connect(f"file:{path}?mode=ro", uri=True)) as connection:
            row = connection.execute("SELECT value FROM meta WHERE key = 'fingerprint'").fetchone()
    except sqlite3.DatabaseError as error:
        raise StoreError(f"--out: {path} is not a sweep's database ({error})") from None
    return row[0] if row else None


def _strict_json(value: object) -> str:
    """JSON text that ``jq`` and ``JSON.parse`` read: a NaN or infinite number becomes ``null``."""

    def finite(item: object) -> object:
        if isinstance(item, float) and not math.isfinite(item):
            return None
        if isinstance(item, dict):
            return {key: finite(entry) for key, entry in item.items()}
        if isinstance(item, list | tuple):
            return [finite(entry) for entry in item]
        return item

    return json.dumps(finite(value), allow_nan=False)


class SweepStore:
    """The open database of one sweep.

    Args:
        folder: the sweep's folder (created if missing).
        fingerprint: the spec's fingerprint; a database with another one is refused.
        spec_text: the spec's YAML, kept for the record.

    Raises:
        StoreError: the folder holds another sweep, or its database is a symlink.
    """

    def __init__(self, folder: Path, fingerprint: str, spec_text: str) -> None:
        existing = stored_fingerprint(folder)
        if existing is not None and existing != fingerprint:
            raise StoreError(
                f"--out: {folder} holds another sweep (spec fingerprint {existing}, this spec {fingerprint}); "
                "give another folder"
            )
        self.path = Path(folder) / DATABASE_NAME
        try:
            Path(folder).mkdir(parents=True, exist_ok=True)
            self.connection = sqlite3.connect(self.path)
        except (OSError, sqlite3.OperationalError) as error:
            reason = getattr(error, "strerror", None) or error
            raise StoreError(f"--out: cannot write {str(self.path)!r}: {reason}") from None
        self.connection.execute("PRAGMA journal_mode = WAL")
        columns = ", ".join(f"{name} {kind}" for name, kind in _COLUMNS.items())
        with self.connection:
            self.connection.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self.connection.execute(f"CREATE TABLE IF NOT EXISTS runs ({columns}, PRIMARY KEY (sample, variant))")
            self.connection.execute(
                "CREATE TABLE IF NOT EXISTS sessions (started REAL, workers INTEGER, engine TEXT, runs INTEGER, "
                "wall_time REAL)"
            )
            self.connection.execute("INSERT OR IGNORE INTO meta VALUES ('fingerprint', ?)", (fingerprint,))
            self.connection.execute("INSERT OR REPLACE INTO meta VALUES ('spec', ?)", (spec_text,))

    def done(self) -> set[tuple[int, str]]:
        """The ``(sample, variant)`` pairs already stored."""
        return {(s, v) for s, v in self.connection.execute("SELECT sample, variant FROM runs")}

    def add(self, row: dict[str, object]) -> None:
        """Store one run's row, in its own transaction (a pair stored before is replaced)."""
        values = [_strict_json(row[c]) if c in _JSON_COLUMNS else row[c] for c in _COLUMNS]
        values[list(_COLUMNS).index("success")] = int(bool(row["success"]))
        marks = ", ".join("?" for _ in _COLUMNS)
        with self.connection:
            self.connection.execute(f"INSERT OR REPLACE INTO runs ({', '.join(_COLUMNS)}) VALUES ({marks})", values)

    def add_session(self, started: float, workers: int, engine: str, runs: int) -> None:
        """Record one invocation: when, on how many workers, which engine, how many runs, its wall time (s)."""
        with self.connection:
            self.connection.execute(
                "INSERT INTO sessions VALUES (?, ?, ?, ?, ?)", (started, workers, engine, runs, time.time() - started)
            )

    def rows(self) -> list[dict[str, object]]:
        """Every stored row, by sample then variant, JSON columns decoded."""
        cursor = self.connection.execute(f"SELECT {', '.join(_COLUMNS)} FROM runs ORDER BY sample, variant")
        rows = []
        for values in cursor:
            row = dict(zip(_COLUMNS, values, strict=True))
            for column in _JSON_COLUMNS:
                row[column] = json.loads(row[column]) if row[column] is not None else None
            row["success"] = bool(row["success"])
            rows.append(row)
        return rows

    def sessions(self) -> list[dict[str, object]]:
        """Every recorded invocation, oldest first."""
        names = ("started", "workers", "engine", "runs", "wall_time")
        return [dict(zip(names, values, strict=True)) for values in self.connection.execute("SELECT * FROM sessions")]

    def close(self) -> None:
        """Close the database."""
        self.connection.close()
