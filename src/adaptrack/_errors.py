"""The one exception hierarchy of adaptrack.

Every error raised on purpose derives from :class:`AdaptrackError` and also from
the builtin it refines, so ``except ValueError`` keeps working for callers that
do not know adaptrack.
"""

from __future__ import annotations

__all__ = [
    "MAX_ECHO",
    "AdaptrackError",
    "AnalysisError",
    "ExpressionError",
    "ModelError",
    "ModelFileError",
    "ProblemsError",
    "one_line",
]

#: Longest problem line (in characters) an error message shows; longer ones end in "...".
MAX_ECHO = 300


def one_line(text: object, limit: int = MAX_ECHO) -> str:
    """``text`` made safe to print on one terminal line.

    Line breaks become spaces, every other control character (ESC, NUL, DEL, ...) is shown
    escaped (``\\x1b``) so that a file name or value cannot drive the terminal, and text
    longer than ``limit`` characters is cut and ends in ``...``.

    Parameters
    ----------
    text : object
        What to show; ``str(text)`` is used.
    limit : int
        Maximum length of the result.

    Examples
    --------
    >>> one_line("bad\\x1b[31m name\\nhere")
    'bad\\\\x1b[31m name here'
    >>> one_line("x" * 20, limit=10)
    'xxxxxxx...'
    """
    out = []
    for ch in str(text):
        if ch in "\n\r":
            out.append(" ")
        elif ch.isprintable() or ch == " ":
            out.append(ch)
        else:
            out.append(ch.encode("unicode_escape").decode("ascii"))
    clean = "".join(out)
    return clean if len(clean) <= limit else clean[: max(limit - 3, 0)] + "..."


class AdaptrackError(Exception):
    """Base class of all errors raised by adaptrack."""


class ProblemsError(AdaptrackError, ValueError):
    """An input with one or more problems, all collected and reported at once.

    ``problems`` holds every problem, one line each; the message joins them on
    one line after the ``where`` prefix (a model, a file, a method):
    ``"ex.toml: 2 problems: dynamics.x1: ...; outputs.y: ..."``.
    """

    def __init__(self, problems: list[str] | str, *, where: str | None = None):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = [one_line(p) for p in problems]
        prefix = f"{one_line(where)}: " if where else ""
        if len(self.problems) == 1:
            msg = prefix + self.problems[0]
        else:
            msg = prefix + f"{len(self.problems)} problems: " + "; ".join(self.problems)
        super().__init__(msg)


class ModelError(ProblemsError):
    """A plant model is malformed (not affine in u or p, wrong dimensions, ...)."""

    def __init__(self, problems: list[str] | str, *, model: str | None = None):
        self.model = model
        super().__init__(problems, where=model)


class ExpressionError(AdaptrackError, ValueError):
    """An expression in a model file could not be parsed safely.

    The message names the field (for example ``dynamics.x2``) and the problem.
    """

    def __init__(self, message: str, *, field: str | None = None):
        self.field = field
        self.reason = one_line(message)
        super().__init__(f"{one_line(field)}: {self.reason}" if field else self.reason)


class ModelFileError(ModelError):
    """A model file (TOML) is unreadable or invalid; the message names the file."""


class AnalysisError(AdaptrackError, ValueError):
    """An analysis was asked for something the plant does not allow."""
