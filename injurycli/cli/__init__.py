"""The command line: options, thresholds and rendering on top of :mod:`injurycli.api`."""

from injurycli.cli.commands import main

__all__ = ["main"]
