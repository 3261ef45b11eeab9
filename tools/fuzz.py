"""Fuzz ``injury-score`` over both readers and the schema parser.

Each case is a small valid log (HDF5 or CSV) or schema, mutated by hypothesis: cells
replaced by NaN, infinities, huge numbers, junk, stray quotes; rows, columns and
bytes dropped, duplicated or flipped; HDF5 datasets of the wrong dtype or shape,
soft, hard and external links, virtual datasets; schema keys and values replaced,
nested, aliased. Every case is scored through the command line, in process, and must
give:

- exit 0, 1 or 2, never a traceback or an internal error (exit 3), within a time limit;
- one stderr line per problem, each starting ``injury-score: ``;
- strict JSON on stdout (no NaN or Infinity);
- exit 2 (never 0) when a non-finite or implausible value was put in a mapped channel.

Run it longer than the suite does with::

    python -m tools.fuzz --cases 100000 --seed 1 [--target hdf5|csv|schema|all] [--out DIR]

It prints a line per failure (and writes the failing input to ``--out``) and a
summary with the count of cases, tracebacks, hangs, non-strict JSON and false passes.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import signal
import sys
import tempfile
import time
import traceback
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

G = 9.80665
N = 60
DT = 0.0005
TIME_LIMIT = 20.0
"""Seconds of CPU a case may take before it counts as a hang (CPU, so that a loaded machine does
not make slow cases of quick ones)."""
WALL_LIMIT = 300.0
"""Seconds a case may take on the clock, for a case that hangs without using the CPU."""
PROGRESS = 2000
"""Cases between two progress lines."""

BAD_NUMBERS = [math.nan, math.inf, -math.inf, 1e300, -1e200, 1e155, 3e9, 1e308]
"""Values that must make a mapped channel's log an error (non-finite or past the bound)."""
ODD_NUMBERS = [0.0, -0.0, 5e-324, 1e-300, 9.9e6, -9.9e6, 2.0 ** 53, 1e5]
"""Finite and plausible: must score or be a clean error, never a crash."""
JUNK_CELLS = ["", " ", "\"", "\"\"", "a\"b", "\"1,2\"", "1e", "0x10", "1_0", "nan(1)", "—", "\x00",
              "1,5", "\"\n\"", "∞", "1e999999", "-", "+", ".", "e5", "1" * 400, "x" * 140_000]
JUNK_TEXT = ["", "\n", "{", "[", "- ", ": :", "*a", "&a x", "!!python/object:os.system ls", "? ",
             "\t", "%YAML 1.1\n---", "{a: 1, a: 2}", "[" * 200, "{" * 50_000, "a: " * 50, "\x1b]0;x\x07", "name: \"\\n\""]


@dataclass
class Case:
    """One mutated input: the files to score, the options, and what it must give."""

    kind: str
    files: dict[str, bytes] = field(default_factory=dict)
    args: list[str] = field(default_factory=list)
    must_fail: bool = False
    mutations: list[str] = field(default_factory=list)
    bad: set[str] = field(default_factory=set)
    """Mapped channels holding a non-finite or implausible value: the log must be an error."""
    first_bad: dict[str, int] = field(default_factory=dict)
    """The first bad sample of each of them (a CSV keeps only the rows all its columns have)."""
    budget: int | None = None
    """Score with this memory budget (bytes): a log past it is streamed in chunks (None: the default)."""

    def must_be_error(self) -> bool:
        return self.must_fail or bool(self.bad)


@dataclass
class Tally:
    cases: int = 0
    tracebacks: int = 0
    hangs: int = 0
    nonstrict: int = 0
    false_passes: int = 0
    bad_stderr: int = 0
    statuses: dict[int, int] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)

    def bad(self) -> int:
        return self.tracebacks + self.hangs + self.nonstrict + self.false_passes + self.bad_stderr


# --------------------------------------------------------------------------- the base log


