"""``injury-score report LOG... -o report.html``: a page to look at a fall (or a batch of them).

Exit status: 0 every source scored and the report written; 2 a usage error, a
source that could not be read or scored (the report is written all the same,
that log marked not scored), or a report that could not be written; 3 an internal
error; 130 interrupted; 141 ``-o /dev/stdout`` into a closed pipe (as every command:
injurycli.cli.exits).
"""

from __future__ import annotations

import errno
import sys
from pathlib import Path

import click

from injurycli.core.errors import InjuryError
from injurycli.cli.exits import say, say_error
from injurycli.cli.options import scoring_options

EXAMPLES = """\b
Examples:
  injury-score report samples/head_first.h5 -o head_first.html
  injury-score report runs/ -o runs.html                 every log in a directory
  injury-score report docs/study/trials.csv -o study.html the fall study's 30 falls
  injury-score report scores.json -o scores.html         results saved with -f json
  injury-score report new.h5 --base old.h5 -o r.html      two runs overlaid
  injury-score report samples/head_first.h5 --crash -o r.html with the crash-test criteria
  injury-score report samples/head_first.h5 -o r.html --png figures/
"""


@click.command("report", epilog=EXAMPLES,
               context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.argument("sources", nargs=-1, required=True, metavar="LOG...",
                type=click.Path(dir_okay=True))
@click.option("--output", "-o", type=click.Path(dir_okay=False, writable=True), required=True,
              help="The HTML file to write (self-contained: it fetches nothing when viewed).")
@click.option("--png", "png_dir", type=click.Path(file_okay=False), default=None,
              help="Also write the figures (body map, timelines) as PNG files into this directory "
                   "(needs the plot extra).")
@click.option("--base", type=click.Path(dir_okay=False), default=None,
              help="A second run of the one LOG: its signals drawn under the log's, its scores beside them.")
@scoring_options
def report(sources: tuple[str, ...], output: str, png_dir: str | None, base: str | None, scoring: dict) -> None:
    """Write an HTML report of one log (timelines, body map) or of several (a sortable summary).

    Each LOG is a log file, a directory of them, results saved with -f json or
    -f ndjson, or a CSV of scores (-f csv, or the fall study's trials.csv).
    """
    from injurycli.views.html import report_page
    from injurycli.views.report import load_entries

    entries = load_entries(sources, **scoring)
    if not entries:
        raise click.UsageError("no logs found in the given directories")
    if base is not None:
        if len(entries) != 1:
            raise click.UsageError("--base needs exactly one LOG")
        entries[0].base = load_entries([base], **scoring)[0]
    status = 0
    for e in [*entries, *([entries[0].base] if entries[0].base else [])]:
        if not e.ok:
            say(e.record['error'])
            status = 2
        for warning in e.record.get("warnings", []):
            say(f"warning: {e.name}: {warning}")
    try:
        Path(output).write_text(report_page(entries), encoding="utf-8")
        if png_dir is not None:
            from injurycli.views.png import write_figures
            for path in write_figures(entries, Path(png_dir)):
                say(f"wrote {path}")
    except InjuryError as exc:
        say_error(exc)
        sys.exit(2)
    except OSError as exc:
        if exc.errno == errno.EPIPE:
            raise  # -o /dev/stdout into a closed pipe: 141, quietly
        say(f"{exc.filename or output}: cannot write: {exc.strerror or exc}")
        sys.exit(2)
    sys.exit(status)
