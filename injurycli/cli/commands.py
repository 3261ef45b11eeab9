"""The ``injury-score`` command: parse options, call the library once per log, render.

Results go to stdout, diagnostics (errors, warnings, the batch summary) to
stderr. Exit status (docs/model.md §8, README "Exit status and CI"): 0 all logs scored
and none above ``--fail-above``; 1 some log above a threshold; 2 a usage error,
a log or schema that could not be scored, a threshold that cannot be evaluated
on a log, or output that could not be written; 3 an internal error (a bug);
130 interrupted; 141 standard output closed (a broken pipe), quietly. Every log
is attempted and gets one record and one line on stderr whatever happens to it;
the worst status wins.
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import sys
import warnings
from typing import TYPE_CHECKING, Any, Iterator, Sequence

import click

from injurycli.core.records import record
from injurycli import __version__
from injurycli.core.aggregate import AGGREGATES
from injurycli.core.errors import InjuryError
from injurycli.cli.options import CRASH_HELP, ByteSize
from injurycli.cli.exits import EXIT_ABOVE, EXIT_BUG, EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, PROG, bug, run, say, say_error

if TYPE_CHECKING:  # pragma: no cover
    from injurycli.cli import render

# Imported when first needed, so that ``--version`` and ``--help`` import no more than click:
# injurycli.core.catalogue (measure ids and regions), injurycli.cli.render, the readers.

EXAMPLES = """\b
Examples (in a clone of the repository, which bundles these samples and schemas):
  injury-score samples/head_first.h5       table of measures, regions, aggregate
  injury-score --schema schemas/cmu-humanoid.yaml samples/feet_first.csv.gz
                                           read a log through a schema (a name or a file)
  injury-score -f json samples/*.h5 > scores.json
  injury-score -f csv samples/*.h5 samples/*.csv.gz     one row per log
  gzip -dc samples/feet_first.csv.gz | injury-score -   read CSV from standard input
  injury-score --fail-above 1 samples/head_first.h5     exit 1 if the mean is above 1 (for CI)
  injury-score --fail-above D_H=0.8 --fail-above neck=1 samples/head_first.h5
  injury-score --check --schema cmu-humanoid samples/feet_first.h5
  injury-score schema show cmu-humanoid > my-humanoid.yaml   a schema to start from
  injury-score --list-schemas
  injury-score --criteria

\b
Exit status: 0 scored and none above --fail-above; 1 above a threshold;
2 usage error, a log or schema that could not be scored, or a threshold that
cannot be evaluated on a log; 3 internal error (a bug); 130 interrupted;
141 output pipe closed.
"""

@record(frozen=True)
class Threshold:
    """One ``--fail-above``: a target (the chosen aggregate, an aggregate, a region,
    a measure id or ``any`` measure) and the value it must not exceed."""

    target: str | None
    limit: float

    def label(self, method: str) -> str:
        return f"{self.target or method} above {self.limit:g}"

    def option(self) -> str:
        """As given on the command line, for messages."""
        return f"--fail-above {self.target + '=' if self.target else ''}{self.limit:g}"


def _parse_threshold(ctx: click.Context, param: click.Parameter, values: Sequence[str]) -> list[Threshold]:
    out = []
    for text in values:
        target, sep, number = text.rpartition("=")
        target = target.strip() if sep else None
        try:
            limit = float(number)
        except ValueError:
            limit = math.nan
        if not math.isfinite(limit):
            raise click.BadParameter(f"{text!r}: expected a finite number X or NAME=X", ctx=ctx,
                                     param=param) from None
        known = _targets()
        if target is not None and target not in known:
            from injurycli.files.schema import did_you_mean
            raise click.BadParameter(
                f"{text!r}: unknown {target!r}{did_you_mean(target, known)}; use a measure id, a region, "
                f"an aggregate or 'any'", ctx=ctx, param=param)
        out.append(Threshold(target, limit))
    return out


def _targets() -> list[str]:
    """What ``--fail-above NAME=X`` may name: measure ids, regions, aggregates and ``any``."""
    from injurycli.core import catalogue

    return [*catalogue.ids(), *catalogue.regions(), *AGGREGATES, "any"]


def above(value: float, limit: float) -> bool:
    """Strictly above, ignoring rounding noise: within 1e-9 (relative) counts as equal."""
    return value > limit + 1e-9 * max(1.0, abs(limit))


class Unevaluable(Exception):
    """A ``--fail-above`` that a scored log cannot be tested against; the message says why."""


def _tested(record: dict[str, Any], th: Threshold) -> tuple[str | None, float]:
    """What a threshold tests in a record: (the measure that gives it, for ``any``; its value).

    Raises
    ------
    Unevaluable
        The aggregate, region or measure has no value in this log.
    """
    measures: dict[str, Any] = record["measures"]
    if th.target == "any":
        values = {mid: m["value"] for mid, m in measures.items() if m.get("value") is not None}
        if not values:
            raise Unevaluable("no measure is available")
        worst = max(values, key=lambda mid: values[mid])
        return worst, values[worst]
    if th.target is None or th.target in AGGREGATES:
        method = th.target or record["aggregate"]["method"]
        value = record["aggregates"].get(method)
        if value is None:
            raise Unevaluable(f"the {method} aggregate has no value (no measure is available)")
        return None, value
    from injurycli.core import catalogue

    if th.target in catalogue.regions():
        value = record["regions"].get(th.target)
        if value is None:
            in_region = [mid for mid, m in measures.items() if m.get("region") == th.target]
            reasons = "; ".join(f"{mid}: {measures[mid].get('reason')}" for mid in in_region)
            raise Unevaluable(f"no measure of region {th.target} is available ({reasons})")
        return None, value
    m = measures[th.target]
    if m.get("value") is None:
        raise Unevaluable(f"{th.target} is not available ({m.get('reason')})")
    return None, m["value"]


def exceeded(record: dict[str, Any], thresholds: Sequence[Threshold]) -> tuple[list[str], list[str]]:
    """Test a scored record against every threshold.

    Returns
    -------
    above : list of str
        The thresholds it exceeds (strictly above), as phrases; for ``any``, naming
        the measure that crossed (``any above 1 (D_NC 3.40478)``).
    unevaluable : list of str
        The thresholds it cannot be tested against, each naming the option and why.
    """
    found, cannot = [], []
    method = record["aggregate"]["method"]
    for th in thresholds:
        try:
            measure, value = _tested(record, th)
        except Unevaluable as exc:
            cannot.append(f"cannot evaluate {th.option()}: {exc}")
            continue
        if above(value, th.limit):
            found.append(f"{th.label(method)} ({measure + ' ' if measure else ''}{value:.6g})")
    return found, cannot


def _use_color(flag: bool | None) -> bool:
    if os.environ.get("NO_COLOR"):
        return False
    if flag is not None:
        return flag
    return sys.stdout.isatty()


def complete_bundled_schema(ctx: click.Context, param: click.Parameter, incomplete: str) -> list[Any]:
    """Shell completion: the bundled schema names that start with what was typed."""
    from click.shell_completion import CompletionItem

    from injurycli.files.schema import bundled_schemas

    return [CompletionItem(name) for name in bundled_schemas() if name.startswith(incomplete)]


def _complete_schema(ctx: click.Context, param: click.Parameter, incomplete: str) -> list[Any]:
    """Shell completion for ``--schema``: bundled names, then YAML files."""
    from click.shell_completion import CompletionItem

    return [*complete_bundled_schema(ctx, param, incomplete), CompletionItem(incomplete, type="file")]


def _complete_log(ctx: click.Context, param: click.Parameter, incomplete: str) -> list[Any]:
    """Shell completion for LOG: a subcommand's name as the first word, and files."""
    from click.shell_completion import CompletionItem

    first = not ctx.params.get("logs")
    names = [CompletionItem(n) for n in SUBCOMMANDS if first and n.startswith(incomplete)]
    return [*names, CompletionItem(incomplete, type="file")]


class FormatChoice(click.Choice):
    """``--format``: the names of :data:`injurycli.cli.render.RENDERERS`, read when asked."""

    def __init__(self) -> None:
        super().__init__([])

    @property  # type: ignore[override]
    def choices(self) -> tuple[str, ...]:
        from injurycli.cli import render

        return tuple(render.RENDERERS)

    @choices.setter
    def choices(self, value: Any) -> None:
        pass  # always the registry's


SUBCOMMANDS: dict[str, str] = {
    "compare": "injurycli.cli.compare:compare",
    "schema": "injurycli.cli.schema:schema",
    "report": "injurycli.cli.report:report",
}
"""Subcommands of ``injury-score``: name -> ``module:attribute`` of a click command, imported only
when that subcommand runs or help is shown. A new subcommand is one module and one line here."""


def _load(target: str) -> click.Command:
    from importlib import import_module

    module, _, attr = target.partition(":")
    return getattr(import_module(module), attr)


class ScoreCommand(click.Command):
    """Scoring is the default: ``injury-score LOG...``. A first argument naming one of
    :data:`SUBCOMMANDS` runs that subcommand instead (``injury-score NAME ...``); to score a
    log whose file is named like a subcommand, write ``./NAME``."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None, **extra: Any) -> Any:
        """Run scoring or the subcommand named first, with the exit statuses of :mod:`injurycli.cli.exits`."""
        args = list(sys.argv[1:] if args is None else args)
        command: click.Command = self
        prog_name = prog_name or PROG
        if args and args[0] in SUBCOMMANDS:
            command, prog_name, args = _load(SUBCOMMANDS[args[0]]), f"{prog_name} {args[0]}", args[1:]
        with collection_paused() if command is self else contextlib.nullcontext():
            if not extra.pop("standalone_mode", True):
                return click.Command.main(command, args, prog_name=prog_name, standalone_mode=False, **extra)
            sys.exit(run(command, args, prog_name, debug=("--debug" in args) if command is self else None, **extra))

    def _main_shell_completion(self, ctx_args: Any, prog_name: str, complete_var: str | None = None) -> None:
        """Completion after a subcommand's name is that subcommand's (its words shifted by one)."""
        words = os.environ.get("COMP_WORDS", "").split()
        cword = os.environ.get("COMP_CWORD", "")
        past_name = int(cword) >= 2 if cword.isdigit() else len(words) > 2 or (len(words) == 2 and not cword)
        if len(words) >= 2 and words[1] in SUBCOMMANDS and past_name:
            os.environ["COMP_WORDS"] = " ".join(words[:1] + words[2:])
            if cword.isdigit():
                os.environ["COMP_CWORD"] = str(int(cword) - 1)
            var = complete_var or f"_{prog_name.replace('-', '_').replace('.', '_')}_COMPLETE".upper()
            return _load(SUBCOMMANDS[words[1]])._main_shell_completion(ctx_args, prog_name, var)
        return super()._main_shell_completion(ctx_args, prog_name, complete_var)

    def format_epilog(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        if SUBCOMMANDS:
            rows = [(name, _load(target).get_short_help_str(limit=70)) for name, target in SUBCOMMANDS.items()]
            with formatter.section("Commands (injury-score COMMAND --help for each)"):
                formatter.write_dl(rows)
        super().format_epilog(ctx, formatter)


@click.command(cls=ScoreCommand, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100},
               epilog=EXAMPLES)
@click.argument("logs", nargs=-1, metavar="LOG...", shell_complete=_complete_log)  # each checked by the reader: a bad one is that log's error
@click.option("--schema", "-s", metavar="NAME|PATH", shell_complete=_complete_schema,
              help="Character schema: a bundled name (see --list-schemas) or a YAML file. "
                   "Default: the one the log names, else canonical.")
@click.option("--aggregate", "-a", type=click.Choice(list(AGGREGATES)), default="mean", show_default=True,
              help="The aggregate to report and to test with --fail-above.")
@click.option("--format", "-f", "fmt", type=FormatChoice(), default="table", show_default=True,
              help="table for people; json (an array for several logs), ndjson or csv for programs.")
@click.option("--fail-above", "thresholds", multiple=True, metavar="X|NAME=X", callback=_parse_threshold,
              help="Exit 1 if the chosen aggregate is above X; NAME=X tests a measure (D_H), a region "
                   "(neck), an aggregate (max) or any measure (any). Repeatable. Values within "
                   "1e-9 of X are not above it.")
@click.option("--hic", type=click.Choice(["standard", "fixed"]), default=None,
              help="HIC over every window up to 15 ms (FMVSS 208, default) or over windows of exactly "
                   "15 ms (paper eq. 2). Default: the schema's criteria.hic, else standard.")
@click.option("--crash", is_flag=True, help=CRASH_HELP + " With --criteria, list them.")
@click.option("--guard/--no-guard", default=None,
              help="A peak held up by one or two samples (a rigid contact, a coarse step) always gets a note "
                   "and a warning; --guard also notes on each measure how many samples its peak window holds "
                   "and how much one carries, and sampling below 10 x its channel class; --no-guard: neither.")
@click.option("--risk", is_flag=True,
              help="Add injury probabilities P(AIS n+) from published risk curves and their combination.")
@click.option("--rating", metavar="SCHEME", type=click.Choice(["iihs", "euroncap"]), default=None,
              help="Add a rating: IIHS-style bands (iihs) or a Euro NCAP-style sliding scale (euroncap).")
@click.option("--filter", "filter_", type=click.Choice(["j211", "none"]), default=None,
              help="Filter each measure's inputs with its SAE J211-1 channel frequency class (j211), or "
                   "score raw signals (none). Default: as the schema's criteria say (raw, as the paper).")
@click.option("--require-all", is_flag=True, help="Fail a log if any measure is not available.")
@click.option("--allow-coarse", is_flag=True,
              help="Score logs sampled coarser than half the shortest window, with a warning and a note "
                   "on the affected measures.")
@click.option("--check", is_flag=True, help="Validate the logs against their schema; do not score.")
@click.option("--list-schemas", is_flag=True, help="List the bundled schemas and exit.")
@click.option("--criteria", "show_criteria", is_flag=True,
              help="Print the criteria table (windows, IARVs, sources) and exit; with --schema, its overrides.")
@click.option("--color/--no-color", default=None, help="Colour the table (default: on a terminal; never with NO_COLOR).")
@click.option("--memory-budget", "memory_budget", type=ByteSize(), default=None,
              help="A log that would take more than SIZE in memory is scored in chunks read from its file, "
                   "with the same result (256M, 2G, none; default 256M; docs/streaming.md).")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None, metavar="N",
              help="Score the logs in N worker processes (default: the cores available); the "
                   "output is in input order, as with -j 1.")
@click.option("--dask", "dask", metavar="ADDRESS", default=None,
              help="Score the logs on the Dask cluster whose scheduler is at ADDRESS (tcp://host:8786); "
                   "the workers open the logs by the paths given (shared storage). Needs the dask extra.")
@click.option("--debug", is_flag=True, help="On an internal error (exit 3), print the traceback too.")
@click.version_option(__version__, "--version", "-V", prog_name=PROG)
def main(logs: tuple[str, ...], schema: str | None, aggregate: str, fmt: str, thresholds: list[Threshold],
         hic: str | None, crash: bool, guard: bool | None, risk: bool, rating: str | None, filter_: str | None, require_all: bool, allow_coarse: bool, check: bool,
         list_schemas: bool, show_criteria: bool, color: bool | None, debug: bool, jobs: int | None,
         dask: str | None, memory_budget: float | None) -> None:
    """Score motion logs of physics-based characters for injury.

    Each LOG is an HDF5 or CSV file (optionally gzipped), or - for CSV on standard input.
    Values of 1 and above reach the injury assessment reference value (IARV).
    """
    if list_schemas:
        sys.exit(_list_schemas(fmt))
    if show_criteria:
        sys.exit(_show_criteria(fmt, schema, ("crash",) * crash))
    if not logs:
        raise click.UsageError("give at least one LOG (or --list-schemas, --criteria)")
    if check and thresholds:
        raise click.UsageError("--check validates without scoring, so --fail-above cannot be tested; "
                               "give one or the other")
    options = Options(schema=schema, aggregate=aggregate, hic=hic, filter=filter_, extra=("crash",) * crash,
                      risk=risk, rating=rating, guard=guard,
                      require_all=require_all, allow_coarse=allow_coarse, check=check, debug=debug,
                      jobs=jobs or (_default_jobs() if len(logs) > 1 else 1), memory_budget=memory_budget)
    client = _connect(dask, logs, jobs)
    try:
        status = _run(logs, options, fmt=fmt, thresholds=thresholds, color=_use_color(color), client=client)
    finally:
        client is None or client.close()
    sys.exit(status)


def _connect(address: str | None, logs: Sequence[str], jobs: int | None) -> Any:
    """``--dask``'s client of the scheduler at ``address`` (None without it); exit 2 when there is none."""
    if address is None:
        return None
    if "-" in logs:
        raise click.UsageError("--dask scores on the cluster's workers, which cannot read standard input")
    if jobs is not None:
        raise click.UsageError("-j sets local worker processes; with --dask the cluster's workers score")
    from injurycli.cluster import connect

    try:
        return connect(address)
    except InjuryError as exc:
        say_error(exc)
        sys.exit(EXIT_ERROR)


def _default_jobs() -> int:
    from injurycli.core.cpus import cores
    return cores()


@record(frozen=True)
class Options:
    """How each log of a batch is read and scored."""

    schema: str | None = None
    aggregate: str = "mean"
    hic: str | None = None
    filter: str | None = None
    extra: tuple[str, ...] = ()
    risk: bool = False
    rating: str | None = None
    guard: bool | None = None
    require_all: bool = False
    allow_coarse: bool = False
    check: bool = False
    debug: bool = False
    jobs: int = 1
    memory_budget: float | None = None  # bytes (inf: none); None: the library's default

    def budget(self) -> dict[str, int | None]:
        """``score_file``'s ``memory_budget`` keyword, if one was given."""
        if self.memory_budget is None:
            return {}
        return {"memory_budget": None if self.memory_budget == float("inf") else int(self.memory_budget)}


def _attempt(source: str, options: Options) -> tuple[dict[str, Any], int]:
    """Score or check one log; never raises for the log's sake.

    Returns the record and its status: 0, 2 for bad input (with an ``error`` field,
    already said on stderr), 3 for an internal error. numpy's floating-point
    warnings are errors here: a report is never built from a NaN or an overflow.
    """
    from injurycli.api import check_file, score_file
    from injurycli.files.readers import display_name

    name = display_name(source)
    stdin = sys.stdin.buffer
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the report's own warnings are said below
            warnings.simplefilter("error", RuntimeWarning)
            if options.check:
                result: Any = check_file(source, schema=options.schema, allow_coarse=options.allow_coarse,
                                         stdin=stdin, **options.budget())
            else:
                result = score_file(source, schema=options.schema, aggregate=options.aggregate,
                                    hic=options.hic, filter=options.filter, extra=options.extra,
                                    risk=options.risk, rating=options.rating, guard=options.guard, require_all=options.require_all,
                                    allow_coarse=options.allow_coarse, stdin=stdin, **options.budget())
            return result.to_dict(), EXIT_OK
    except InjuryError as exc:
        say_error(exc)
        return {"file": name, "error": str(exc)}, EXIT_ERROR
    except Exception as exc:  # noqa: BLE001 - any other failure is ours, and said as such
        return {"file": name, "error": bug(exc, options.debug, name)}, EXIT_BUG


def _judge(record: dict[str, Any], thresholds: Sequence[Threshold], name: str) -> tuple[int, bool]:
    """Say a scored record's warnings and test its thresholds: (status, above any)."""
    for warning in record.get("warnings", []):
        say(f"warning: {name}: {warning}")
    over, cannot = exceeded(record, thresholds)
    if cannot:
        for line in cannot:
            say(f"{name}: {line}")
        record["error"] = "; ".join(cannot)
    if over:
        say(f"{name}: " + "; ".join(over))
    return (EXIT_ERROR if cannot else EXIT_ABOVE if over else EXIT_OK), bool(over)


def _run(logs: Sequence[str], options: Options, *, fmt: str, thresholds: list[Threshold], color: bool,
         client: Any = None) -> int:
    """Attempt every log; each gets one record whatever happens to it. The summary line
    (several logs) and the JSON array always come, also after Ctrl-C."""
    from injurycli.cli import render
    from injurycli.files.readers import display_name

    several = len(logs) > 1
    status = failed = above_count = done = 0
    interrupted = False
    extra: list[str] = []
    if options.extra:
        from injurycli.core import catalogue

        extra = [m.id for m in catalogue.of_sets(options.extra)]
    out = render.RENDERERS[fmt](check=options.check, color=color, several=several, extra=extra)
    _echo(out.header(), out)
    attempts = _attempts(logs, options, client)
    try:
        for source, (record, code) in zip(logs, attempts):
            if code == EXIT_OK and not options.check:
                code, over = _judge(record, thresholds, display_name(source))
                above_count += over
            elif code == EXIT_OK:
                for warning in record.get("warnings", []):
                    say(f"warning: {display_name(source)}: {warning}")
            failed += code >= EXIT_ERROR
            status = max(status, code)
            done += 1
            _echo(out.record(record), out)
    except KeyboardInterrupt:
        interrupted = True
        status = EXIT_INTERRUPTED
    finally:
        attempts.close()  # worker processes stopped now, not when the generator is collected
    _echo(out.footer(), out)
    if interrupted:
        say("interrupted")
    if several:
        verb = "checked" if options.check else "scored"
        tail = "" if options.check or not thresholds else f", {above_count} above the threshold"
        tail += f", {len(logs) - done} not attempted (interrupted)" if interrupted else ""
        say(f"{len(logs)} logs: {done - failed} {verb}, {failed} failed{tail}")
    return status


_COLLECTION = {"paused": False, "frozen": False, "exiting": False}
"""What :func:`collection_paused` did to the garbage collector in the run in progress, and
whether the process ends with the run (:func:`injurycli.cli.program`)."""


@contextlib.contextmanager
def collection_paused() -> Iterator[None]:
    """Pause Python's cyclic garbage collector while a scoring run imports its modules (numpy,
    h5py, the scoring core) and scores its first log, until :func:`resume_collection`; as it was
    when the run ends (what that froze stays frozen when the process ends with the run: the
    collection at interpreter exit then passes over the modules' objects, which it would not
    free). Start-up makes many objects and frees few: the collections it triggers find almost
    nothing, and with the one at exit they cost a one-log run about 8% of its instructions."""
    paused = gc.isenabled()
    gc.disable()
    _COLLECTION.update(paused=paused, frozen=False)
    try:
        yield
    finally:
        if _COLLECTION["frozen"] and not _COLLECTION["exiting"]:
            gc.unfreeze()
        if paused:
            gc.enable()
        _COLLECTION.update(paused=False, frozen=False)


def resume_collection() -> None:
    """Collect again (a long batch makes cycles to free), with what is alive now (the modules)
    frozen out of the collections (:func:`gc.freeze`): they would find nothing there."""
    if _COLLECTION["paused"] and not gc.isenabled():
        gc.freeze()
        _COLLECTION["frozen"] = True
        gc.enable()


def _attempts(logs: Sequence[str], options: Options, client: Any = None) -> Iterator[tuple[dict[str, Any], int]]:
    """Each log's record and status, in input order: in this process, with ``options.jobs``
    worker processes when there are several logs and none is standard input, or on the Dask
    cluster of ``client``. The garbage collector resumes after the first log, or before the
    workers start."""
    with _progress(len(logs)) as bar:
        if client is not None or (options.jobs > 1 and len(logs) > 1 and "-" not in logs):
            from injurycli.cli import jobs

            resume_collection()
            outcomes = (jobs.dask_outcomes(_attempt, logs, options, client, bug=EXIT_BUG) if client is not None
                        else jobs.outcomes(_attempt, logs, options, options.jobs, bug=EXIT_BUG))
            for record, code, said in outcomes:
                sys.stderr.write(said)
                bar is None or bar.update(1)
                yield record, code
        else:
            for source in logs:
                outcome = _attempt(source, options)
                resume_collection()
                yield outcome
                bar is None or bar.update(1)


def _progress(total: int) -> Any:
    """A progress bar on stderr for a long batch at a terminal; otherwise a no-op context."""
    if total < 20 or not sys.stderr.isatty():
        return contextlib.nullcontext(None)
    return click.progressbar(length=total, file=sys.stderr, label="scoring", show_pos=True)


def _echo(text: str | None, out: "render.Renderer") -> None:
    if text is not None:
        click.echo(text, color=out.color if out.ansi else None)


def _list_schemas(fmt: str) -> int:
    import shutil

    from injurycli.cli import render
    from injurycli.files.schema import bundled_schemas, load_schema

    items = []
    try:
        for name, path in bundled_schemas().items():
            items.append((name, load_schema(name).description, str(path)))
    except InjuryError as exc:
        say_error(exc)
        return 2
    records = [{"name": n, "description": d, "path": p} for n, d, p in items]
    width = shutil.get_terminal_size().columns if sys.stdout.isatty() else None
    click.echo(render.listing(records, fmt, render.schemas_table(items, width)))
    return 0


def _show_criteria(fmt: str, schema: str | None, extra: tuple[str, ...] = ()) -> int:
    from injurycli.cli import render
    from injurycli.core.criteria import apply_overrides, criteria_table
    from injurycli.core.scoring import extra_measures

    table = criteria_table(extra_measures(extra))
    if schema is not None:
        from injurycli.files.schema import load_schema
        try:
            table = apply_overrides(load_schema(schema).criteria, table)
        except InjuryError as exc:
            say_error(exc)
            return 2
    click.echo(render.listing(render.criteria_records(table), fmt, render.criteria_table(table)
                              + "\n* window estimated by the paper's authors"))
    return 0
