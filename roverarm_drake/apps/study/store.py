"""A sweep's results in SQLite (``DIR/sweep.sqlite``): one row per finished run, each in its own transaction.

The database holds the spec's fingerprint and text; a sweep resumes by
skipping the ``(sample, variant)`` pairs it already holds. SQLite's journal
(WAL) makes each row all or nothing, so a killed sweep (SIGINT or SIGKILL)
loses only the runs in flight.

A new database is made whole (its tables, fingerprint and spec) beside its
place and moved in, so a failure while it is made (a full disk) leaves none.
Whatever goes wrong later with the file (a full disk, a corrupted file, one of
another version, a row that is not JSON) is a :class:`StoreError` of one line
naming the file; nothing stored is changed by it.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sqlite3
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import closing, contextmanager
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
    "strict_success": "INTEGER",
    "strict_time_to_target": "REAL",
    "early_end": "TEXT",
    "base_path_length": "REAL",
    "min_manipulability": "REAL",
    "joint_limit_violations": "INTEGER",
    "control_step_median": "REAL",
    "control_step_p99": "REAL",
    "min_signed_distance": "REAL",
}


_SESSION_COLUMNS = ("started", "workers", "engine", "runs", "wall_time")
_TABLES = {
    "meta": "key TEXT PRIMARY KEY, value TEXT",
    "runs": ", ".join(f"{name} {kind}" for name, kind in _COLUMNS.items()) + ", PRIMARY KEY (sample, variant)",
    "sessions": "started REAL, workers INTEGER, engine TEXT, runs INTEGER, wall_time REAL",
}


class StoreError(ValueError):
    """A folder that holds another sweep, a file that is not a sweep's database (or not of this version),
    or a database that cannot be read or written (a full disk)."""


def _reason(error: BaseException) -> str:
    return " ".join(str(error).split())[:160]


@contextmanager
def _reading(path: Path) -> Iterator[None]:
    """Turn a failed read of the database at ``path`` into a :class:`StoreError` naming it."""
    try:
        yield
    except sqlite3.DatabaseError as error:
        raise StoreError(
            f"--out: {path} cannot be read ({_reason(error)}); it is left as it is: give another folder"
        ) from None


@contextmanager
def _writing(path: Path, stored: Callable[[], int] | None = None) -> Iterator[None]:
    """Turn a failed write into the database at ``path`` (a full disk) into a :class:`StoreError` naming it."""
    try:
        yield
    except (sqlite3.DatabaseError, OSError) as error:
        kept = ""
        if stored is not None:
            with contextlib.suppress(sqlite3.Error, StoreError):
                kept = f"; the {stored()} runs stored stay, and the same command resumes once it can write"
        raise StoreError(f"--out: cannot write {path} ({_reason(error)}){kept}") from None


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
            if not _tables(connection):
                return None  # an empty file (a database never made whole): no sweep
            row = connection.execute("SELECT value FROM meta WHERE key = 'fingerprint'").fetchone()
    except sqlite3.DatabaseError as error:
        raise StoreError(f"--out: {path} is not a sweep's database ({_reason(error)})") from None
    return row[0] if row else None


def _tables(connection: sqlite3.Connection) -> dict[str, list[str]]:
    """The tables of the database, each with its columns."""
    names = [name for (name,) in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
    return {name: [column[1] for column in connection.execute(f"PRAGMA table_info({name!r})")] for name in names}


def _check_schema(connection: sqlite3.Connection, path: Path) -> None:
    """Refuse a database whose tables are not this version's (an older sweep's, or another program's); one
    whose runs table lacks only this version's last columns (``min_signed_distance``) gets them."""
    tables = _tables(connection)
    runs = tables.get("runs", [])
    if runs and len(runs) < len(_COLUMNS) and runs == list(_COLUMNS)[: len(runs)]:
        # A database of a version before this one's last columns: they are added, null in its rows.
        with _writing(path), connection:
            for name in list(_COLUMNS)[len(runs) :]:
                connection.execute(f"ALTER TABLE runs ADD COLUMN {name} {_COLUMNS[name]}")
        tables = _tables(connection)
    for table, columns in (("runs", list(_COLUMNS)), ("sessions", list(_SESSION_COLUMNS)), ("meta", ["key", "value"])):
        if tables.get(table) != columns:
            have = f"columns {', '.join(tables[table])}" if table in tables else "none"
            raise StoreError(
                f"--out: {path} is a sweep database of another version (its {table} table: {have}; this version "
                f"has {', '.join(columns)}): give another folder"
            )


