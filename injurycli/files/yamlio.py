"""YAML as injurycli reads it: safe (no Python objects), with YAML 1.2 floats, and bounded.

YAML comes from files and from logs (a log's ``schema`` attribute, CSV comment
lines), so what it may cost is bounded: its length (:data:`MAX_TEXT`), how deep it
nests (:data:`MAX_DEPTH`) and how many nodes its aliases expand to
(:data:`MAX_NODES`; an "alias bomb" of nested anchors otherwise takes minutes and
gigabytes once validated). Going past a bound is a :class:`yaml.YAMLError`, like any
other invalid YAML.

Text in the plain subset that schemas are written in (:mod:`injurycli.files.plainyaml`)
is read without PyYAML, which is then not even imported (a tenth of a one-log run's
start-up), with the same result; anything else goes to PyYAML.
"""

from __future__ import annotations

import re
import sys
from functools import lru_cache
from typing import Any

from injurycli.files.plainyaml import NOT_PLAIN, load_plain

MAX_TEXT = 1 << 20
"""Characters of YAML text read at most (1 MiB): a schema file, a log's schema attribute."""
MAX_DEPTH = 64
"""Nesting depth of mappings and lists; a schema needs five."""
MAX_NODES = 100_000
"""Nodes of a document once its aliases are expanded; the bundled schemas have under 700."""


@lru_cache(maxsize=1)
def _loaders() -> dict[str, type]:
    """PyYAML's safe loader reading floats as YAML 1.2 does (``_Loader``: YAML 1.1, PyYAML's
    default, takes ``1e-3`` and ``7e0`` for strings, as its floats need a dot; schema and log
    authors write them as numbers), and that loader refusing documents nested deeper than
    :data:`MAX_DEPTH` (``_BoundedLoader``: PyYAML composes recursively and would hit Python's
    recursion limit). Made, and yaml imported, when first needed."""
    import yaml
    from yaml.composer import ComposerError

    class _Loader(yaml.SafeLoader):
        pass

    _Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"""^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)(?:[eE][-+]?[0-9]+)$
                       |^[-+]?(?:[0-9][0-9_]*)?\.[0-9_]+$|^[-+]?[0-9][0-9_]*\.$
                       |^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$""", re.X),
        list("-+0123456789."))

    class _BoundedLoader(_Loader):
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

    return {"_Loader": _Loader, "_BoundedLoader": _BoundedLoader}


def __getattr__(name: str) -> Any:
    if name in ("_Loader", "_BoundedLoader"):
        return _loaders()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _composer_error(problem: str, mark: Any = None) -> Exception:
    from yaml.composer import ComposerError

    return ComposerError(None, None, problem, mark)


def is_yaml_error(exc: BaseException) -> bool:
    """Whether ``exc`` is a :class:`yaml.YAMLError` (without importing yaml: if it is not
    imported, nothing raised one)."""
    yaml = sys.modules.get("yaml")
    return yaml is not None and isinstance(exc, yaml.YAMLError)


def _expanded_size(node: Any, sizes: dict[int, int]) -> int:
    """How many nodes ``node`` stands for once every alias is expanded (memoised per node)."""
    known = sizes.get(id(node))
    if known is not None:
        if known < 0:
            raise _composer_error("an alias refers to a node that contains it", node.start_mark)
        return known
    import yaml

    sizes[id(node)] = -1  # being counted: met again below it, it contains itself
    total = 1
    if isinstance(node, yaml.SequenceNode):
        total += sum(_expanded_size(child, sizes) for child in node.value)
    elif isinstance(node, yaml.MappingNode):
        total += sum(_expanded_size(k, sizes) + _expanded_size(v, sizes) for k, v in node.value)
    sizes[id(node)] = total
    if total > MAX_NODES:
        raise _composer_error(f"aliases expand to more than {MAX_NODES} nodes", node.start_mark)
    return total


def _flow_depth_within(text: str) -> None:
    """Refuse text whose ``[`` and ``{`` open more than :data:`MAX_DEPTH` levels, before PyYAML
    sees it: its scanner reads a run of them ahead of the composer's depth check, at a cost
    growing with the square of the run (3000 of them took 0.2-0.4 s of CPU). Brackets inside
    quotes and comments count too, which only a text of more than 64 unclosed ones would notice."""
    if text.count("[") + text.count("{") <= MAX_DEPTH:
        return  # too few to nest deeper (the bundled schemas hold 10 to 29)
    depth = 0
    for bracket in re.findall(r"[\[\]{}]", text):
        depth = depth + 1 if bracket in "[{" else max(depth - 1, 0)
        if depth > MAX_DEPTH:
            raise _composer_error(f"nested deeper than {MAX_DEPTH} levels")


def load_yaml(text: str) -> Any:
    """Parse YAML text safely (no Python objects), with YAML 1.2 floats.

    Examples
    --------
    >>> load_yaml("window: 1e-3\\nmass: 7E0\\nname: 1e")
    {'window': 0.001, 'mass': 7.0, 'name': '1e'}
    >>> try:
    ...     load_yaml("[" * 100 + "]" * 100)
    ... except Exception as exc:
    ...     print(exc.problem)
    nested deeper than 64 levels

    Raises
    ------
    yaml.YAMLError
        Invalid YAML, or YAML past one of the bounds (length, depth, alias expansion).
    """
    if len(text) > MAX_TEXT:
        raise _composer_error(f"{len(text)} characters, more than the {MAX_TEXT} allowed")
    _flow_depth_within(text)
    plain = load_plain(text)
    if plain is not NOT_PLAIN:
        return plain
    loader = _loaders()["_BoundedLoader"](text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, {})
        return loader.construct_document(node)
    finally:
        loader.dispose()
