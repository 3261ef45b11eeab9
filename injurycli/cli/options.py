"""What the subcommands that score logs share with the main command: its scoring options. (Its
exit statuses, among them 3 for an internal error so that 1, "worse", is never a bug, are
:mod:`injurycli.cli.exits`', which runs every command.)"""

from __future__ import annotations

from typing import Any, Callable

import click

from injurycli.core.aggregate import AGGREGATES


CRASH_HELP = ("Also report the crash-test criteria (HIC15, HIC36, 3 ms clips, neck duration curves, "
              "Nij, BrIC, tibia index); they stay out of the regions and aggregates.")
"""What ``--crash`` does, for every command that has it."""


def scoring_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Add ``--schema``, ``--aggregate``, ``--hic``, ``--filter``, ``--crash`` and ``--allow-coarse``,
    passed to the command as one ``scoring`` dict of :func:`injurycli.api.score_file` keywords."""
    options = [
        click.option("--schema", "-s", metavar="NAME|PATH",
                     help="Schema for the logs: a bundled name or a YAML file (default: the one a log names)."),
        click.option("--aggregate", "-a", type=click.Choice(list(AGGREGATES)), default="mean",
                     show_default=True, help="The aggregate that stands for each log."),
        click.option("--hic", type=click.Choice(["standard", "fixed"]), default=None,
                     help="HIC form, as for scoring."),
        click.option("--filter", "filter_", type=click.Choice(["j211", "none"]), default=None,
                     help="CFC filtering of the inputs, as for scoring."),
        click.option("--crash", is_flag=True, help=CRASH_HELP),
        click.option("--allow-coarse", is_flag=True, help="Score coarsely sampled logs, as for scoring."),
    ]

    def command(schema: str | None, aggregate: str, hic: str | None, filter_: str | None,
                crash: bool, allow_coarse: bool, **kwargs: Any) -> Any:
        scoring = dict(schema=schema, aggregate=aggregate, hic=hic, filter=filter_, extra=("crash",) * crash,
                       allow_coarse=allow_coarse)
        return fn(scoring=scoring, **kwargs)

    command.__name__, command.__doc__ = fn.__name__, fn.__doc__
    for option in reversed(options):
        command = option(command)
    return command


class ByteSize(click.ParamType):
    """A number of bytes: ``268435456``, ``256M``, ``1.5G``, ``512MiB`` (K, M, G, T: powers of
    1024); ``none`` for no limit (converted to infinity)."""

    name = "SIZE"
    UNITS = {"": 1, "K": 2 ** 10, "M": 2 ** 20, "G": 2 ** 30, "T": 2 ** 40}

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> float:
        if isinstance(value, (int, float)):
            return value
        text = str(value).strip().upper().replace("IB", "").removesuffix("B")
        if text in ("NONE", "INF"):
            return float("inf")
        number, unit = (text[:-1], text[-1]) if text[-1:] in self.UNITS else (text, "")
        try:
            size = float(number) * self.UNITS[unit]
        except ValueError:
            size = -1.0
        if not 0 <= size < float("inf"):
            self.fail(f"{value!r} is not a size (a number of bytes, or with K, M, G: 256M, 2G; or none)",
                      param, ctx)
        return int(size)