def _make_database(path: Path, fingerprint: str, spec_text: str) -> None:
    """A new database at ``path``, made whole beside it (tables, fingerprint, spec) and then moved in.

    Raises:
        StoreError: it cannot be made (a full disk...); nothing is left behind.
    """
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".new")
    os.close(handle)
    try:
        with _writing(path), closing(sqlite3.connect(temporary)) as connection, connection:
            for table, columns in _TABLES.items():
                connection.execute(f"CREATE TABLE {table} ({columns})")
            connection.execute("INSERT INTO meta VALUES ('fingerprint', ?)", (fingerprint,))
            connection.execute("INSERT INTO meta VALUES ('spec', ?)", (spec_text,))
        with _writing(path):
            for stale in (f"{path}-wal", f"{path}-shm"):  # of a blank database replaced: never applied to this one
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(stale)
            os.replace(temporary, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)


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
        StoreError: the folder holds another sweep; its database is a symlink, of another version, or
            cannot be read (every stored row is read once here) or made (a full disk).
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
        except OSError as error:
            raise StoreError(f"--out: cannot write {str(self.path)!r}: {error.strerror or error}") from None
        if existing is None:
            if not self._blank():
                raise StoreError(
                    f"--out: {self.path} holds tables of no sweep (no spec fingerprint): give another folder"
                )
            _make_database(self.path, fingerprint, spec_text)
        try:
            self.connection = sqlite3.connect(self.path)
        except sqlite3.Error as error:
            raise StoreError(f"--out: cannot write {str(self.path)!r}: {_reason(error)}") from None
        try:
            with _reading(self.path):
                _check_schema(self.connection, self.path)
            self.rows()  # every stored row reads (no run starts on a database that cannot be reported)
            with _writing(self.path, self.count):
                self.connection.execute("PRAGMA journal_mode = WAL")
                with self.connection:
                    self.connection.execute("INSERT OR REPLACE INTO meta VALUES ('spec', ?)", (spec_text,))
        except BaseException:
            self.connection.close()
            raise

    def _blank(self) -> bool:
        """Whether the database holds nothing: missing, an empty file, or a sweep's tables without a row
        (a database that was never made whole); such a one is made anew."""
        if not self.path.is_file():
            return True
        with _reading(self.path), closing(sqlite3.connect(f"file:{self.path}?mode=ro", uri=True)) as connection:
            tables = _tables(connection)
            return set(tables) <= set(_TABLES) and not any(
                connection.execute(f"SELECT 1 FROM {table} LIMIT 1").fetchone()
                for table in ("runs", "sessions")
                if table in tables
            )

    def count(self) -> int:
        """The rows stored."""
        with _reading(self.path):
            return self.connection.execute("SELECT COUNT(*) FROM runs").fetchone()[0]

    def done(self) -> set[tuple[int, str]]:
        """The ``(sample, variant)`` pairs already stored."""
        with _reading(self.path):
            return {(s, v) for s, v in self.connection.execute("SELECT sample, variant FROM runs")}

    def add(self, row: dict[str, object]) -> None:
        """Store one run's row, in its own transaction (a pair stored before is replaced)."""
        values = [_strict_json(row[c]) if c in _JSON_COLUMNS else row[c] for c in _COLUMNS]
        values[list(_COLUMNS).index("success")] = int(bool(row["success"]))
        if row.get("strict_success") is not None:
            values[list(_COLUMNS).index("strict_success")] = int(bool(row["strict_success"]))
        marks = ", ".join("?" for _ in _COLUMNS)
        with _writing(self.path, self.count), self.connection:
            self.connection.execute(f"INSERT OR REPLACE INTO runs ({', '.join(_COLUMNS)}) VALUES ({marks})", values)

    def add_session(self, started: float, workers: int, engine: str, runs: int) -> None:
        """Record one invocation: when, on how many workers, which engine, how many runs, its wall time (s)."""
        with _writing(self.path, self.count), self.connection:
            self.connection.execute(
                "INSERT INTO sessions VALUES (?, ?, ?, ?, ?)", (started, workers, engine, runs, time.time() - started)
            )

    def rows(self) -> list[dict[str, object]]:
        """Every stored row, by sample then variant, JSON columns decoded.

        Raises:
            StoreError: the file cannot be read, or a row's JSON column is not JSON.
        """
        with _reading(self.path):
            cursor = self.connection.execute(f"SELECT {', '.join(_COLUMNS)} FROM runs ORDER BY sample, variant")
            stored = cursor.fetchall()
        rows = []
        for values in stored:
            row = dict(zip(_COLUMNS, values, strict=True))
            for column in _JSON_COLUMNS:
                try:
                    row[column] = json.loads(row[column]) if row[column] is not None else None
                except (TypeError, ValueError):
                    raise StoreError(
                        f"--out: {self.path}: the {column} of run (sample {row['sample']}, variant "
                        f"{str(row['variant'])[:40]!r}) is not JSON; it is left as it is: give another folder"
                    ) from None
            row["success"] = bool(row["success"])
            if row["strict_success"] is not None:
                row["strict_success"] = bool(row["strict_success"])
            rows.append(row)
        return rows

    def sessions(self) -> list[dict[str, object]]:
        """Every recorded invocation, oldest first."""
        with _reading(self.path):
            stored = self.connection.execute(f"SELECT {', '.join(_SESSION_COLUMNS)} FROM sessions").fetchall()
        return [dict(zip(_SESSION_COLUMNS, values, strict=True)) for values in stored]

    def close(self) -> None:
        """Close the database."""
        self.connection.close()
