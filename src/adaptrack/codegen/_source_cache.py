"""The on-disk index from what a design module is generated from to the module file.

Generating a design module's text (lowering, ``sympy.cse``, the fused functions) costs
~0.3 s for Ex 6.3.1, more than everything else a warm process does before numba loads
the compiled code. The index skips it: an entry ``adaptrack_s_<lookup key>.json`` in
the kernel cache folder names the module file generated from those inputs.

The lookup key is the SHA-256 of a canonical pickle of the inputs of the text (the
kernel specs and the names and sizes of the header; ~1 ms where ``srepr`` takes
~0.14 s) and of everything that could make the same inputs give another text: the
versions of adaptrack, the generated code, numba, SymPy and Python, and a fingerprint
of the source files of ``adaptrack.codegen`` (so an edited printer or template is a
miss even without a version bump). A plain pickle is not canonical: its memo writes
an equal string once or twice depending on whether the two are the same object, which
depends on what the process did before (string interning), so a process that had run
other scenarios missed the entry another process wrote. The canonical pickle has no
memo (``Pickler.fast``), and it writes every SymPy object as its Merkle digest
(:func:`adaptrack.model._digest.expression_digest`), so shared subexpressions cost
once and the bytes depend only on the values. Inputs that pickle differently only
miss, never hit another entry.

An entry is used only when it parses, carries the same versions and its module file
exists with the text its name hashes to; anything else (a torn or corrupted entry, one
of another version, a missing or edited module file) is ignored and rebuilt. Entries
are written atomically (:func:`~adaptrack.codegen._cache.write_atomic`), so parallel
processes each see a whole entry or none.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import pickle
import platform
from pathlib import Path
from typing import Any

import sympy as sp

from .._version import __version__ as _adaptrack_version
from ..model._digest import Memo, expression_digest
from ._cache import CODEGEN_VERSION, PREFIX, module_key, write_atomic

__all__ = ["SOURCE_PREFIX", "lookup_key", "read_entry", "write_entry"]

#: file name prefix of the index entries
SOURCE_PREFIX = "adaptrack_s_"
_FORMAT = 1


@functools.cache
def _fingerprint() -> str:
    """SHA-256 of the source files of ``adaptrack.codegen`` (its templates included)."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.glob("*.py")) + sorted(root.glob("_templates/*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\x00")
        digest.update(path.read_bytes() + b"\x00")
    return digest.hexdigest()


def _versions(numba_version: str) -> dict[str, str]:
    import sympy

    return {
        "adaptrack": _adaptrack_version,
        "codegen": CODEGEN_VERSION,
        "numba": numba_version,
        "sympy": sympy.__version__,
        "python": platform.python_version(),
        "sources": _fingerprint(),
    }


def lookup_key(inputs: tuple[Any, ...], numba_version: str) -> str | None:
    """The index key of a module generated from ``inputs``; None if they do not pickle.

    Parameters
    ----------
    inputs
        Everything the module text is made from (kernel specs, names, sizes).
    numba_version
        The numba version the module is generated for.
    """
    buffer = io.BytesIO()
    try:
        _CanonicalPickler(buffer).dump(inputs)
    except (pickle.PicklingError, TypeError, AttributeError, RecursionError, ValueError):
        return None
    data = buffer.getvalue()
    versions = json.dumps(_versions(numba_version), sort_keys=True).encode()
    return hashlib.sha256(data + b"\x1f" + versions).hexdigest()[:32]


def _sympy_digest(hexdigest: str) -> str:
    """What a SymPy object stands for in the canonical pickle (never called: keys only)."""
    return hexdigest


class _CanonicalPickler(pickle.Pickler):
    """A pickle whose bytes depend only on the values (see the module docstring)."""

    def __init__(self, buffer: io.BytesIO) -> None:
        super().__init__(buffer, protocol=4)
        self.fast = True  # no memo: object identity never shows in the bytes
        self._memo: Memo = {}

    def reducer_override(self, obj: Any) -> Any:
        if isinstance(obj, sp.Basic):
            return _sympy_digest, (expression_digest(obj, self._memo).hex(),)
        return NotImplemented


def _entry_path(directory: Path, key: str) -> Path:
    return directory / f"{SOURCE_PREFIX}{key}.json"


def read_entry(directory: Path, key: str, numba_version: str) -> dict[str, Any] | None:
    """The module an entry names: ``{"key", "path", "source", "n_expressions",
    "n_subexpressions"}``, or None when there is no usable entry.

    Parameters
    ----------
    directory
        The kernel cache folder.
    key
        The entry's :func:`lookup_key`.
    numba_version
        The running numba's version (an entry of another is ignored).
    """
    try:
        entry = json.loads(_entry_path(directory, key).read_text(encoding="utf-8"))
        if entry.get("format") != _FORMAT or entry.get("versions") != _versions(numba_version):
            return None
        name = str(entry["module"])
        path = directory / f"{PREFIX}{name}.py"
        source = path.read_text(encoding="utf-8")
        # the module's name is the hash of its text: a file edited or torn since is not used
        if module_key(source, numba_version, CODEGEN_VERSION) != name:
            return None
        return {
            "key": name,
            "path": path,
            "source": source,
            "n_expressions": int(entry["n_expressions"]),
            "n_subexpressions": int(entry["n_subexpressions"]),
        }
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def write_entry(
    directory: Path, key: str, numba_version: str, module: str, n_expr: int, n_sub: int
) -> None:
    """Record that inputs of ``key`` generate module ``module`` (best effort).

    Parameters
    ----------
    directory
        The kernel cache folder (already created and checked).
    key
        The entry's :func:`lookup_key`.
    numba_version
        The numba version the module was generated for.
    module
        The module's key (its file is ``adaptrack_k_<module>.py``).
    n_expr, n_sub
        The module's numbers of expressions and common subexpressions.
    """
    entry = {
        "format": _FORMAT,
        "versions": _versions(numba_version),
        "module": module,
        "n_expressions": n_expr,
        "n_subexpressions": n_sub,
    }
    try:
        write_atomic(_entry_path(directory, key), json.dumps(entry, sort_keys=True, indent=1))
    except OSError:
        pass  # the index only saves time; the module itself was written
