"""The base parameters of a model, kept on disk beside its compiled kernels.

Finding the base parameters (:mod:`adaptrack.robots._base`) needs the chain's
symbolic standard regressor, printed and run at 45 random states: seconds for
a 6-joint arm, in every process that asks for them, even when every kernel
comes from the cache. The result is a function of the model alone, so it is
written as JSON into the kernel cache folder, under a key of the model's
content hash, the code that generates kernels and base parameters, and the
versions of adaptrack and NumPy (the QR and least-squares results it rests
on). A later process reads the grouping back (the column indices and
the entries of ``beta``: exact rationals as integer pairs, floats as their
shortest round-tripping text) and assembles the :class:`BaseParameters` from
it with the same function a fresh computation ends with, so names,
expressions and values are identical to the last bit.

An entry that cannot be read or does not fit the model is ignored and
written again; a cache folder that is not private to the user
(:func:`adaptrack.codegen._cache.private_folder`) is neither read nor written.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from ._base import BaseParameters, assemble

__all__ = ["cached_base_parameters"]

_FORMAT = 1


def _path(key: str, cache_dir: Any) -> Path:
    from .._version import __version__
    from ..codegen import default_cache_dir
    from ..codegen._cache import module_key
    from ._program import generator_hash

    stem = module_key(key, generator_hash(), __version__, np.__version__)
    folder = Path(default_cache_dir() if cache_dir is None else cache_dir)
    return folder / f"adaptrack_robot_{stem}.base.json"


def _entry(value: sp.Expr) -> list[Any]:
    if isinstance(value, sp.Rational):
        return [int(value.p), int(value.q)]
    return [float(value)]


def _encode(key: str, base: BaseParameters) -> str:
    beta = base.beta
    entries = [
        [row, col, *_entry(beta[row, col])]
        for row in range(beta.rows)
        for col in range(beta.cols)
        if beta[row, col] != 0
    ]
    data = {"format": _FORMAT, "key": key, "shape": list(beta.shape)}
    data |= {"columns": list(base.columns), "beta": entries}
    return json.dumps(data, separators=(",", ":")) + "\n"


def _decode(text: str, key: str, size: int) -> tuple[tuple[int, ...], sp.Matrix] | None:
    """``(columns, beta)`` of an entry, None where it is not a well-formed one of this model."""
    try:
        data = json.loads(text)
        rows, cols = data["shape"]
        columns = tuple(data["columns"])
        entries = data["beta"]
    except (ValueError, TypeError, KeyError):
        return None
    if data.get("format") != _FORMAT or data.get("key") != key or cols != size:
        return None
    ints = all(type(c) is int for c in (rows, *columns))
    if not ints or rows != len(columns) or list(columns) != sorted(set(columns)):
        return None
    if columns and not (0 <= columns[0] and columns[-1] < size):
        return None
    beta = sp.zeros(rows, cols)
    for entry in entries if isinstance(entries, list) else [None]:
        if not isinstance(entry, list) or len(entry) not in (3, 4):
            return None
        row, col, *value = entry
        if type(row) is not int or type(col) is not int or not (0 <= row < rows):
            return None
        if not 0 <= col < cols:
            return None
        if len(value) == 2 and all(type(v) is int for v in value) and value[1] > 0:
            beta[row, col] = sp.Rational(value[0], value[1])
        elif len(value) == 1 and type(value[0]) is float and np.isfinite(value[0]):
            beta[row, col] = sp.Float(value[0])
        else:
            return None
    if any(beta[row, j] != 1 for row, j in enumerate(columns)):
        return None
    return columns, beta


def cached_base_parameters(
    key: str,
    compute: Callable[[], BaseParameters],
    standard_names: tuple[str, ...],
    standard_symbols: tuple[sp.Symbol, ...],
    standard_values: np.ndarray,
    *,
    cache_dir: Any = None,
) -> BaseParameters:
    """The base parameters of the model ``key``, from the cache or from ``compute()``.

    Parameters
    ----------
    key
        The model's content hash.
    compute
        Computes the base parameters (called on a cache miss; its result is stored).
    standard_names, standard_symbols, standard_values
        Names, symbols and values of the model's 10 n standard parameters.
    cache_dir
        Cache folder (default :func:`adaptrack.codegen.default_cache_dir`).
    """
    from ..codegen._cache import CacheFolderError, private_folder, write_atomic

    path = _path(key, cache_dir)
    try:
        private_folder(path.parent)
    except (CacheFolderError, OSError):
        return compute()  # not a folder to trust (or to create): no cache
    try:
        decoded = _decode(path.read_text(encoding="utf-8"), key, len(standard_names))
    except (OSError, UnicodeDecodeError):
        decoded = None
    if decoded is not None:
        columns, beta = decoded
        return assemble(columns, beta, standard_names, standard_symbols, standard_values)
    base = compute()
    try:
        write_atomic(path, _encode(key, base))
    except OSError:
        pass  # a read-only cache: the result is still right, only not kept
    return base
