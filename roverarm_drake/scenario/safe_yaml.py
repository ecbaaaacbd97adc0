"""Bounded reading of YAML input: size, encoding, aliases, nesting and duplicate keys.

A scenario is read as bytes (at most :data:`MAX_FILE_BYTES`), decoded as strict
UTF-8, and its YAML node graph is composed (not constructed) and checked before
any loader builds values from it: at most :data:`MAX_ALIASES` aliases, at most
:data:`MAX_NODES` nodes once aliases are expanded, at most :data:`MAX_DEPTH`
levels of nesting, no mapping with the same key twice, and no integer too large
for a double. Each check raises
:class:`YamlInputError` with one short line; :func:`shown` caps any value
echoed in a message at :data:`MAX_SHOWN` characters.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

import yaml

#: Largest scenario file read (bytes).
MAX_FILE_BYTES = 1_000_000
#: Most aliases (``*name``) a document may use.
MAX_ALIASES = 100
#: Most YAML nodes a document may hold with every alias expanded.
MAX_NODES = 100_000
#: Deepest nesting of mappings and sequences.
MAX_DEPTH = 64
STRING_TAG = "tag:yaml.org,2002:str"
INTEGER_TAG = "tag:yaml.org,2002:int"
MERGE_TAG = "tag:yaml.org,2002:merge"
#: Longest echo of a value in a message (characters).
MAX_SHOWN = 80


class YamlInputError(ValueError):
    """Input that is not bounded, well-formed YAML text; the message is one short line."""


def shown_path(path: object, limit: int = MAX_SHOWN) -> str:
    """A path on one line, quoted; a long one keeps its end (the file's name), cut in front with ``...``."""
    text = " ".join(str(path).split())
    return repr(text) if len(text) <= limit - 2 else repr("..." + text[-(limit - 5) :])


def shown(value: object, limit: int = MAX_SHOWN) -> str:
    """``repr(value)`` on one line, cut to about ``limit`` characters.

    Args:
        value: anything to echo in a message.
        limit: the longest text returned.

    Returns:
        The text, ending in ``...`` when it was cut.
    """
    try:
        # Long containers: only their start is needed, and repr of a huge one is slow.
        if isinstance(value, list | tuple) and len(value) > limit:
            text = repr(type(value)(value[:limit]))
        elif isinstance(value, str) and len(value) > 4 * limit:
            text = repr(value[: 4 * limit])
        else:
            text = repr(value)
    except Exception:
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def one_line(text: object, limit: int = 4 * MAX_SHOWN) -> str:
    """``text`` with its whitespace runs folded to one space, cut to ``limit`` characters."""
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def read_text_file(path: Path, what: str = "scenario", max_bytes: int = MAX_FILE_BYTES, kind: str = "YAML") -> str:
    """The text of a regular UTF-8 file of at most ``max_bytes`` bytes.

    Args:
        path: the file.
        what: the argument's name in messages.
        max_bytes: the size limit, checked before reading.
        kind: what the file should be, in messages (``YAML``, ``markdown``).

    Raises:
        YamlInputError: missing, a folder, not a regular file, too large, unreadable,
            binary (NUL bytes) or not UTF-8.
    """
    name = shown(str(path))
    try:
        status = os.stat(path)
    except FileNotFoundError:
        raise YamlInputError(f"{what}: no such file {name}") from None
    except OSError as error:
        raise YamlInputError(f"{what}: cannot read {name}: {error.strerror}") from None
    if stat.S_ISDIR(status.st_mode):
        raise YamlInputError(f"{what}: {name} is a folder, expected a {kind} file")
    if not stat.S_ISREG(status.st_mode):
        raise YamlInputError(f"{what}: {name} is not a regular file (a FIFO, socket or device), expected a {kind} file")
    if status.st_size > max_bytes:
        raise YamlInputError(f"{what}: {name} has {status.st_size} bytes, more than the limit of {max_bytes}")
    try:
        with open(path, "rb") as stream:
            data = stream.read(max_bytes + 1)
    except OSError as error:
        raise YamlInputError(f"{what}: cannot read {name}: {error.strerror}") from None
    if len(data) > max_bytes:
        raise YamlInputError(f"{what}: {name} has more than the limit of {max_bytes} bytes")
    nul = data.find(b"\0")
    if nul >= 0:
        raise YamlInputError(f"{what}: {name} is binary (NUL byte at offset {nul}), expected {kind} text")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise YamlInputError(f"{what}: {name} is not UTF-8 text (bad byte at offset {error.start})") from None


class _CountingComposer(yaml.SafeLoader):
    """A loader whose composer counts aliases and nodes as it goes; only its node graph is used.

    Counting while composing stops a long list at :data:`MAX_NODES` nodes instead of after
    composing the whole file (PyYAML's pure-Python scanner takes about 10 s for 1 MB of ``[1, 1, ...]``).
    """

    def __init__(self, stream: str, what: str = "scenario") -> None:
        super().__init__(stream)
        self.what = what
        self.alias_count = 0
        self.node_count = 0
        self.path: list[object] = []  # the index of each node being composed: a key node, an int, or None

    def where(self) -> str:
        """The dotted path of the container being composed (``robot.link_lengths``)."""
        text = ""
        for index in self.path:
            if isinstance(index, yaml.ScalarNode):
                text = f"{text}.{index.value}" if text else str(index.value)
            elif isinstance(index, int):
                text += f"[{index}]"
        return one_line(re.sub(r"(\[\d+\])+$", "", text), MAX_SHOWN) or self.what

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self.alias_count += 1
            if self.alias_count > MAX_ALIASES:
                raise YamlInputError(f"{self.what}: more than {MAX_ALIASES} YAML aliases (*name); write the values out")
        else:
            self.node_count += 1
            if self.node_count > MAX_NODES:
                raise YamlInputError(f"{self.where()}: more than {MAX_NODES} YAML values")
        self.path.append(index)
        try:
            return super().compose_node(parent, index)
        finally:
            self.path.pop()


def _too_large_integer(text: str) -> bool:
    """Whether a YAML integer (``1_000``, ``0x1f``, ``-12``) is beyond a double's range (about 1.8e308)."""
    digits = text.replace("_", "").lstrip("+-")
    if len(digits) > 400:
        return True
    try:
        float(int(digits, 0))
    except OverflowError:
        return True
    except ValueError:  # a form int() does not read (YAML 1.1 octal 0755, sexagesimal 1:30): small unless long
        return len(digits) > 308
    return False


def _key_text(node: yaml.Node) -> str:
    return shown(node.value) if isinstance(node, yaml.ScalarNode) else f"<{node.id}>"


def _check_graph(root: yaml.Node, what: str = "scenario") -> None:
    """Expanded size, depth and duplicate keys of the composed graph (memoized per node)."""
    sizes: dict[int, int] = {}
    in_progress: set[int] = set()

    def size(node: yaml.Node, path: str, depth: int) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in in_progress:
            raise YamlInputError(f"{path or what}: a YAML alias refers to itself")
        if depth > MAX_DEPTH:
            raise YamlInputError(f"{path or what}: nested more than {MAX_DEPTH} levels deep")
        if isinstance(node, yaml.ScalarNode) and node.tag == INTEGER_TAG and _too_large_integer(node.value):
            raise YamlInputError(
                f"{path or what}: the integer {shown(node.value)} is too large for a number (at most about 1.8e308)"
            )
        in_progress.add(key)
        total = 1
        if isinstance(node, yaml.SequenceNode):
            for k, child in enumerate(node.value):
                total += size(child, f"{path}[{k}]", depth + 1)
                if total > MAX_NODES:
                    break
        elif isinstance(node, yaml.MappingNode):
            seen: set[str] = set()
            for key_node, value_node in node.value:
                name = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
                where = f"{path}.{name}" if path and name is not None else (name or path or what)
                if key_node.tag not in (STRING_TAG, MERGE_TAG):
                    raise YamlInputError(
                        f"{one_line(where, MAX_SHOWN)}: keys must be names, got {_key_text(key_node)} "
                        f"(line {key_node.start_mark.line + 1})"
                    )
                if name is not None and name != "<<":
                    if name in seen:
                        raise YamlInputError(
                            f"{one_line(where, MAX_SHOWN)}: duplicate key (line {key_node.start_mark.line + 1})"
                        )
                    seen.add(name)
                total += size(key_node, where, depth + 1) + size(value_node, where, depth + 1)
                if total > MAX_NODES:
                    break
        in_progress.discard(key)
        if total > MAX_NODES:
            raise YamlInputError(f"{path or what}: more than {MAX_NODES} YAML values once aliases are expanded")
        sizes[key] = total
        return total

    size(root, "", 0)


def check_yaml_text(text: str, what: str = "scenario") -> None:
    """Check that ``text`` is one bounded YAML document without duplicate keys.

    Args:
        text: the YAML text.
        what: the input's name in messages (``scenario``, ``spec``).

    Raises:
        YamlInputError: empty, not YAML, several documents, too many aliases or values,
            too deep, a mapping with a repeated key, or an integer beyond a double (the
            message names its path).
    """
    loader = _CountingComposer(text, what)
    try:
        root = loader.get_single_node()
    except YamlInputError:
        raise
    except yaml.YAMLError as error:
        detail = one_line(str(error).replace(' in "<unicode string>",', ""))
        raise YamlInputError(f"{what}: invalid YAML: {detail}") from None
    except RecursionError:
        raise YamlInputError(f"{what}: nested more than {MAX_DEPTH} levels deep") from None
    finally:
        loader.dispose()
    if root is None:
        raise YamlInputError(f"{what}: the file is empty, expected a mapping of keys")
    try:
        _check_graph(root, what)
    except RecursionError:
        raise YamlInputError(f"{what}: nested more than {MAX_DEPTH} levels deep") from None
