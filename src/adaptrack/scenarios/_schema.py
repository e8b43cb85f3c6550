"""Small typed readers for scenario tables: every problem is one line naming the field.

A :class:`Fields` wraps one TOML table and the dotted path that leads to it
(``design[1]``, ``claim[0].check``). Each reader returns the converted value
or None and, on a problem, appends a line to the shared list; nothing is
raised here, so a scenario file reports all its problems at once.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from typing import Any

from .._errors import ProblemsError
from .._sources import finite_float

__all__ = ["MISSING", "Fields", "ScenarioError"]


class ScenarioError(ProblemsError):
    """A scenario file or name is invalid; the message names the file and each field
    (``"ex.toml: simulation.t_fnal: unknown key ..."``)."""

    def __init__(self, problems: list[str] | str, *, source: str | None = None):
        self.source = source
        super().__init__(problems, where=source)


class _Missing:
    def __repr__(self) -> str:
        return "MISSING"


MISSING: Any = _Missing()


def _hint(key: str, allowed: Iterable[str]) -> str:
    allowed = list(allowed)
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    if not close:
        close = [a for a in allowed if a.lower() == key.lower()]
    return f"did you mean {close[0]!r}?; " if close else ""


class Fields:
    """Typed access to one table of a scenario file.

    Parameters
    ----------
    data
        The table as tomllib returns it.
    path
        Dotted location of the table in the file (``""`` for the top level).
    problems
        Shared list that collects one line per problem.
    """

    def __init__(self, data: Any, path: str, problems: list[str]):
        self.path = path
        self.problems = problems
        if not isinstance(data, Mapping):
            self.fail(f"must be a table; got {type(data).__name__}", key=None)
            data = {}
        self.data: Mapping[str, Any] = data

    def where(self, key: str | None) -> str:
        if key is None:
            return self.path or "<top level>"
        return f"{self.path}.{key}" if self.path else key

    def fail(self, message: str, *, key: str | None) -> None:
        self.problems.append(f"{self.where(key)}: {message}")

    def allow(self, allowed: Iterable[str]) -> None:
        """One problem per key of the table that is not in ``allowed``."""
        allowed = sorted(allowed)
        for key in self.data:
            if key not in allowed:
                self.fail(
                    f"unknown key ({_hint(key, allowed)}allowed: {', '.join(allowed)})", key=key
                )

    def raw(self, key: str, default: Any = MISSING, *, required: bool = False) -> Any:
        if key in self.data:
            return self.data[key]
        if required:
            self.fail("required key is missing", key=key)
        return default

    def string(self, key: str, default: Any = MISSING, *, required: bool = False) -> Any:
        v = self.raw(key, default, required=required)
        if v is MISSING or v is None or v is default:
            return v
        if not isinstance(v, str):
            self.fail(f"must be a string; got {v!r}", key=key)
            return default
        return v

    def number(
        self,
        key: str,
        default: Any = MISSING,
        *,
        required: bool = False,
        positive: bool = False,
        nonnegative: bool = False,
        integer: bool = False,
    ) -> Any:
        v = self.raw(key, default, required=required)
        if v is MISSING or v is default:
            return v
        return self.check_number(
            v, key, positive=positive, nonnegative=nonnegative, integer=integer, default=default
        )

    def check_number(
        self,
        v: Any,
        key: str,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        integer: bool = False,
        default: Any = None,
    ) -> Any:
        if isinstance(v, bool) or not isinstance(v, int | float) or not finite_float(v):
            self.fail(f"must be a finite number; got {v!r}", key=key)
            return default
        if integer and int(v) != v:
            self.fail(f"must be an integer; got {v!r}", key=key)
            return default
        if positive and not v > 0:
            self.fail(f"must be > 0; got {v!r}", key=key)
            return default
        if nonnegative and not v >= 0:
            self.fail(f"must be >= 0; got {v!r}", key=key)
            return default
        return int(v) if integer else float(v)

    def numbers(self, key: str, default: Any = MISSING, *, required: bool = False) -> Any:
        """A flat list of finite numbers (a single number is a list of one)."""
        v = self.raw(key, default, required=required)
        if v is MISSING or v is default:
            return v
        if isinstance(v, int | float) and not isinstance(v, bool):
            v = [v]
        if not isinstance(v, list) or not v:
            self.fail(f"must be a non-empty list of numbers; got {v!r}", key=key)
            return default
        out = []
        for i, item in enumerate(v):
            num = self.check_number(item, f"{key}[{i}]")
            if num is None:
                return default
            out.append(num)
        return out

    def matrix(self, key: str, default: Any = MISSING) -> Any:
        """A positive number (a multiple of I) or a square list of lists of numbers."""
        v = self.raw(key, default)
        if v is MISSING or v is default:
            return v
        if isinstance(v, int | float) and not isinstance(v, bool):
            return self.check_number(v, key, positive=True, default=default)
        if (
            isinstance(v, list)
            and v
            and all(isinstance(row, list) and len(row) == len(v) for row in v)
        ):
            rows = []
            for i, row in enumerate(v):
                vals = [self.check_number(x, f"{key}[{i}]") for x in row]
                if any(x is None for x in vals):
                    return default
                rows.append(vals)
            return rows
        self.fail(
            f"must be a positive number (that multiple of the identity) or a square matrix "
            f"(a list of equal-length rows); got {v!r}",
            key=key,
        )
        return default

    def table(self, key: str, *, required: bool = False) -> Fields | None:
        v = self.raw(key, MISSING, required=required)
        if v is MISSING:
            return None
        return Fields(v, self.where(key), self.problems)

    def tables(self, key: str, *, required: bool = False) -> list[Fields]:
        """An array of tables (``[[key]]``); a single table counts as an array of one."""
        v = self.raw(key, MISSING, required=required)
        if v is MISSING:
            return []
        if isinstance(v, Mapping):
            v = [v]
        if not isinstance(v, list) or not v:
            self.fail("must be an array of tables ([[...]] in TOML)", key=key)
            return []
        return [Fields(item, f"{self.where(key)}[{i}]", self.problems) for i, item in enumerate(v)]
