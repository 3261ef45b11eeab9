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

from typing import Any

NOT_PLAIN = object()
"""What :func:`load_plain` returns for text outside the subset it reads."""
MAX_DEPTH = 16
"""Levels of nesting read here at most; deeper text is PyYAML's (and its bound's)."""

_NAME_START = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_")
_WORD_CHARS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_./*^+-")
"""What a plain word starts with, and may hold in its first part: ``[A-Za-z_][A-Za-z0-9_./*^+-]*``."""
_LATER_WORD_CHARS = {False: _WORD_CHARS | frozenset("(),;"), True: _WORD_CHARS | frozenset("()")}
"""What each later part of a word (after one space) may hold, in block and in flow context."""
_RESERVED = frozenset(
    f(word) for word in ("yes", "no", "true", "false", "on", "off", "null")
    for f in (str.lower, str.title, str.upper))
"""Plain words that YAML 1.1 (PyYAML's resolvers) reads as booleans or null, in the three
spellings it knows; left to PyYAML, as is every other word it might not read as a string."""
_QUOTING = "'\"&!|>%@`?\\"
"""Characters a plain schema does not need and that PyYAML gives a meaning to (quotes, anchors,
tags, block scalars, directives, explicit keys, escapes)."""

# The scanners below are written with str methods rather than regular expressions, whose
# compilation cost a one-log run more than its whole parse of a schema; tests/test_plainyaml.py
# checks each against the regular expression it stands for.


def _unsafe(text: str) -> bool:
    r"""Whether ``text`` holds anything PyYAML gives a meaning to that a plain schema does not
    need: :data:`_QUOTING`, a document marker (``---``, ``...``) starting a line, a ``#`` that
    is not a comment, a tab, a control or non-ASCII character (an alias's ``*`` cannot start a
    word). As ``[^\x20-\x7e\n]|['"&!|>%@`?\\]|(?<=[^ \n])#|^---|^\.\.\.`` (multi-line)."""
    if not text.isascii() or not text.replace("\n", "").isprintable():
        return True
    if any(c in text for c in _QUOTING):
        return True
    if text.startswith(("---", "...")) or "\n---" in text or "\n..." in text:
        return True
    at = text.find("#")
    while at >= 0:
        if at > 0 and text[at - 1] not in " \n":
            return True
        at = text.find("#", at + 1)
    return False


def _key_line(line: str) -> tuple[int, str, str | None] | None:
    """A ``key:`` line's indent, key and value (None when nothing follows the colon), or None
    for any other line. As ``( *)([A-Za-z_][A-Za-z0-9_]*):(?: +(.*))?``."""
    body = line.lstrip(" ")
    key, colon, after = body.partition(":")
    if not colon or not _is_key(key) or after[:1] not in ("", " "):
        return None
    return len(line) - len(body), key, after.lstrip(" ") if after else None


def _is_key(text: str) -> bool:
    """``[A-Za-z_][A-Za-z0-9_]*``."""
    return text.isascii() and text.isidentifier()


def _is_int(text: str) -> bool:
    """``-?(?:0|[1-9][0-9]*)``."""
    digits = text[1:] if text[:1] == "-" else text
    return digits.isascii() and digits.isdigit() and (digits == "0" or digits[0] != "0")


def _is_float(text: str) -> bool:
    r"""``-?[0-9]+(?:\.[0-9]+(?:[eE][-+]?[0-9]+)?|[eE][-+]?[0-9]+)``."""
    if not text.isascii():
        return False
    mantissa, e, exponent = (text[1:] if text[:1] == "-" else text).replace("E", "e").partition("e")
    if e and not (exponent[1:] if exponent[:1] in ("+", "-") else exponent).isdigit():
        return False
    whole, dot, fraction = mantissa.partition(".")
    return whole.isdigit() and (fraction.isdigit() if dot else bool(e))


def _is_word(text: str, *, flow: bool) -> bool:
    """A plain word: ``[A-Za-z_][A-Za-z0-9_./*^+-]*(?: [A-Za-z0-9_./*^+(),;-]+)*``, without
    ``,`` and ``;`` in flow context."""
    first, *later = text.split(" ")
    allowed = _LATER_WORD_CHARS[flow]
    return first[:1] in _NAME_START and _WORD_CHARS.issuperset(first) and \
        all(part and allowed.issuperset(part) for part in later)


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
    if not lines or _unsafe("\n".join(lines)):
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
        match = _key_line(lines[i])
        if match is None:
            raise _Outside
        here, key, rest = match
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
    if _is_int(text):
        return int(text)
    if _is_float(text):
        return float(text)
    if text not in _RESERVED and _is_word(text, flow=flow):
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
            if not _is_key(key.lstrip(" ")) or key in mapping or key in _RESERVED:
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
