"""How every ``injury-score`` command ends: its exit status, and the one line that says why.

The scoring command and every subcommand run through :func:`run`, so each of them
gives the statuses of docs/model.md §8 and the README's "Exit status and CI": a usage
error 2; Ctrl-C one line and 130; a closed output pipe 141, quietly; any other error
writing standard output one line and 2; an unexpected exception (a bug) one line saying
so, with the traceback only under ``--debug``, and 3. What a command returns or passes
to ``sys.exit`` is its own status (0, 1 or 2).
"""

from __future__ import annotations

import errno
import os
import sys
import traceback
from typing import Any, Callable, Sequence

import click

from injurycli.core.errors import InjuryError, SchemaError

PROG = "injury-score"

EXIT_OK, EXIT_ABOVE, EXIT_ERROR, EXIT_BUG, EXIT_INTERRUPTED, EXIT_PIPE = 0, 1, 2, 3, 130, 141

BUG = "internal error, this is a bug in injurycli (please report it{how})"


def say(line: str) -> None:
    """One diagnostic line on stderr, ``injury-score: ...``, control characters escaped."""
    from injurycli.cli import render  # here: ``--version`` needs no renderer (nor its catalogue)

    click.echo(f"{PROG}: {render.escape(line)}", err=True)


def say_error(exc: InjuryError) -> None:
    """Bad input: one line per problem (a schema's several problems each on its own line)."""
    for line in (exc.problems if isinstance(exc, SchemaError) and len(exc.problems) > 1 else [str(exc)]):
        say(line)


def bug(exc: BaseException, debug: bool | None, name: str | None = None) -> str:
    """Say that ``exc`` is an internal error (with the traceback when ``debug``) and return the message.

    Parameters
    ----------
    debug : bool or None
        True prints the traceback too; False says that ``--debug`` would; None for a command
        without ``--debug``.
    name : str, optional
        The log it happened on, which starts the line.
    """
    message = BUG.format(how="; --debug shows the traceback" if debug is False else "")
    detail = f"{type(exc).__name__}: {exc}".splitlines()[0] if str(exc) else type(exc).__name__
    say(f"{name + ': ' if name else ''}{message}: {detail}")
    if debug:
        click.echo(traceback.format_exc().rstrip(), err=True)
    return f"{message}: {detail}"


def run(command: click.Command, args: Sequence[str], prog_name: str, *, debug: bool | None = None,
        **extra: Any) -> int:
    """Run a click command on ``args`` and map every way out of it to an exit status.

    Like ``command.main`` in click's standalone mode (shell completion, ``--help``,
    usage errors), except that Ctrl-C, a closed pipe, errors writing the output and
    internal errors get the statuses of this module, not click's 1.

    Parameters
    ----------
    debug : bool or None
        Whether the command was given ``--debug`` (None: it has no such option).
    **extra
        Passed to ``command.make_context``, as click's ``main`` does.
    """
    command._main_shell_completion(extra, prog_name)  # exits when the shell asks for completions

    def invoke() -> Any:
        with command.make_context(prog_name, list(args), **extra) as ctx:
            return command.invoke(ctx)

    return guarded(invoke, debug=debug)


def guarded(body: Callable[[], Any], *, debug: bool | None = None) -> int:
    """Call ``body`` and turn how it ends into an exit status (see :func:`run`)."""
    try:
        result = body()
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else EXIT_ERROR)
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except (KeyboardInterrupt, click.exceptions.Abort):
        say("interrupted")
        return EXIT_INTERRUPTED
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except OSError as exc:
        if exc.filename is None:  # a write to a stream, not a file the command opened
            return output_failed(exc)
        bug(exc, debug)
        return EXIT_BUG
    except Exception as exc:  # noqa: BLE001 - anything else is ours, and said as such
        bug(exc, debug)
        return EXIT_BUG
    return result if isinstance(result, int) else EXIT_OK


def output_failed(exc: OSError) -> int:
    """The exit status for an error writing stdout: 141 quietly for a closed pipe
    (``injury-score ... | head``), else one line and 2."""
    if exc.errno != errno.EPIPE and not isinstance(exc, BrokenPipeError):
        try:
            say(f"cannot write the output: {exc.strerror or exc}")
        except OSError:
            pass
        _silence_stdout()
        return EXIT_ERROR
    _silence_stdout()
    return EXIT_PIPE


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # not a real file (a test runner's capture)
        pass