def base_channels() -> dict[str, np.ndarray]:
    """A head, chest and neck (canonical layout) whose measures are all finite."""
    t = np.arange(N) * DT
    pulse = np.where((t > 0.01) & (t < 0.02), 40 * G, 0.0)
    ident = np.tile([1.0, 0.0, 0.0, 0.0], (N, 1))
    force = np.column_stack([0 * t, 800 * np.sin(60 * t), 0 * t])
    return {
        "time": t,
        "bodies/head/acceleration": np.column_stack([0 * t, 0 * t, pulse + G]),
        "bodies/head/orientation": ident,
        "bodies/chest/acceleration": np.column_stack([pulse, 0 * t, 0 * t]),
        "bodies/chest/orientation": ident.copy(),
        "joints/neck/force_on_child": force,
        "joints/neck/force_on_parent": -force,
    }


MAPPED = frozenset(base_channels())

BUDGETS = [None, None, 1, 8000, 30000]
"""Memory budgets a log is scored with: the default (the fuzzer's logs fit it), or ones that stream
it in chunks of 1, about 3 and about 11 samples."""

BASE_SCHEMA = {
    "name": "fuzz",
    "missing_roles": "unavailable",
    "segments": {"head": {"body": "head"}, "chest": {"body": "chest", "mass": 20.0}},
    "joints": {"neck": {"joint": "neck", "axis": [0, 1, 0]}},
    "criteria": {"D_C": {"window": 0.003, "iarv": 60}},
}


def _mutate_values(data: st.DataObject, chans: dict[str, np.ndarray], case: Case) -> None:
    for _ in range(data.draw(st.integers(0, 3), label="value mutations")):
        name = data.draw(st.sampled_from(sorted(chans)), label="channel")
        arr = chans[name].astype(float)
        if arr.ndim == 0 or arr.shape[0] == 0:
            continue
        i = data.draw(st.integers(0, arr.shape[0] - 1), label="sample")
        bad = data.draw(st.booleans(), label="bad value")
        value = data.draw(st.sampled_from(BAD_NUMBERS if bad else ODD_NUMBERS), label="value")
        if arr.ndim == 1:
            arr[i] = value
        else:
            arr[i, data.draw(st.integers(0, arr.shape[1] - 1), label="component")] = value
        chans[name] = arr
        case.mutations.append(f"{name}[{i}]={value!r}")
        if bad and name in MAPPED:  # each is read by a measure or checked (unit quaternions)
            case.bad.add(name)
            case.first_bad[name] = min(i, case.first_bad.get(name, i))
    for name in list(case.bad):  # a later good value may have overwritten the bad one
        with np.errstate(invalid="ignore"):
            if not np.any(~np.isfinite(chans[name]) | (np.abs(chans[name]) > 1e9)):
                case.bad.discard(name)


def _mutate_structure(data: st.DataObject, chans: dict[str, np.ndarray], case: Case) -> None:
    for _ in range(data.draw(st.integers(0, 2), label="structure mutations")):
        op = data.draw(st.sampled_from(["drop", "truncate", "swap_time", "rename", "repeat_time", "shorten"]))
        name = data.draw(st.sampled_from(sorted(chans)), label="target")
        case.mutations.append(f"{op} {name}")
        if op == "drop":
            chans.pop(name)
        elif op == "truncate":
            chans[name] = chans[name][: data.draw(st.integers(0, N - 1))]
        elif op == "swap_time" and "time" in chans:
            t = chans["time"].copy()
            if t.size > 1:
                i = data.draw(st.integers(0, t.size - 2))
                t[i], t[i + 1] = t[i + 1], t[i]
            chans["time"] = t
        elif op == "rename":
            chans[name + data.draw(st.sampled_from(["_", ".x", "\n", "/x", " "]))] = chans.pop(name)
        elif op == "repeat_time" and "time" in chans:
            t = chans["time"].copy()
            if t.size > 1:
                t[data.draw(st.integers(1, t.size - 1))] = t[0]
            chans["time"] = t
        elif op == "shorten":
            k = data.draw(st.integers(1, N))
            for key in list(chans):
                chans[key] = chans[key][:k]


# --------------------------------------------------------------------------- CSV


