"""YAML as injurycli reads it: safe (no Python objects), with YAML 1.2 floats, and bounded.

YAML comes from files and from logs (a log's ``schema`` attribute, CSV comment
lines), so what it may cost is bounded: its length (:data:`MAX_TEXT`), how deep it
nests (:data:`MAX_DEPTH`) and how many nodes its aliases expand to
(:data:`MAX_NODES`; an "alias bomb" of nested anchors otherwise takes minutes and
gigabytes once validated). Going past a bound is a :class:`yaml.YAMLError`, like any
other invalid YAML.
"""

from __future__ import annotations

import re
from typing import Any

import yaml
from yaml.composer import ComposerError

MAX_TEXT = 1 << 20
"""Characters of YAML text read at most (1 MiB): a schema file, a log's schema attribute."""
MAX_DEPTH = 64
"""Nesting depth of mappings and lists; a schema needs five."""
MAX_NODES = 100_000
"""Nodes of a document once its aliases are expanded; the bundled schemas have under 700."""


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, reading floats as YAML 1.2 does.

    YAML 1.1 (PyYAML's default) takes ``1e-3`` and ``7e0`` for strings, as its
    floats need a dot; schema and log authors write them as numbers.
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)(?:[eE][-+]?[0-9]+)$
                   |^[-+]?(?:[0-9][0-9_]*)?\.[0-9_]+$|^[-+]?[0-9][0-9_]*\.$
                   |^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$""", re.X),
    list("-+0123456789."))


class _BoundedLoader(_Loader):
    """:class:`_Loader` refusing documents nested deeper than :data:`MAX_DEPTH`
    (PyYAML composes recursively and would hit Python's recursion limit)."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise ComposerError(None, None, f"nested deeper than {MAX_DEPTH} levels",
                                    self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _expanded_size(node: yaml.Node, sizes: dict[int, int]) -> int:
    """How many nodes ``node`` stands for once every alias is expanded (memoised per node)."""
    known = sizes.get(id(node))
    if known is not None:
        if known < 0:
            raise ComposerError(None, None, "an alias refers to a node that contains it", node.start_mark)
        return known
    sizes[id(node)] = -1  # being counted: met again below it, it contains itself
    total = 1
    if isinstance(node, yaml.SequenceNode):
        total += sum(_expanded_size(child, sizes) for child in node.value)
    elif isinstance(node, yaml.MappingNode):
        total += sum(_expanded_size(k, sizes) + _expanded_size(v, sizes) for k, v in node.value)
    sizes[id(node)] = total
    if total > MAX_NODES:
        raise ComposerError(None, None, f"aliases expand to more than {MAX_NODES} nodes", node.start_mark)
    return total


_BRACKETS = re.compile(r"[\[\]{}]")


def _flow_depth_within(text: str) -> None:
    """Refuse text whose ``[`` and ``{`` open more than :data:`MAX_DEPTH` levels, before PyYAML
    sees it: its scanner reads a run of them ahead of the composer's depth check, at a cost
    growing with the square of the run (3000 of them took 0.2-0.4 s of CPU). Brackets inside
    quotes and comments count too, which only a text of more than 64 unclosed ones would notice."""
    depth = 0
    for bracket in _BRACKETS.findall(text):
        depth = depth + 1 if bracket in "[{" else max(depth - 1, 0)
        if depth > MAX_DEPTH:
            raise ComposerError(None, None, f"nested deeper than {MAX_DEPTH} levels")


def load_yaml(text: str) -> Any:
    """Parse YAML text safely (no Python objects), with YAML 1.2 floats.

    Examples
    --------
    >>> load_yaml("window: 1e-3\\nmass: 7E0\\nname: 1e")
    {'window': 0.001, 'mass': 7.0, 'name': '1e'}
    >>> try:
    ...     load_yaml("[" * 100 + "]" * 100)
    ... except yaml.YAMLError as exc:
    ...     print(exc.problem)
    nested deeper than 64 levels

    Raises
    ------
    yaml.YAMLError
        Invalid YAML, or YAML past one of the bounds (length, depth, alias expansion).
    """
    if len(text) > MAX_TEXT:
        raise ComposerError(None, None, f"{len(text)} characters, more than the {MAX_TEXT} allowed")
    _flow_depth_within(text)
    loader = _BoundedLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, {})
        return loader.construct_document(node)
    finally:
        loader.dispose()
