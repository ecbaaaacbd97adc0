"""Output files written as one consistent set, never through a symlink.

Every file of a command is first written into a fresh staging folder inside the
output folder (``.roverarm-staging-<pid>-*``). :meth:`OutputSet.commit` then
moves the files in by ``os.replace`` (a planted symlink is replaced, never
followed), removes the files of the previous set that this one does not have,
and writes the manifest ``run.json`` last: the files it lists are one run's.
While files move, the old manifest is gone, so a set without ``run.json`` is
incomplete. A set that is not committed leaves the folder as it was.
Single files outside a set go through :func:`replace_atomically`.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

from roverarm_drake.scenario.safe_yaml import shown, shown_path

#: The manifest of a committed set, written last.
MANIFEST_NAME = "run.json"
#: Prefix of the staging folders inside an output folder.
STAGING_PREFIX = ".roverarm-staging-"


class OutputError(Exception):
    """An output path that cannot be written; the message is one line naming the option and the path."""


def _describe(error: OSError, path: Path | str) -> str:
    where = error.filename if error.filename is not None else path
    return f"cannot write {shown(str(where))}: {error.strerror or error}"


def replace_atomically(path: Path, write: Callable[[IO], object], binary: bool = False) -> None:
    """Write ``path`` through a temporary file in its folder, then rename over it.

    No reader sees a half-written file, and a symlink at ``path`` is replaced, not followed.
    The file gets the mode ``open()`` would give under the umask.

    Args:
        path: the file to write.
        write: called with the open temporary file.
        binary: open it in binary mode.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp makes it 0600
        with os.fdopen(handle, "wb" if binary else "w", **({} if binary else {"newline": ""})) as stream:
            write(stream)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def write_text_atomically(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through :func:`replace_atomically`."""
    replace_atomically(path, lambda stream: stream.write(text))


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_orphan_staging(folder: Path) -> None:
    """Staging folders left by killed processes (their pid is gone)."""
    for entry in folder.glob(f"{STAGING_PREFIX}*"):
        pid = entry.name.removeprefix(STAGING_PREFIX).split("-")[0]
        if entry.is_dir() and not entry.is_symlink() and pid.isdigit() and not _process_alive(int(pid)):
            shutil.rmtree(entry, ignore_errors=True)


def _is_inside(relative: Path) -> bool:
    return not relative.is_absolute() and ".." not in relative.parts


def _behind_a_link(folder: Path, relative: Path) -> bool:
    """Whether a folder on the way from ``folder`` to ``folder / relative`` is a symlink (or not a folder)."""
    current = folder
    for part in relative.parts[:-1]:
        current = current / part
        if current.is_symlink() or not current.is_dir():
            return True
    return False


class OutputSet:
    """The files of one command, staged in ``folder`` and committed together.

    Use as a context manager: the staging folder is removed on any exit, and if the
    set was never committed, ``folder`` is left as it was (a folder this set created
    is removed again when empty).

    Args:
        folder: the output folder (created if missing).
        option: the command-line option naming it, for messages.

    Raises:
        OutputError: the folder cannot be created or written.
    """

    def __init__(self, folder: Path | str, option: str = "--out") -> None:
        self.option = option
        if str(folder) == "":
            raise OutputError(f"{option}: must not be empty (give a folder, . for the current one)")
        self.folder = Path(folder)
        self.committed = False
        try:
            if self.folder.is_symlink() and not self.folder.exists():
                raise OutputError(f"{option}: {shown(str(folder))} is a broken symlink")
            if self.folder.exists() and not self.folder.is_dir():
                raise OutputError(f"{option}: {shown(str(folder))} exists and is not a folder")
            self.created = not self.folder.exists()
            self.folder.mkdir(parents=True, exist_ok=True)
            _remove_orphan_staging(self.folder)
        except OSError as error:
            raise OutputError(f"{option}: {_describe(error, folder)}") from None
        try:
            self.staging = Path(tempfile.mkdtemp(dir=self.folder, prefix=f"{STAGING_PREFIX}{os.getpid()}-"))
        except OSError as error:
            self.staging = self.folder / STAGING_PREFIX  # nothing to remove
            self.discard()
            raise OutputError(f"{option}: cannot write into {shown(str(folder))}: {error.strerror}") from None

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, kind: type | None, error: BaseException | None, trace: object) -> None:
        self.discard()
        if isinstance(error, OSError):
            # A write into the staging folder failed (a full disk ...): name the file as the set names it.
            name = str(error.filename) if error.filename is not None else str(self.folder)
            name = name.replace(str(self.staging), str(self.folder), 1)
            raise OutputError(f"{self.option}: cannot write {shown(name)}: {error.strerror or error}") from None

    def path(self, relative: str | Path) -> Path:
        """Where to write the set's file ``relative`` (its folders are created)."""
        target = self.staging / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        return target

    def discard(self) -> None:
        """Remove the staging folder (and, if uncommitted, the output folder this set created when empty)."""
        shutil.rmtree(self.staging, ignore_errors=True)
        if not self.committed and self.created:
            with contextlib.suppress(OSError):
                self.folder.rmdir()

    def _staged_files(self) -> list[Path]:
        return sorted(path.relative_to(self.staging) for path in self.staging.rglob("*") if not path.is_dir())

    def _previous_files(self) -> list[Path]:
        try:
            listed = json.loads((self.folder / MANIFEST_NAME).read_text()).get("files", [])
        except (OSError, ValueError, AttributeError):
            return []
        return [Path(name) for name in listed if isinstance(name, str) and _is_inside(Path(name))]

    def _check_destination(self, relative: Path) -> None:
        """No file where a folder of ``relative`` goes, no folder where its file goes (nothing changed yet)."""
        current = self.folder
        for part in relative.parts[:-1]:
            current = current / part
            if not current.is_symlink() and current.exists() and not current.is_dir():
                raise OutputError(f"{self.option}: cannot write into {shown(str(current))}: a file is in the way")
        target = self.folder / relative
        if target.is_dir() and not target.is_symlink():
            raise OutputError(f"{self.option}: cannot write {shown_path(target)}: a folder is in the way")

    def _make_folders(self, relative: Path) -> None:
        """Real folders up to ``folder / relative``: a symlink in their place is replaced, never followed."""
        current = self.folder
        for part in relative.parts[:-1]:
            current = current / part
            if current.is_symlink():
                current.unlink()
            current.mkdir(exist_ok=True)

    def commit(self, info: dict | None = None) -> list[Path]:
        """Move the staged files into the folder and write ``run.json`` last.

        Args:
            info: more entries for the manifest (command, scenario, interrupted ...).

        Returns:
            The files of the set, in the output folder (the manifest last).

        Raises:
            OutputError: a file cannot be moved or written (one line with the path and the reason).
        """
        files = self._staged_files()
        try:
            for relative in files:
                self._check_destination(relative)
            previous = self._previous_files()
            (self.folder / MANIFEST_NAME).unlink(missing_ok=True)
            for relative in files:
                self._make_folders(relative)
                os.replace(self.staging / relative, self.folder / relative)
            for relative in set(previous) - set(files):
                stale = self.folder / relative
                if _behind_a_link(self.folder, relative):
                    continue  # a file behind a symlinked folder is not this set's: never delete through a link
                if stale.is_symlink() or stale.is_file():
                    stale.unlink()
            manifest = {"files": [str(relative) for relative in files], "complete": True, **(info or {})}
            write_text_atomically(self.folder / MANIFEST_NAME, json.dumps(manifest, indent=2) + "\n")
        except OSError as error:
            raise OutputError(f"{self.option}: {_describe(error, self.folder)}") from None
        self.committed = True
        return [self.folder / relative for relative in files] + [self.folder / MANIFEST_NAME]