def csv_bytes(chans: dict[str, np.ndarray], comments: list[str]) -> bytes:
    names, cols = [], []
    for name, arr in chans.items():
        arr = np.asarray(arr, dtype=float)
        if arr.ndim == 1:
            names.append(name)
            cols.append(arr[:, None])
        else:
            comps = "wxyz" if arr.shape[1] == 4 else "xyz"
            names += [f"{name}.{c}" for c in comps[: arr.shape[1]]]
            cols.append(arr)
    n = min((c.shape[0] for c in cols), default=0)
    rows = [",".join(names)]
    table = np.hstack([c[:n] for c in cols]) if cols else np.zeros((0, 0))
    rows += [",".join(repr(float(v)) for v in row) for row in table]
    return "\n".join(comments + rows).encode()


@st.composite
def csv_case(draw: Any) -> Case:
    data = draw(st.data())
    case = Case("csv")
    chans = base_channels()
    _mutate_structure(data, chans, case)
    _mutate_values(data, chans, case)
    comments = ["# schema: " + data.draw(st.sampled_from(["canonical", "fuzz-missing", "{a: [1, 2]}", "",
                                                         "[" * 3000, "&a [*a]", "\x1b[2J"]))]
    text = csv_bytes(chans, comments)
    rows = min((np.asarray(a).shape[0] for a in chans.values() if np.asarray(a).ndim), default=0)
    case.bad = {name for name in case.bad if case.first_bad[name] < rows}  # rows past the shortest are cut
    lines = text.split(b"\n")
    for _ in range(data.draw(st.integers(0, 3), label="text mutations")):
        op = data.draw(st.sampled_from(["cell", "quote", "drop_line", "dup_line", "bytes", "cut", "dup_col"]))
        k = data.draw(st.integers(1, max(1, len(lines) - 1)))
        case.mutations.append(f"text {op} line {k}")
        if op == "cell" and k < len(lines):
            cells = lines[k].split(b",")
            j = data.draw(st.integers(0, len(cells) - 1))
            cells[j] = data.draw(st.sampled_from(JUNK_CELLS)).encode("utf-8", "surrogatepass")
            lines[k] = b",".join(cells)
        elif op == "quote" and k < len(lines):
            at = data.draw(st.integers(0, len(lines[k])))
            lines[k] = lines[k][:at] + b'"' + lines[k][at:]
        elif op == "drop_line" and k < len(lines):
            lines.pop(k)
            case.bad.clear()  # the bad row may be gone
        elif op == "dup_line" and k < len(lines):
            lines.insert(k, lines[k])
        elif op == "bytes":
            lines[k % len(lines)] += data.draw(st.binary(max_size=8))
        elif op == "cut":
            lines = lines[:k]
            case.bad.clear()
        elif op == "dup_col" and len(lines) > 1:
            lines[1] = lines[1] + b"," + lines[1].split(b",")[-1]
    case.files["log.csv"] = b"\n".join(lines)
    if data.draw(st.booleans(), label="gzip"):
        import gzip
        case.files["log.csv"] = gzip.compress(case.files["log.csv"])
    case.args = ["--schema", "canonical"] if data.draw(st.booleans(), label="explicit") else []
    case.budget = data.draw(st.sampled_from(BUDGETS), label="memory budget")
    if case.budget is not None:
        case.mutations.append(f"memory budget {case.budget}")
    return case


# --------------------------------------------------------------------------- HDF5


