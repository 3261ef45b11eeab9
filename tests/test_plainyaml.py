"""The plain-YAML reader gives what PyYAML gives, or declines; what it declines PyYAML reads.

PyYAML's own loader (with the YAML 1.2 floats of :mod:`injurycli.files.yamlio`) is the judge:
on the bundled schemas, on texts that leave the subset in every way the reader knows of, and
on a seeded, bounded fuzz of schema texts."""

from __future__ import annotations

import math
import random
import re
import subprocess
import sys

import h5py
import pytest

from injurycli.files import plainyaml, yamlio
from injurycli.files.plainyaml import NOT_PLAIN, load_plain
from injurycli.files.schema import bundled_schemas

SAMPLES = __import__("pathlib").Path(__file__).resolve().parents[1] / "samples"


def pyyaml(text: str):
    loader = yamlio._loaders()["_BoundedLoader"](text)
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


def same(a, b) -> bool:
    """Equal and of the same types all the way down (1 is not 1.0 nor True; -0.0 is not 0.0)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return a == b and math.copysign(1, a) == math.copysign(1, b)
    return a == b


def agrees(text: str) -> bool:
    """Whether the plain reader read ``text`` (then PyYAML must read the same); False if it declined."""
    plain = load_plain(text)
    if plain is NOT_PLAIN:
        return False
    assert same(plain, pyyaml(text)), text
    return True


def texts() -> list[str]:
    out = [path.read_text("utf-8") for path in bundled_schemas().values()]
    for log in sorted(SAMPLES.glob("*.h5")):
        with h5py.File(log, "r") as fh:
            out.append(fh.attrs["schema"])
    return out


def test_the_bundled_schemas_and_those_the_samples_carry_read_as_pyyaml_reads_them():
    read = {text: agrees(text) for text in texts()}
    assert all(ok for text, ok in read.items() if "\nname: cmu-humanoid\n" in text)  # the samples' own
    assert sum(read.values()) >= 3  # canonical, cmu-humanoid and gym-humanoid; not the folded or digit-led


@pytest.mark.parametrize("value", [
    "yes", "No", "ON", "off", "True", "FALSE", "null", "Null", "~", "010", "0o17", "0x1F", "1_000",
    "1:30", "2001-12-14", ".inf", "-.inf", ".nan", "1.", ".5", "+1", "+1.5", "'quoted'", '"quoted"',
    "&anchor 1", "*alias", "!!str 1", "|", ">", "a  b", "a: b", "a:b", "a#b", "- 1", "[1, 2,]", "{a: 1,}",
    "{a:1}", "[1, [2, {b: yes}]]", "{yes: 1}", "@x", "`x`", "%x", "x\ty", "caf\u00e9", "a\\b", "? a",
])
def test_what_the_reader_declines_is_left_to_pyyaml(value):
    text = f"name: tiny\nkey: {value}\n"
    assert load_plain(text) is NOT_PLAIN, value


@pytest.mark.parametrize("value, expected", [
    ("", None), ("0", 0), ("-0", 0), ("12", 12), ("-7", -7), ("0.5", 0.5), ("-0.0", -0.0), ("1e3", 1000.0),
    ("1.5e-3", 0.0015), ("2E+2", 200.0), ("00.25", 0.25), ("m/s^2", "m/s^2"), ("N*m", "N*m"),
    ("yesterday", "yesterday"), ("Nullable", "Nullable"), ("a b (c, d)", "a b (c, d)"),
    ("[0.0, -1.0, 0.0]", [0.0, -1.0, 0.0]), ("[]", []), ("{}", {}), ("{a: [1, 2], b: {c: x}}", {"a": [1, 2], "b": {"c": "x"}}),
])
def test_what_the_reader_reads_it_reads_as_pyyaml(value, expected):
    text = f"key: {value}  # a comment\n"
    assert agrees(text) and same(load_plain(text)["key"], expected)


@pytest.mark.parametrize("text", [
    "a: 1\n  b: 2\n",                 # a value continued on a deeper line
    "a:\n  b: 1\n c: 2\n",            # a dedent to no level
    "a: 1\na: 2\n",                   # a repeated key
    "  a: 1\n",                       # an indented document
    "a:\n- 1\n",                      # a block list
    "a: [1,\n  2]\n",                 # a flow list over two lines
    "---\na: 1\n", "a: 1\n...\n",     # document markers
    "# only a comment\n",
])
def test_layouts_outside_the_subset_are_left_to_pyyaml(text):
    assert load_plain(text) is NOT_PLAIN


def test_a_seeded_fuzz_of_schema_texts_never_reads_what_pyyaml_reads_otherwise():
    rng = random.Random(20261215)
    pieces = list("abXZ_09.-+eE:, []{}#\n\t'\"&*!|>%@?~/^()=<;") + [
        "yes", "null", "On", "0x1", "1_0", "07", "1:30", ".inf", "- ", ": ", "\n  ", "\n    ", "1e3", "-0", "\r\n"]
    sources = texts()
    read = declined = 0
    for _ in range(1500):
        lines = rng.choice(sources).split("\n")
        for _ in range(rng.randint(1, 3)):
            k = rng.randrange(len(lines))
            pos = rng.randint(0, len(lines[k]))
            cut = rng.randint(0, 3)
            lines[k] = lines[k][:pos] + (rng.choice(pieces) if rng.random() < 0.7 else "") + lines[k][pos + cut:]
        text = "\n".join(lines)
        plain = load_plain(text)
        if plain is NOT_PLAIN:
            declined += 1
            continue
        read += 1
        assert same(plain, pyyaml(text)), text  # PyYAML raising here: the reader read invalid YAML
    assert read > 100 and declined > 100


def test_a_plain_schema_is_parsed_and_validated_without_importing_yaml():
    code = ("import sys\nfrom injurycli.files.schema import load_schema, parse_schema\n"
            "s = load_schema('cmu-humanoid')\n"
            "assert s.segment_channel('head', 'acceleration') == 'bodies/head/acceleration'\n"
            "assert 'yaml' not in sys.modules, 'yaml imported'\n"
            "parse_schema('segments: {head: {body: h}}\\nname: \"quoted\"')\n"
            "assert 'yaml' in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], check=True)


SCANNED = {  # each scanner of the plain reader and the regular expression it stands for
    "_unsafe": (lambda text: plainyaml._unsafe(text),
                lambda text: re.search(r"[^\x20-\x7e\n]|['\"&!|>%@`?\\]|(?<=[^ \n])#|^---|^\.\.\.", text, re.M)
                is not None),
    "_key_line": (lambda text: plainyaml._key_line(text),
                  lambda text: None if (m := re.fullmatch(r"( *)([A-Za-z_][A-Za-z0-9_]*):(?: +(.*))?", text)) is None
                  else (len(m[1]), m[2], m[3])),
    "_is_int": (plainyaml._is_int, lambda text: re.fullmatch(r"-?(?:0|[1-9][0-9]*)", text) is not None),
    "_is_float": (plainyaml._is_float, lambda text: re.fullmatch(
        r"-?[0-9]+(?:\.[0-9]+(?:[eE][-+]?[0-9]+)?|[eE][-+]?[0-9]+)", text) is not None),
    "_is_word": (lambda text: plainyaml._is_word(text, flow=False), lambda text: re.fullmatch(
        r"[A-Za-z_][A-Za-z0-9_./*^+-]*(?: [A-Za-z0-9_./*^+(),;-]+)*", text) is not None),
    "_is_word flow": (lambda text: plainyaml._is_word(text, flow=True), lambda text: re.fullmatch(
        r"[A-Za-z_][A-Za-z0-9_./*^+-]*(?: [A-Za-z0-9_./*^+()-]+)*", text) is not None),
}


@pytest.mark.parametrize("name", list(SCANNED))
def test_each_scanner_is_the_regular_expression_it_stands_for(name):
    """On a seeded fuzz of short texts over the characters the expressions tell apart (digits,
    signs, dots, exponents, colons, spaces, newlines, '#', quotes, brackets, a tab, a control and a
    non-ASCII character), and on the lines and words of the bundled schemas."""
    ours, expression = SCANNED[name]
    rng = random.Random(9)
    alphabet = list("0123456789-+.eE:_aZ# \n-.'\"()[],;{}*^/!\t\x7f\xe9") + ["---", "...", "e5", "1.5", "ab: "]
    cases = [rng.choice(["", "-", "a", " ", "0", "--"]) + "".join(rng.choices(alphabet, k=rng.randint(0, 8)))
             for _ in range(20000)]
    for text in texts():
        cases += text.split("\n") + text.split() + [text]
    if name == "_key_line":  # given one line at a time
        cases = [text for text in cases if "\n" not in text]
    assert {bool(expression(text)) for text in cases} == {True, False}  # the fuzz reaches both sides
    for text in cases:
        assert ours(text) == expression(text), repr(text)
