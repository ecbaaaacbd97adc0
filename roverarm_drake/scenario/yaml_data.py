"""Untyped YAML data as ``pydrake.common.yaml.yaml_load`` reads it, parsed by libyaml where PyYAML has it.

``yaml_load`` parses with PyYAML's pure-Python ``SafeLoader``; :func:`load_yaml_data` gives the same
values (the same safe constructors and implicit resolvers: libyaml only scans and parses), a tagged
mapping as a dict with its tag under ``_tag``, and without the root's keys that begin with ``_``, several
times faster. A sweep parses each run's scenario text, so this is part of every run's cost.
"""

from __future__ import annotations

import yaml

_BASE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _TaggedLoader(_BASE_LOADER):  # type: ignore[misc, valid-type]
    """The safe loader, with any tag read as a mapping that holds its tag under ``_tag``."""


def _tagged_mapping(loader: yaml.BaseLoader, tag: str, node: yaml.Node) -> dict[object, object]:
    result = loader.construct_mapping(node)
    result["_tag"] = tag
    return result


_TaggedLoader.add_multi_constructor("", _tagged_mapping)


def load_yaml_data(text: str) -> object:
    """The data of YAML ``text`` as ``pydrake.common.yaml.yaml_load(data=text)`` gives it.

    Raises:
        yaml.YAMLError: the text is not YAML.
    """
    result = yaml.load(text, Loader=_TaggedLoader)  # the safe constructors, libyaml parsing
    if isinstance(result, dict):
        for key in [key for key in result if isinstance(key, str) and key.startswith("_")]:
            del result[key]
    return result
