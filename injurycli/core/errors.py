"""The exceptions of injurycli.

Every error caused by bad input derives from :class:`InjuryError`, which carries
the file, the channel or key path, and what was expected and found, so that a
caller (the CLI above all) can print it as one line.
"""

from __future__ import annotations


class InjuryError(Exception):
    """Root of all injurycli errors caused by input (files, arrays, options).

    Parameters
    ----------
    message : str
        What is wrong, as a plain sentence fragment ("must be > 0").
    file : str, optional
        The file the problem is in.
    key : str, optional
        The channel (``bodies/head/acceleration``) or key path
        (``segments.upper_leg_l.mass``) the problem is at.

    Examples
    --------
    >>> str(InjuryError("must be > 0", file="cmu.yaml", key="segments.upper_leg_l.mass"))
    'cmu.yaml: segments.upper_leg_l.mass: must be > 0'
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None):
        super().__init__(message)
        self.message = message
        self.file = file
        self.key = key

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.key) if p]
        parts.append(self.message)
        return ": ".join(parts)

    def with_file(self, file: str) -> "InjuryError":
        """Set the file if none is set yet, and return self (for re-raising)."""
        if self.file is None:
            self.file = file
        return self


class InjuryWarning(UserWarning):
    """Something a caller should know about a log or schema that still scored (the same text
    is in the report's ``warnings``), e.g. a schema that reads few of a log's channels."""


class InputArrayError(InjuryError):
    """Arrays given to the scoring functions have the wrong shape, dtype or values."""


class SchemaError(InjuryError):
    """A character schema is invalid.

    ``problems`` holds every problem found, each a full one-line message;
    ``str()`` joins them with newlines.
    """

    def __init__(self, problems: list[str] | str, *, file: str | None = None, key: str | None = None):
        if isinstance(problems, str):
            problems = [problems]
        super().__init__(problems[0] if problems else "invalid schema", file=file, key=key)
        self.problems = list(problems)

    def __str__(self) -> str:
        if len(self.problems) <= 1:
            return super().__str__()
        return "\n".join(self.problems)


class LogError(InjuryError):
    """A log file cannot be read or does not match its schema."""


class CriteriaError(InjuryError):
    """The criteria table or an override of it is invalid."""


class MissingDependencyError(InjuryError):
    """An optional dependency (an engine, plotting) is not installed."""

    def __init__(self, package: str, extra: str, purpose: str):
        super().__init__(
            f"{purpose} needs the '{package}' package; install it with "
            f"pip install 'injurycli[{extra}]'"
        )
        self.package = package
        self.extra = extra
