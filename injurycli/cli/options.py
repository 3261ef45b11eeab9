"""What the subcommands that score logs share with the main command: its scoring options, and
its promise that an internal error exits 3 (so that 1, "worse", is never a bug)."""

from __future__ import annotations

import functools
import sys
from typing import Any, Callable

import click

from injurycli.core.aggregate import AGGREGATES


def scoring_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Add ``--schema``, ``--aggregate``, ``--hic``, ``--filter`` and ``--allow-coarse``, passed to
    the command as one ``scoring`` dict of :func:`injurycli.api.score_file` keywords."""
    options = [
        click.option("--schema", "-s", metavar="NAME|PATH",
                     help="Schema for the logs: a bundled name or a YAML file (default: the one a log names)."),
        click.option("--aggregate", "-a", type=click.Choice(list(AGGREGATES)), default="mean",
                     show_default=True, help="The aggregate that stands for each log."),
        click.option("--hic", type=click.Choice(["standard", "fixed"]), default=None,
                     help="HIC form, as for scoring."),
        click.option("--filter", "filter_", type=click.Choice(["j211", "none"]), default=None,
                     help="CFC filtering of the inputs, as for scoring."),
        click.option("--allow-coarse", is_flag=True, help="Score coarsely sampled logs, as for scoring."),
    ]

    def command(schema: str | None, aggregate: str, hic: str | None, filter_: str | None,
                allow_coarse: bool, **kwargs: Any) -> Any:
        scoring = dict(schema=schema, aggregate=aggregate, hic=hic, filter=filter_, allow_coarse=allow_coarse)
        return fn(scoring=scoring, **kwargs)

    command.__name__, command.__doc__ = fn.__name__, fn.__doc__
    for option in reversed(options):
        command = option(command)
    return command


def internal_errors_exit_3(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Turn an unexpected exception in a subcommand into one line on stderr and exit status 3."""
    from injurycli.cli.commands import BUG, EXIT_BUG, say

    @functools.wraps(fn)
    def command(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (click.exceptions.Exit, click.ClickException, click.exceptions.Abort):
            raise
        except Exception as exc:  # noqa: BLE001 - anything else is ours, and said as such
            detail = f"{type(exc).__name__}: {exc}".splitlines()[0]
            say(f"{BUG.format(how='')}: {detail}")
            sys.exit(EXIT_BUG)

    return command
