"""The plain subset of YAML that schemas are written in, read without PyYAML.

Schemas (and the logs that embed them) are block mappings of plain keys whose values are
numbers, plain words, or lists and mappings written on one line (``[0.0, -1.0, 0.0]``,
``{body: head, mass: 4.2}``). :func:`load_plain` reads text made only of these, giving
exactly what PyYAML's safe loader with YAML 1.2 floats (:func:`injurycli.files.yamlio.load_yaml`)
gives; for anything else in the text it returns :data:`NOT_PLAIN` and PyYAML reads it
(quotes, anchors, tags, block lists, multi-line values, words YAML 1.1 reads as booleans or
null, numbers in other notations, and every invalid text, whose error PyYAML words).
"""

from __future__ import annotations

import re
from typing import Any

NOT_PLAIN = object()
"""What :func:`load_plain` returns for text outside the subset it reads."""
MAX_DEPTH = 16
"""Levels of nesting read here at most; deeper text is PyYAML's (and its bound's)."""

_KEY_LINE = re.compile(r"( *)([A-Za-z_][A-Za-z0-9_]*):(?: +(.*))?")
_INT = re.compile(r"-?(?:0|[1-9][0-9]*)")
_FLOAT = re.compile(r"-?[0-9]+(?:\.[0-9]+(?:[eE][-+]?[0-9]+)?|[eE][-+]?[0-9]+)")
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_./*^+-]*(?: [A-Za-z0-9_./*^+(),;-]+)*")
_FLOW_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_./*^+-]*(?: [A-Za-z0-9_./*^+()-]+)*")
_RESERVED = frozenset(
    f(word) for word in ("yes", "no", "true", "false", "on", "off", "null")
    for f in (str.lower, str.title, str.upper))
"""Plain words that YAML 1.1 (PyYAML's resolvers) reads as booleans or null, in the three
spellings it knows; left to PyYAML, as is every other word it might not read as a string."""
_UNSAFE = re.compile(r"[^\x20-\x7e\n]|['\"&!|>%@`?\\]|(?<=[^ \n])#|^---|^\.\.\.", re.M)
"""Anything a plain schema does not need and that PyYAML gives a meaning to: quotes, anchors,
tags, block scalars, directives, explicit keys, escapes, document markers, tabs, control and
non-ASCII characters, a '#' that is not a comment. (An alias's '*' cannot start a word.)"""


def load_plain(text: str) -> Any:
    """Parse ``text`` if it is in the plain subset of YAML, as PyYAML would; else :data:`NOT_PLAIN`.

    Examples
    --------
    >>> load_plain("name: tiny  # a comment\\nsegments:\\n  head: {body: skull, long_axis: [0, 0, 1e0]}")
    {'name': 'tiny', 'segments': {'head': {'body': 'skull', 'long_axis': [0, 0, 1.0]}}}
    >>> load_plain("mass: 'quoted'") is NOT_PLAIN, load_plain("flag: yes") is NOT_PLAIN
    (True, True)
    """
    lines = []
    for line in text.split("\n"):
        content = line.split(" #", 1)[0].rstrip(" ")
        if content and not content.lstrip(" ").startswith("#"):
            lines.append(content)
    if not lines or _UNSAFE.search("\n".join(lines)):
        return NOT_PLAIN
    try:
        value, end = _block(lines, 0, 0, 0)
    except _Outside:
        return NOT_PLAIN
    return value if end == len(lines) else NOT_PLAIN


class _Outside(Exception):
    """The text leaves the subset (or is not valid YAML): PyYAML decides."""


def _block(lines: list[str], start: int, indent: int, depth: int) -> tuple[dict[str, Any], int]:
    """The block mapping whose keys start at column ``indent`` from line ``start``; the line after it."""
    if depth >= MAX_DEPTH:
        raise _Outside
    out: dict[str, Any] = {}
    i = start
    while i < len(lines):
        match = _KEY_LINE.fullmatch(lines[i])
        if match is None:
            raise _Outside
        here, key, rest = len(match[1]), match[2], match[3]
        if here < indent:
            break
        if here > indent or key in out or key in _RESERVED:
            raise _Outside
        i += 1
        if rest is None:
            deeper = _indent(lines[i]) if i < len(lines) else -1
            if deeper > indent:
                out[key], i = _block(lines, i, deeper, depth + 1)
            else:
                out[key] = None
        else:
            if i < len(lines) and _indent(lines[i]) > indent:
                raise _Outside  # a value continued on the next line
            out[key] = _value(rest, depth + 1)
    return out, i


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(" "))


def _value(text: str, depth: int) -> Any:
    """A value on one line: a flow list or mapping, or a scalar."""
    if text[:1] in "[{":
        value, end = _flow(text, 0, depth)
        if text[end:].strip():
            raise _Outside
        return value
    return _scalar(text.strip(), flow=False)


def _scalar(text: str, *, flow: bool) -> Any:
    if _INT.fullmatch(text):
        return int(text)
    if _FLOAT.fullmatch(text):
        return float(text)
    if text not in _RESERVED and (_FLOW_WORD if flow else _WORD).fullmatch(text):
        return text
    raise _Outside


def _flow(text: str, pos: int, depth: int) -> tuple[Any, int]:
    """The flow list or mapping opening at ``text[pos]``; the position after its closing bracket."""
    if depth >= MAX_DEPTH:
        raise _Outside
    opening = text[pos]
    closing = "]" if opening == "[" else "}"
    items: list[Any] = []
    mapping: dict[str, Any] = {}
    pos += 1
    while True:
        pos = _skip(text, pos)
        if pos < len(text) and text[pos] == closing and not items and not mapping:
            return ([] if opening == "[" else {}), pos + 1
        if opening == "{":
            colon = text.find(": ", pos)
            key = text[pos:colon] if colon >= 0 else ""
            if not _KEY_LINE.fullmatch(f"{key}:") or key in mapping or key in _RESERVED:
                raise _Outside
            value, pos = _item(text, colon + 2, depth)
            mapping[key] = value
        else:
            value, pos = _item(text, pos, depth)
            items.append(value)
        pos = _skip(text, pos)
        if pos >= len(text):
            raise _Outside
        if text[pos] == closing:
            return (items if opening == "[" else mapping), pos + 1
        if text[pos] != ",":
            raise _Outside
        pos += 1


def _item(text: str, pos: int, depth: int) -> tuple[Any, int]:
    """One entry of a flow collection: a nested collection or a scalar up to ``,``, ``]`` or ``}``."""
    pos = _skip(text, pos)
    if pos < len(text) and text[pos] in "[{":
        return _flow(text, pos, depth + 1)
    end = pos
    while end < len(text) and text[end] not in ",]}[{":
        end += 1
    scalar = text[pos:end].strip()
    if not scalar or ":" in scalar:
        raise _Outside
    return _scalar(scalar, flow=True), end


def _skip(text: str, pos: int) -> int:
    while pos < len(text) and text[pos] == " ":
        pos += 1
    return pos
