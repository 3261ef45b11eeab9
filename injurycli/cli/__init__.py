"""The command line: options, thresholds and rendering on top of :mod:`injurycli.api`."""

from injurycli.cli.commands import main


def program() -> None:
    """The ``injury-score`` program (its console script, and ``python -m injurycli``): :data:`main`
    in a process that ends with it, so that the run leaves the garbage collector as it set it
    (:func:`injurycli.cli.commands.collection_paused`)."""
    from injurycli.cli import commands

    commands._COLLECTION["exiting"] = True
    main()


__all__ = ["main", "program"]