@st.composite
def hdf5_case(draw: Any) -> Case:
    import h5py

    data = draw(st.data())
    case = Case("hdf5")
    chans = base_channels()
    _mutate_structure(data, chans, case)
    _mutate_values(data, chans, case)
    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        for name, arr in chans.items():
            try:
                f[name] = _odd_dtype(data, arr, case, name)
            except (ValueError, TypeError, KeyError, OSError):
                case.bad.discard(name)
        attr = data.draw(st.sampled_from(["canonical", None, "nope", json.dumps(BASE_SCHEMA), "[" * 2000,
                                          "a: &a [*a, *a]", 7, "name: \"x\\e\"\n" + json.dumps(BASE_SCHEMA)[1:-1]]))
        if attr is not None:
            f.attrs["schema"] = attr
            case.mutations.append(f"schema attr {str(attr)[:40]!r}")
        for _ in range(data.draw(st.integers(0, 2), label="links")):
            try:
                _link(data, f, case)
            except (ValueError, TypeError, KeyError, OSError):
                case.mutations.append("(link not made)")
        if data.draw(st.booleans(), label="mass attr"):
            f.require_group("bodies/chest").attrs["mass"] = data.draw(
                st.sampled_from([20.0, -1.0, math.nan, 1e300, "heavy", np.array([1.0, 2.0])]))
    raw = bytearray(buf.getvalue())
    for _ in range(data.draw(st.integers(0, 2), label="byte flips")):
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] = data.draw(st.integers(0, 255))
        case.mutations.append(f"byte {i}")
        case.bad.clear()  # a flipped byte may rename or unmake what was bad
        case.must_fail = False
    if data.draw(st.integers(0, 9), label="truncate?") == 0:
        raw = raw[: data.draw(st.integers(8, len(raw)))]
        case.mutations.append(f"cut to {len(raw)}")
        case.bad.clear()
        case.must_fail = False
    case.files["log.h5"] = bytes(raw)
    case.args = ["--schema", "canonical"] if data.draw(st.booleans(), label="explicit") else []
    case.budget = data.draw(st.sampled_from(BUDGETS), label="memory budget")
    if case.budget is not None:
        case.mutations.append(f"memory budget {case.budget}")
    return case


def _odd_dtype(data: st.DataObject, arr: np.ndarray, case: Case, name: str) -> Any:
    kind = data.draw(st.sampled_from(["f8"] * 6 + ["f4", "i4", "u1", "bool", "str", "f2", "scalar", "3d"]))
    if kind == "f8":
        return arr
    case.mutations.append(f"dtype {kind} for {name}")
    if kind in ("i4", "u1", "bool"):
        case.bad.discard(name)  # the bad value does not survive the cast
        with np.errstate(all="ignore"):
            return np.nan_to_num(arr, nan=0, posinf=0, neginf=0).astype(kind)
    if kind == "str":
        return np.array([str(v).encode() for v in np.ravel(arr)[:10]])
    if kind == "scalar":
        return float(np.ravel(arr)[0]) if arr.size else 0.0
    if kind == "3d":
        return np.asarray(arr, dtype=float).reshape(arr.shape[0], -1, 1)
    with np.errstate(all="ignore"):
        return np.asarray(arr).astype(kind)  # f4, f2: a bad value stays bad (inf past their range)


def _link(data: st.DataObject, f: Any, case: Case) -> None:
    import h5py

    names: list[str] = []
    f.visit(names.append)
    datasets = [n for n in names if isinstance(f.get(n), h5py.Dataset)]
    if not datasets:
        return
    target = data.draw(st.sampled_from(datasets), label="link target")
    op = data.draw(st.sampled_from(["soft", "hard", "external", "dangling", "virtual"]))
    mapped = target in MAPPED
    case.mutations.append(f"{op} link to {target}")
    moved = f"stash/{target.replace('/', '_')}"
    if op in ("soft", "hard"):
        f.move(target, moved)
        f[target] = h5py.SoftLink("/" + moved) if op == "soft" else f[moved]
    elif op == "external":
        del f[target]
        f[target] = h5py.ExternalLink("missing-source.h5", "/" + target)
        case.must_fail |= mapped
    elif op == "dangling":
        del f[target]
        f[target] = h5py.SoftLink("/nowhere/" + target)
        case.must_fail |= mapped
    elif op == "virtual":
        shape = f[target].shape
        dtype = f[target].dtype
        del f[target]
        layout = h5py.VirtualLayout(shape=shape, dtype=dtype)
        layout[...] = h5py.VirtualSource("missing-source.h5", "/" + target, shape=shape)
        f.create_virtual_dataset(target, layout, fillvalue=0)
        case.must_fail |= mapped


# --------------------------------------------------------------------------- schemas


