"""``injury-score compare BASE NEW``: how the scores moved from one run to another.

Exit status: 0 compared and no ``--fail-worse`` limit exceeded; 1 a limit
exceeded; 2 a usage error, a run that could not be read or scored, or records
of the two runs that have no partner, or output that could not be written; 3 an internal
error; 130 interrupted; 141 output pipe closed (as every command: injurycli.cli.exits).
"""

from __future__ import annotations

import json
import sys
from typing import Sequence

import click

from injurycli.core.errors import InjuryError
from injurycli.cli.exits import say, say_error
from injurycli.cli.options import scoring_options

EXAMPLES = """\b
Examples:
  injury-score compare head_first.h5 back_first.h5
  injury-score -f json runs/*.h5 > baseline.json          # once, on main
  injury-score compare baseline.json new.json --fail-worse any=20%
  injury-score compare base.h5 new.h5 --fail-worse D_NC=20% --fail-worse neck=0.1

\b
Exit status: 0 no limit exceeded; 1 a --fail-worse limit exceeded; 2 usage error,
or a run that could not be read, scored or paired; 3 internal error (a bug);
130 interrupted; 141 output pipe closed.
"""


def _parse_limits(ctx: click.Context, param: click.Parameter, values: Sequence[str]) -> list:
    from injurycli.views.compare import parse_limit

    try:
        return [parse_limit(text) for text in values]
    except ValueError as exc:
        raise click.BadParameter(str(exc), ctx=ctx, param=param) from None


@click.command("compare", epilog=EXAMPLES,
               context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.argument("base", type=click.Path(dir_okay=False))
@click.argument("new", type=click.Path(dir_okay=False))
@click.option("--fail-worse", "limits", multiple=True, metavar="X|X%|NAME=X|NAME=X%", callback=_parse_limits,
              help="Exit 1 if the chosen aggregate got worse (larger) by more than X, or by more than X "
                   "percent of its base value; NAME=... tests a measure (D_NC), a region (neck), an "
                   "aggregate (max) or every measure (any). Repeatable.")
@click.option("--format", "-f", "fmt", type=click.Choice(["table", "json"]), default="table", show_default=True)
@scoring_options
def compare(base: str, new: str, limits: list, fmt: str, scoring: dict) -> None:
    """Compare two runs: each a log, or results saved by -f json or -f ndjson.

    Prints the change of every measure, region and aggregate from BASE to NEW,
    absolute and relative. Runs of several logs are matched by file name.
    """
    from injurycli.views.compare import comparison_record, comparison_table, differences, exceeded, pair
    from injurycli.views.results import load_records

    try:
        runs = [load_records(source, **scoring) for source in (base, new)]
    except InjuryError as exc:
        say_error(exc)
        sys.exit(2)
    pairs, unmatched = pair(*runs)
    status = 2 if unmatched else 0
    for line in unmatched:
        say(f"{line}")
    out = []
    for b, n in pairs:
        failed = [r for r in (b, n) if "error" in r]
        if failed:
            for r in failed:
                say(f"{r['file']}: not scored: {r['error']}")
            status = 2
            continue
        diff = differences(b, n)
        worse = exceeded(diff, limits, n["aggregate"]["method"])
        for phrase in worse:
            say(f"{n['file']}: {phrase}")
        if worse:
            status = max(status, 1)
        out.append(comparison_record(b, n, diff, worse) if fmt == "json" else comparison_table(b, n, diff))
    if fmt == "json":
        click.echo(json.dumps(out[0] if len(out) == 1 else out, indent=2))
    else:
        click.echo("\n\n".join(out))
    sys.exit(status)
