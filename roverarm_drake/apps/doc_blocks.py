"""Generated blocks of the documentation pages: the text between two HTML comments.

A page in ``docs/`` holds each generated table between
``<!-- begin generated: NAME -->`` and ``<!-- end generated -->``; the command that
measures the numbers replaces that block and leaves the prose around it alone.
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

END_MARKER = "<!-- end generated -->"


def begin_marker(name: str) -> str:
    """The comment that opens the block ``name``."""
    return f"<!-- begin generated: {name} -->"


def _block_pattern(name: str) -> re.Pattern:
    """A block: both markers on lines of their own."""
    return re.compile(
        "^" + re.escape(begin_marker(name)) + r"\n(.*?)^" + re.escape(END_MARKER) + "$", flags=re.S | re.M
    )


def block_names(text: str) -> list[str]:
    """Names of the generated blocks in a page, in order (markers on lines of their own)."""
    return re.findall(r"^<!-- begin generated: (\S+) -->$", text, flags=re.M)


def generated_block(text: str, name: str) -> str:
    """The content of block ``name`` in ``text`` (without the markers).

    Raises:
        KeyError: the page has no such block.
    """
    match = _block_pattern(name).search(text)
    if match is None:
        raise KeyError(f"no generated block {name!r}")
    return match.group(1)


def replace_generated_block(text: str, name: str, content: str) -> str:
    """``text`` with block ``name`` holding ``content`` (a final newline is added if missing).

    Raises:
        KeyError: the page has no such block.
    """
    generated_block(text, name)
    content = content if content.endswith("\n") else content + "\n"
    return _block_pattern(name).sub(lambda _: f"{begin_marker(name)}\n{content}{END_MARKER}", text, count=1)


def check_page_has_block(page: Path, name: str) -> None:
    """Raise ``ValueError`` (one line) unless ``page`` is a readable file with block ``name``."""
    try:
        text = Path(page).read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"cannot read {str(page)!r}: {getattr(error, 'strerror', None) or error}") from None
    if begin_marker(name) not in text:
        raise ValueError(f"{str(page)!r} has no '{begin_marker(name)}' ... '{END_MARKER}' block")


def write_generated_block(page: Path, name: str, content: str) -> Path:
    """Replace block ``name`` of the markdown file ``page`` with ``content``, atomically.

    Returns:
        The page written.
    """
    page = Path(page)
    text = replace_generated_block(page.read_text(), name, content)
    handle, temporary = tempfile.mkstemp(dir=page.parent, prefix=f".{page.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w") as stream:
            stream.write(text)
        os.chmod(temporary, page.stat().st_mode & 0o777)
        os.replace(temporary, page)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return page