def _mutate_tree(data: st.DataObject, node: Any, case: Case, depth: int = 0) -> Any:
    if isinstance(node, dict) and node and depth < 4 and data.draw(st.integers(0, 3)) > 0:
        key = data.draw(st.sampled_from(sorted(node)))
        node = dict(node)
        node[key] = _mutate_tree(data, node[key], case, depth + 1)
        return node
    choice = data.draw(st.sampled_from(["nan", "inf", "huge", "neg", "str", "list", "dict", "none", "bool",
                                        "template", "tiny", "keep"]))
    case.mutations.append(f"value {choice} at depth {depth}")
    return {"nan": math.nan, "inf": -math.inf, "huge": 1e308, "neg": -3, "str": "{body}x\x1b",
            "list": [0, 0, 0], "dict": {"a": {"b": None}}, "none": None, "bool": True,
            "template": "{body!r}/{0}/{joint", "tiny": 1e-320, "keep": node}[choice]


@st.composite
def schema_case(draw: Any) -> Case:
    import yaml

    data = draw(st.data())
    case = Case("schema")
    tree = _mutate_tree(data, BASE_SCHEMA, case)
    if isinstance(tree, dict) and data.draw(st.booleans(), label="unknown key"):
        tree = {**tree, data.draw(st.sampled_from(["segment", "joints ", "criteria.D_C", "\n"])): {}}
    text = yaml.safe_dump(tree, allow_unicode=True, width=10_000)
    for _ in range(data.draw(st.integers(0, 2), label="text mutations")):
        at = data.draw(st.integers(0, len(text)))
        text = text[:at] + data.draw(st.sampled_from(JUNK_TEXT)) + text[at:]
        case.mutations.append(f"text at {at}")
    case.files["schema.yaml"] = text.encode("utf-8", "surrogatepass")
    case.files["log.csv"] = csv_bytes(base_channels(), [])
    case.args = ["--schema", "{dir}/schema.yaml"]
    return case


# --------------------------------------------------------------------------- running a case


class Hang(BaseException):
    """A case past its time limit: a BaseException, so that the command's own handling of
    unexpected errors (exit 3) cannot take it for a bug in a log."""


@contextmanager
def time_limit(cpu: float, wall: float) -> Iterator[None]:
    """Raise :class:`Hang` in the body after ``cpu`` seconds of this process's CPU or ``wall`` seconds."""
    def expire(signum: int, frame: Any) -> None:
        raise Hang(f"case took more than {cpu:g} s of CPU" if signum == signal.SIGPROF
                   else f"case took more than {wall:g} s")

    old = {sig: signal.signal(sig, expire) for sig in (signal.SIGPROF, signal.SIGALRM)}
    signal.setitimer(signal.ITIMER_PROF, cpu)
    signal.setitimer(signal.ITIMER_REAL, wall)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.setitimer(signal.ITIMER_REAL, 0)
        for sig, handler in old.items():
            signal.signal(sig, handler)


@contextmanager
def memory_budget(budget: int | None) -> Iterator[None]:
    """Score with ``budget`` bytes of memory (None: as the command does), so that the fuzzer's small
    logs also go through the chunked path a huge log takes (the command has no option for it)."""
    from injurycli import api

    if budget is None:
        yield
        return
    functions = [api.score_file, api.check_file]
    saved = [dict(f.__kwdefaults__) for f in functions]
    for f in functions:
        f.__kwdefaults__["memory_budget"] = budget
    try:
        yield
    finally:
        for f, defaults in zip(functions, saved):
            f.__kwdefaults__.clear()
            f.__kwdefaults__.update(defaults)


