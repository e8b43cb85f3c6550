"""Read and decode a TOML input given as a path or as the name of a bundled file.

Shared by model files and scenario files so both refuse the same bad inputs with the same
one-line messages: a path that is missing, a directory, a FIFO, a device, a symlink loop or
empty; a file over :data:`MAX_FILE_BYTES`; text nested deeper than :data:`MAX_TOML_DEPTH`;
an integer literal too long for Python's integer conversion; an integer beyond the range of
a double. A leading UTF-8 byte-order mark is accepted and dropped.
"""

from __future__ import annotations

import errno
import math
import os
import stat
import sys
import tomllib
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ._errors import one_line

__all__ = ["MAX_FILE_BYTES", "MAX_TOML_DEPTH", "finite_float", "loads_toml", "read_toml_source"]

MAX_FILE_BYTES = 1_000_000
#: Deepest nesting of arrays and inline tables a TOML input may have (tomllib recurses).
MAX_TOML_DEPTH = 50
_BOM = "\ufeff"
# Python refuses to convert integer strings longer than this (sys.get_int_max_str_digits()).
_INT_DIGITS = 4300


def _kind_of(path: Path) -> str | None:
    """What ``path`` is when it is not a readable regular file, or None when it is one."""
    try:
        info = path.stat()
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "a symbolic link loop"
        if exc.errno == errno.ENAMETOOLONG:
            return "file name too long"
        try:
            target = os.readlink(path)
        except OSError:
            target = None
        if target is not None:
            return f"a broken symbolic link (to {target!r})"
        if exc.errno == errno.ENOENT:
            return "no such file"
        return f"not accessible ({exc.strerror})"
    mode = info.st_mode
    if stat.S_ISREG(mode):
        return None
    for test, what in (
        (stat.S_ISDIR, "a directory, not a file"),
        (stat.S_ISFIFO, "a named pipe (FIFO), not a regular file"),
        (stat.S_ISCHR, "a character device, not a regular file"),
        (stat.S_ISBLK, "a block device, not a regular file"),
        (stat.S_ISSOCK, "a socket, not a regular file"),
    ):
        if test(mode):
            return what
    return "not a regular file"


def read_toml_source(
    source: str | Path,
    *,
    kind: str,
    bundled: Sequence[str],
    bundled_text: Callable[[str], str],
    error: Callable[[str], Exception],
) -> tuple[str, str, Path | None]:
    """``(text, filename, resolved path or None for a bundled file)`` of ``source``.

    A bare name of a bundled file (no ``.toml`` suffix, no folder) means the bundled file even
    when a local file or folder has that name; a warning then says how to choose the local one
    (write it as a path, ``./name``).

    Parameters
    ----------
    source : str or Path
        A path, or the name of a bundled file.
    kind : str
        Names the input in messages ("model file or bundled plant").
    bundled : Sequence[str]
        The bundled names.
    bundled_text : Callable[[str], str]
        Gives the text of a bundled name.
    error : Callable[[str], Exception]
        Builds the exception to raise from a one-line message.

    Returns
    -------
    tuple
        The text, the name to use in messages and the resolved path (None when bundled).
    """
    text = str(source)
    if not text:
        raise error(f"empty path: give a {kind}")
    path = Path(source)
    bare = path.suffix != ".toml" and os.sep not in text and "/" not in text
    if bare and text in bundled:
        if os.path.lexists(path):
            warnings.warn(
                f"'{one_line(text)}' is the bundled one; a local '{one_line(text)}' also exists: "
                f"write './{one_line(text)}' to use the local one",
                stacklevel=3,
            )
        return bundled_text(text), f"{text}.toml", None
    what = _kind_of(path)
    if what == "no such file" and bare:
        raise error(f"no {kind} named '{text}' (bundled: {', '.join(bundled)})")
    if what is not None:
        raise error(f"{path}: {what}")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise error(f"{path}: file too large ({size} bytes, limit {MAX_FILE_BYTES})")
    try:
        content = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror or exc}") from None
    return content, path.name, path.resolve()


def _depth(text: str) -> tuple[int, int]:
    """``(deepest nesting of [ and {, its line)`` outside strings and comments.

    A scan of the characters, no recursion, so that a hostile file is measured before
    :mod:`tomllib` (which recurses once per level) sees it.
    """
    depth = deepest = 0
    line = where = 1
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch == "\n":
            line += 1
        elif ch == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        elif ch in "\"'":
            quote = ch * 3 if text.startswith(ch * 3, i) else ch
            j = i + len(quote)
            while j < n and not text.startswith(quote, j):
                if ch == '"' and text[j] == "\\":
                    j += 1
                elif text[j] == "\n":
                    if len(quote) == 1:
                        break  # unterminated: tomllib reports it
                    line += 1
                j += 1
            i = j + len(quote)
            continue
        elif ch in "[{":
            depth += 1
            if depth > deepest:
                deepest, where = depth, line
        elif ch in "]}":
            depth = max(depth - 1, 0)
        i += 1
    return deepest, where


def _check_numbers(data: Any, problems: list[str]) -> None:
    """One problem per integer beyond the range of a double, named by its dotted key."""
    stack: list[tuple[str, Any]] = [("", data)]
    while stack:
        where, value = stack.pop()
        if isinstance(value, dict):
            stack += [(f"{where}.{k}" if where else str(k), v) for k, v in value.items()]
        elif isinstance(value, list):
            stack += [(f"{where}[{i}]", v) for i, v in enumerate(value)]
        elif isinstance(value, int) and not isinstance(value, bool):
            if abs(value) > sys.float_info.max:
                digits = len(str(abs(value)))
                problems.append(
                    f"{where}: integer with {digits} digits is beyond the range of a "
                    f"floating-point number (about 1.8e308)"
                )


def loads_toml(text: str, *, error: Callable[[list[str]], Exception]) -> dict[str, Any]:
    """Decode TOML ``text`` with the limits of the module docstring.

    Parameters
    ----------
    text : str
        The file's text; a leading byte-order mark is dropped.
    error : Callable[[list[str]], Exception]
        Builds the exception to raise from one line per problem.

    Returns
    -------
    dict
        The decoded document.
    """
    if text.startswith(_BOM):
        text = text[1:]
    deepest, line = _depth(text)
    if deepest > MAX_TOML_DEPTH:
        raise error(
            [
                f"nested too deeply: {deepest} levels of arrays or inline tables "
                f"at line {line} (limit {MAX_TOML_DEPTH})"
            ]
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error([f"not valid TOML: {exc}"]) from None
    except ValueError as exc:  # an integer literal over Python's digit limit
        raise error([_long_integer(text) or f"not valid TOML: {exc}"]) from None
    except RecursionError:
        raise error([f"nested too deeply (limit {MAX_TOML_DEPTH} levels)"]) from None
    problems: list[str] = []
    _check_numbers(data, problems)
    if problems:
        raise error(problems)
    return data


def _long_integer(text: str) -> str | None:
    """The line of the first run of more than ``_INT_DIGITS`` digits, as a message."""
    run = start = 0
    for i, ch in enumerate(text):
        if ch.isdigit() or (ch == "_" and run):
            run += 1
            if run == 1:
                start = i
            if run > _INT_DIGITS:
                line = text.count("\n", 0, start) + 1
                return (
                    f"line {line}: integer literal with over {_INT_DIGITS} digits "
                    f"(limit {_INT_DIGITS}; a double has at most 309)"
                )
        else:
            run = 0
    return None


def finite_float(value: float) -> bool:
    """True for a finite int or float (an int beyond double range is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False
