"""The ``injury-score`` command: parse options, call the library once per log, render.

Results go to stdout, diagnostics (errors, warnings, the batch summary) to
stderr. Exit status (SPEC §8): 0 all logs scored and none above
``--fail-above``; 1 some log above a threshold; 2 a usage error or a log or
schema that could not be scored. Every log is attempted; the worst status wins.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from typing import Any, Sequence

import click

from injurycli import __version__
from injurycli.core.aggregate import AGGREGATES
from injurycli.core.criteria import MEASURE_IDS, REGIONS, apply_overrides, default_criteria
from injurycli.core.errors import InjuryError
from injurycli.files.readers import display_name
from injurycli.cli import render

PROG = "injury-score"
FORMATS = ("table", "json", "ndjson", "csv")

EXAMPLES = """\b
Examples:
  injury-score fall.h5                     table of measures, regions, aggregate
  injury-score --schema cmu.yaml run.csv   read an engine's export through a schema
  injury-score -f json runs/*.h5 > scores.json
  injury-score -f csv runs/*.h5.gz         one row per log
  cat fall.csv | injury-score -            read CSV from standard input
  injury-score --fail-above 1 fall.h5      exit 1 if the mean is above 1 (for CI)
  injury-score --fail-above D_H=0.8 --fail-above neck=1 fall.h5
  injury-score --check --schema cmu.yaml run.csv
  injury-score --list-schemas
  injury-score --criteria

\b
Exit status: 0 scored and none above --fail-above; 1 above a threshold;
2 usage error, or a log or schema that could not be scored.
"""


@dataclass(frozen=True)
class Threshold:
    """One ``--fail-above``: a target (the chosen aggregate, an aggregate, a region,
    a measure id or ``any`` measure) and the value it must not exceed."""

    target: str | None
    limit: float

    def label(self, method: str) -> str:
        return f"{self.target or method} above {self.limit:g}"


def _parse_threshold(ctx: click.Context, param: click.Parameter, values: Sequence[str]) -> list[Threshold]:
    out = []
    known = [*MEASURE_IDS, *REGIONS, *AGGREGATES, "any"]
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
        if target is not None and target not in known:
            from injurycli.files.schema import did_you_mean
            raise click.BadParameter(
                f"{text!r}: unknown {target!r}{did_you_mean(target, known)}; use a measure id, a region, "
                f"an aggregate or 'any'", ctx=ctx, param=param)
        out.append(Threshold(target, limit))
    return out


def above(value: float, limit: float) -> bool:
    """Strictly above, ignoring rounding noise: within 1e-9 (relative) counts as equal."""
    return value > limit + 1e-9 * max(1.0, abs(limit))


def exceeded(record: dict[str, Any], thresholds: Sequence[Threshold]) -> list[str]:
    """The thresholds a scored record exceeds (strictly above), as phrases."""
    found = []
    method = record["aggregate"]["method"]
    for th in thresholds:
        if th.target is None:
            values = [record["aggregate"]["value"]]
        elif th.target in AGGREGATES:
            values = [record["aggregates"][th.target]]
        elif th.target in REGIONS:
            values = [record["regions"].get(th.target)]
        elif th.target == "any":
            values = [m["value"] for m in record["measures"].values()]
        else:
            values = [record["measures"][th.target]["value"]]
        worst = max((v for v in values if v is not None), default=None)
        if worst is not None and above(worst, th.limit):
            found.append(f"{th.label(method)} ({worst:.6g})")
    return found


def _use_color(flag: bool | None) -> bool:
    if os.environ.get("NO_COLOR"):
        return False
    if flag is not None:
        return flag
    return sys.stdout.isatty()


def _say_error(exc: InjuryError) -> None:
    for line in str(exc).splitlines():
        click.echo(f"{PROG}: {line}", err=True)


SUBCOMMANDS: dict[str, str] = {
    "compare": "injurycli.cli.compare:compare",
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
        args = list(sys.argv[1:] if args is None else args)
        if args and args[0] in SUBCOMMANDS:
            return _load(SUBCOMMANDS[args[0]]).main(args[1:], prog_name=f"{prog_name or PROG} {args[0]}",
                                                    **extra)
        return super().main(args, prog_name=prog_name, **extra)

    def format_epilog(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        if SUBCOMMANDS:
            rows = [(name, _load(target).get_short_help_str(limit=70)) for name, target in SUBCOMMANDS.items()]
            with formatter.section("Commands (injury-score COMMAND --help for each)"):
                formatter.write_dl(rows)
        super().format_epilog(ctx, formatter)


@click.command(cls=ScoreCommand, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100},
               epilog=EXAMPLES)
@click.argument("logs", nargs=-1, metavar="LOG...", type=click.Path(allow_dash=True, dir_okay=True))
@click.option("--schema", "-s", metavar="NAME|PATH",
              help="Character schema: a bundled name (see --list-schemas) or a YAML file. "
                   "Default: the one the log names, else canonical.")
@click.option("--aggregate", "-a", type=click.Choice(list(AGGREGATES)), default="mean", show_default=True,
              help="The aggregate to report and to test with --fail-above.")
@click.option("--format", "-f", "fmt", type=click.Choice(FORMATS), default="table", show_default=True,
              help="table for people; json (an array for several logs), ndjson or csv for programs.")
@click.option("--fail-above", "thresholds", multiple=True, metavar="X|NAME=X", callback=_parse_threshold,
              help="Exit 1 if the chosen aggregate is above X; NAME=X tests a measure (D_H), a region "
                   "(neck), an aggregate (max) or any measure (any). Repeatable. Values within "
                   "1e-9 of X are not above it.")
@click.option("--hic", type=click.Choice(["standard", "fixed"]), default=None,
              help="HIC over every window up to 15 ms (FMVSS 208, default) or over windows of exactly "
                   "15 ms (paper eq. 2). Default: the schema's criteria.hic, else standard.")
@click.option("--require-all", is_flag=True, help="Fail a log if any measure is not available.")
@click.option("--allow-coarse", is_flag=True,
              help="Score logs sampled coarser than half the shortest window, with a warning and a note "
                   "on the affected measures.")
@click.option("--check", is_flag=True, help="Validate the logs against their schema; do not score.")
@click.option("--list-schemas", is_flag=True, help="List the bundled schemas and exit.")
@click.option("--criteria", "show_criteria", is_flag=True,
              help="Print the criteria table (windows, IARVs, sources) and exit; with --schema, its overrides.")
@click.option("--color/--no-color", default=None, help="Colour the table (default: on a terminal; never with NO_COLOR).")
@click.version_option(__version__, "--version", "-V", prog_name=PROG)
def main(logs: tuple[str, ...], schema: str | None, aggregate: str, fmt: str, thresholds: list[Threshold],
         hic: str | None, require_all: bool, allow_coarse: bool, check: bool, list_schemas: bool,
         show_criteria: bool, color: bool | None) -> None:
    """Score motion logs of physics-based characters for injury.

    Each LOG is an HDF5 or CSV file (optionally gzipped), or - for CSV on standard input.
    Values of 1 and above reach the injury assessment reference value (IARV).
    """
    if list_schemas:
        sys.exit(_list_schemas(fmt))
    if show_criteria:
        sys.exit(_show_criteria(fmt, schema))
    if not logs:
        raise click.UsageError("give at least one LOG (or --list-schemas, --criteria)")
    sys.exit(_run(logs, schema=schema, aggregate=aggregate, fmt=fmt, thresholds=thresholds, hic=hic,
                  require_all=require_all, allow_coarse=allow_coarse, check=check, color=_use_color(color)))


def _run(logs: Sequence[str], *, schema: str | None, aggregate: str, fmt: str, thresholds: list[Threshold],
         hic: str | None, require_all: bool, allow_coarse: bool, check: bool, color: bool) -> int:
    from injurycli.api import check_file, score_file

    stdin = sys.stdin.buffer
    several = len(logs) > 1
    status = failed = above = 0
    collected: list[dict[str, Any]] = []
    if fmt == "csv":
        click.echo(render.to_csv_lines([render.csv_header(check)]))
    for k, source in enumerate(logs):
        name = display_name(source)
        try:
            if check:
                record = check_file(source, schema=schema, allow_coarse=allow_coarse, stdin=stdin).to_dict()
            else:
                record = score_file(source, schema=schema, aggregate=aggregate, hic=hic,
                                    require_all=require_all, allow_coarse=allow_coarse, stdin=stdin).to_dict()
        except InjuryError as exc:
            _say_error(exc)
            record = {"file": name, "error": str(exc)}
            status, failed = 2, failed + 1
        else:
            for warning in record.get("warnings", []):
                click.echo(f"{PROG}: warning: {name}: {warning}", err=True)
            if not check:
                over = exceeded(record, thresholds)
                if over:
                    above += 1
                    status = max(status, 1)
                    click.echo(f"{PROG}: {name}: " + "; ".join(over), err=True)
        _emit(record, fmt=fmt, check=check, color=color, first=k == 0, collected=collected)
    if fmt == "json":
        click.echo(render.to_json(collected, several=several))
    if several:
        done = len(logs) - failed
        verb = "checked" if check else "scored"
        tail = "" if check or not thresholds else f", {above} above the threshold"
        click.echo(f"{PROG}: {len(logs)} logs: {done} {verb}, {failed} failed{tail}", err=True)
    return status


def _emit(record: dict[str, Any], *, fmt: str, check: bool, color: bool, first: bool,
          collected: list[dict[str, Any]]) -> None:
    if fmt == "json":
        collected.append(record)
    elif fmt == "ndjson":
        click.echo(render.to_ndjson_line(record))
    elif fmt == "csv":
        click.echo(render.to_csv_lines([render.csv_row(record, check)]))
    elif "error" in record:
        return  # for people the error is on stderr already
    elif check:
        click.echo(render.check_table(record))
    else:
        if not first:
            click.echo("")
        click.echo(render.table(record, color=color), color=color)


def _list_schemas(fmt: str) -> int:
    from injurycli.files.schema import bundled_schemas, load_schema

    items = []
    try:
        for name in bundled_schemas():
            items.append((name, load_schema(name).description))
    except InjuryError as exc:
        _say_error(exc)
        return 2
    records = [{"name": n, "description": d} for n, d in items]
    click.echo(render.listing(records, fmt, render.schemas_table(items)))
    return 0


def _show_criteria(fmt: str, schema: str | None) -> int:
    table = default_criteria()
    if schema is not None:
        from injurycli.files.schema import load_schema
        try:
            table = apply_overrides(load_schema(schema).criteria)
        except InjuryError as exc:
            _say_error(exc)
            return 2
    click.echo(render.listing(render.criteria_records(table), fmt, render.criteria_table(table)
                              + "\n* window estimated by the paper's authors"))
    return 0