def _strict(text: str) -> Any:
    def refuse(name: str) -> None:
        raise ValueError(f"non-strict JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def run_case(case: Case, tally: Tally, out: Path | None = None) -> None:
    """Score one case through the command line and judge it."""
    from click.testing import CliRunner

    from injurycli.cli import main

    tally.cases += 1
    with tempfile.TemporaryDirectory() as tmp:
        for name, content in case.files.items():
            Path(tmp, name).write_bytes(content)
        log = next(n for n in case.files if n.startswith("log"))
        args = ["-f", "json", *(a.format(dir=tmp) for a in case.args), str(Path(tmp, log))]
        problem = None
        try:
            with time_limit(TIME_LIMIT, WALL_LIMIT), memory_budget(case.budget):
                result = CliRunner().invoke(main, args, catch_exceptions=True)
        except Hang as exc:
            tally.hangs += 1
            problem = f"hang: {exc}"
        else:
            code = result.exit_code
            tally.statuses[code] = tally.statuses.get(code, 0) + 1
            problem = _judge(case, result, tally)
    if problem:
        _record(case, problem, tally, out)
    if tally.cases % PROGRESS == 0:
        print(f"progress: {tally.cases} cases, {tally.bad()} failures", flush=True)


def _judge(case: Case, result: Any, tally: Tally) -> str | None:
    code = result.exit_code
    if result.exception is not None and not isinstance(result.exception, SystemExit) or code not in (0, 1, 2) \
            or "Traceback" in result.stderr or "internal error" in result.stderr:
        tally.tracebacks += 1
        exc = result.exception
        detail = "".join(traceback.format_exception(exc)) if exc and not isinstance(exc, SystemExit) else ""
        return f"exit {code}: {result.stderr.strip()[-400:]} {detail[-1500:]}"
    if any(not line.startswith("injury-score: ") for line in result.stderr.splitlines()):
        tally.bad_stderr += 1
        return f"stderr line without the prefix: {result.stderr[:300]!r}"
    try:
        record = _strict(result.stdout)
    except ValueError as exc:
        tally.nonstrict += 1
        return f"stdout is not strict JSON ({exc}): {result.stdout[:300]!r}"
    if case.must_be_error() and code != 2:
        tally.false_passes += 1
        return f"exit {code} for a log with bad data ({'; '.join(case.mutations)}): {json.dumps(record)[:300]}"
    return None


def _record(case: Case, problem: str, tally: Tally, out: Path | None) -> None:
    tally.failures.append(f"{case.kind}: {problem} [{'; '.join(case.mutations)}]")
    print(f"FAIL {case.kind} #{tally.cases}: {problem}\n  mutations: {'; '.join(case.mutations)}", flush=True)
    if out is not None:
        folder = out / f"{case.kind}-{tally.cases}"
        folder.mkdir(parents=True, exist_ok=True)
        for name, content in case.files.items():
            (folder / name).write_bytes(content)
        (folder / "problem.txt").write_text(f"{problem}\nargs: {case.args}\n{case.mutations}\n")


STRATEGIES = {"csv": csv_case, "hdf5": hdf5_case, "schema": schema_case}


def fuzz(target: str, cases: int, seed_value: int, tally: Tally, out: Path | None = None) -> Tally:
    """Run ``cases`` hypothesis-generated cases of one target, seeded; failures are tallied, not raised."""

    @seed(seed_value)
    @settings(max_examples=cases, deadline=None, database=None, derandomize=False,
              suppress_health_check=list(HealthCheck), phases=["generate"])
    @given(STRATEGIES[target]())
    def one(case: Case) -> None:
        run_case(case, tally, out)

    one()
    return tally


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.fuzz", description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=1000, help="cases in all, split over the targets")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--target", choices=[*STRATEGIES, "all"], default="all")
    parser.add_argument("--out", type=Path, help="write each failing input to a folder here")
    args = parser.parse_args(argv)
    targets = list(STRATEGIES) if args.target == "all" else [args.target]
    tally = Tally()
    start = time.perf_counter()
    for k, target in enumerate(targets):
        share = args.cases // len(targets) + (1 if k < args.cases % len(targets) else 0)
        before, failures, begun = tally.cases, tally.bad(), time.perf_counter()
        fuzz(target, share, args.seed + k, tally, args.out)
        print(f"{target}: {tally.cases - before} cases, {tally.bad() - failures} failures, "
              f"{time.perf_counter() - begun:.0f} s", flush=True)
    elapsed = time.perf_counter() - start
    print(f"fuzz: {tally.cases} cases in {elapsed:.0f} s; {tally.tracebacks} tracebacks or internal errors, "
          f"{tally.hangs} hangs, {tally.nonstrict} non-strict JSON, {tally.false_passes} exit 0/1 on bad data, "
          f"{tally.bad_stderr} bad stderr lines; exit statuses {dict(sorted(tally.statuses.items()))}")
    return 1 if tally.bad() else 0


if __name__ == "__main__":
    sys.exit(main())
