"""The reference model: gains of the companion error matrix A1 (3.3.2), (3.3.6)-(3.3.7).

Sign convention (docs/errata.md L1), fixed once for all of adaptrack::

    v = y_d^(n) + k_1 e_1 + k_2 e_2 + ... + k_n e_n
    A1 = A + b k^T = [[0, 1, 0, ..., 0],
                      [0, 0, 1, ..., 0],
                      ...,
                      [k_1, k_2, ..., k_n]]
    det(sI - A1) = s^n - k_n s^(n-1) - ... - k_2 s - k_1

so for the reference polynomial ``s^n + a_1 s^(n-1) + ... + a_n`` (the thesis's
``d_1, ..., d_n`` of (3.3.2)) the gains are ``k_i = -a_(n-i+1)``: ``k_1 = -a_n``,
..., ``k_n = -a_1``. Ex 3.8.1's "k1 = -100, k2 = -50" is ``A1 = [[0, 1], [-100, -50]]``,
the poles of ``s^2 + 50 s + 100``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ._options import OptionsError

__all__ = ["companion_gains", "companion_matrix", "lyapunov_solution", "resolve_gains"]

# complex poles pair up when the polynomial they give is real to this relative
# accuracy: np.poly of an exact conjugate pair leaves ~1e-16 relative imaginary parts.
_CONJUGATE_RTOL = 1e-9


def _fmt(values: Any) -> str:
    """``[-1.0, (-1+2j)]``: 6 significant digits, real numbers printed as floats."""
    out = []
    for v in np.atleast_1d(values):
        z = complex(v)
        re, im = float(f"{z.real:.6g}"), float(f"{z.imag:.6g}")
        out.append(re if im == 0 else complex(re, im))
    return str(out)


def companion_matrix(k: Sequence[float] | np.ndarray) -> np.ndarray:
    """The companion matrix ``A1 = A + b k^T`` with last row ``(k_1, ..., k_n)`` (3.3.6).

    Parameters
    ----------
    k
        The gains ``(k_1, ..., k_n)`` in the convention of the module docstring.

    Returns
    -------
    numpy.ndarray
        ``n x n``: ones on the superdiagonal, ``k`` in the last row.

    Examples
    --------
    >>> companion_matrix([-100, -50]).tolist()
    [[0.0, 1.0], [-100.0, -50.0]]
    """
    row = np.asarray(k, dtype=float).ravel()
    n = row.size
    if n == 0:
        raise OptionsError("companion_matrix needs at least one gain")
    A1 = np.eye(n, k=1)
    A1[-1, :] = row
    return A1


def companion_gains(
    poles: Sequence[complex] | None = None,
    coefficients: Sequence[float] | None = None,
    *,
    n: int | None = None,
) -> np.ndarray:
    """Gains ``k`` that give the companion matrix ``A1`` the requested poles (3.3.7).

    Give exactly one of ``poles`` or ``coefficients``.

    Parameters
    ----------
    poles
        The n closed-loop poles, all in the open left half plane, complex ones
        in conjugate pairs.
    coefficients
        ``(a_1, ..., a_n)`` of the Hurwitz polynomial ``s^n + a_1 s^(n-1) + ... + a_n``
        (with ``n`` given, a leading 1 may be included, as ``numpy.poly`` returns it).
    n
        The expected order; checked when given.

    Returns
    -------
    numpy.ndarray
        ``k = (k_1, ..., k_n) = (-a_n, ..., -a_1)``.

    Raises
    ------
    OptionsError
        Neither or both of poles/coefficients, wrong length, a pole not in the
        open left half plane, unpaired complex poles, a non-Hurwitz polynomial.

    Examples
    --------
    >>> companion_gains(poles=[-10, -10, -10, -10]).tolist()
    [-10000.0, -4000.0, -600.0, -40.0]
    >>> companion_gains(coefficients=[50, 100]).tolist()
    [-100.0, -50.0]
    """
    if (poles is None) == (coefficients is None):
        raise OptionsError("give exactly one of poles or coefficients")
    if poles is not None:
        p = np.atleast_1d(np.array(poles, dtype=complex)).ravel()
        if p.size == 0 or (n is not None and p.size != n):
            raise OptionsError(f"need {n if n is not None else 'at least 1'} poles; got {p.size}")
        if not np.all(np.isfinite(p)):
            raise OptionsError(f"poles must be finite; got {_fmt(p)}")
        bad = p[p.real >= 0]
        if bad.size:
            raise OptionsError(
                f"poles must lie in the open left half plane (Re < 0); got {_fmt(bad)}"
            )
        a = np.poly(p)
        if np.max(np.abs(a.imag)) > _CONJUGATE_RTOL * np.max(np.abs(a)):
            raise OptionsError(f"complex poles must come in conjugate pairs; got {_fmt(p)}")
        a = a.real[1:]
    else:
        a = np.atleast_1d(np.array(coefficients, dtype=float)).ravel()
        if n is not None and a.size == n + 1 and a[0] == 1.0:
            a = a[1:]
        if a.size == 0 or (n is not None and a.size != n):
            raise OptionsError(
                f"need {n if n is not None else 'at least 1'} coefficients (a_1, ..., a_n); "
                f"got {a.size}"
            )
        if not np.all(np.isfinite(a)):
            raise OptionsError(f"coefficients must be finite; got {_fmt(a)}")
        roots = np.roots(np.concatenate([[1.0], a]))
        if np.any(roots.real >= 0):
            raise OptionsError(
                f"coefficients {_fmt(a)} give the polynomial roots {_fmt(roots)}, "
                "not all in the open left half plane"
            )
    return -a[::-1].copy()


def _check_gains(k: Any, n: int) -> np.ndarray:
    arr = np.atleast_1d(np.array(k, dtype=float)).ravel()
    if arr.size != n:
        raise OptionsError(f"need {n} gains (k_1, ..., k_n); got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise OptionsError(f"gains must be finite; got {_fmt(arr)}")
    eig = np.linalg.eigvals(companion_matrix(arr))
    if np.any(eig.real >= 0):
        raise OptionsError(
            f"gains {_fmt(arr)} give A1 the eigenvalues {_fmt(eig)}, not all in the open "
            "left half plane (convention: A1 has last row (k_1, ..., k_n), see companion_gains)"
        )
    return arr


def _nested(value: Any) -> bool:
    return isinstance(value, (list, tuple, np.ndarray)) and any(
        isinstance(v, (list, tuple, np.ndarray)) for v in value
    )


def resolve_gains(
    degrees: Sequence[int],
    *,
    poles: Any = None,
    coefficients: Any = None,
    gains: Any = None,
) -> list[np.ndarray]:
    """Per-output gain vectors from exactly one of ``poles``, ``coefficients``, ``gains``.

    For one output the option is one sequence. For several outputs (block
    diagonal A1, one companion block of size ``r_i`` per output) it is either a
    sequence of per-output sequences, or one sequence used for every output
    when all relative degrees are equal.

    Raises
    ------
    OptionsError
        With the same messages as :func:`companion_gains`, prefixed by the output.
    """
    given = {
        k: v
        for k, v in (("poles", poles), ("coefficients", coefficients), ("gains", gains))
        if v is not None
    }
    if len(given) != 1:
        what = ", ".join(given) if given else "none"
        raise OptionsError(
            f"give exactly one of poles, coefficients or gains (got {what}); e.g. "
            f"poles={[-2.0] * degrees[0]}"
        )
    ((kind, value),) = given.items()
    if len(degrees) == 1:
        per_output = [value]
    elif _nested(value):
        per_output = list(value)
        if len(per_output) != len(degrees):
            raise OptionsError(
                f"{kind}: {len(degrees)} outputs need {len(degrees)} per-output lists; "
                f"got {len(per_output)}"
            )
    elif len(set(degrees)) == 1:
        per_output = [value] * len(degrees)
    else:
        raise OptionsError(
            f"{kind}: the outputs have relative degrees {tuple(degrees)}; give one list per output"
        )
    out = []
    for i, (r, v) in enumerate(zip(degrees, per_output, strict=True)):
        try:
            if kind == "poles":
                out.append(companion_gains(poles=v, n=r))
            elif kind == "coefficients":
                out.append(companion_gains(coefficients=v, n=r))
            else:
                out.append(_check_gains(v, r))
        except (OptionsError, TypeError, ValueError) as exc:
            where = f"output {i + 1}: " if len(degrees) > 1 else ""
            problems = getattr(exc, "problems", [str(exc)])
            raise OptionsError([f"{kind}: {where}{p}" for p in problems]) from None
    return out


def block_companion(gains: Sequence[np.ndarray]) -> np.ndarray:
    """Block-diagonal A1 with one companion block per output (3.7.13)."""
    size = sum(len(k) for k in gains)
    A1 = np.zeros((size, size))
    i = 0
    for k in gains:
        r = len(k)
        A1[i : i + r, i : i + r] = companion_matrix(k)
        i += r
    return A1


def lyapunov_solution(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """``P`` with ``P A + A^T P = -Q`` (3.4.26), for Hurwitz ``A``.

    Solved as the linear system ``(I kron A^T + A^T kron I) vec(P) = -vec(Q)``
    (row-major vec); the result is symmetrized against rounding.

    Parameters
    ----------
    A
        A Hurwitz ``n x n`` matrix (A1).
    Q
        The ``n x n`` right-hand side, symmetric positive definite for a P > 0.

    Returns
    -------
    numpy.ndarray
        The symmetric solution P.

    Examples
    --------
    >>> P = lyapunov_solution(np.array([[0.0, 1.0], [-2.0, -3.0]]), np.eye(2))
    >>> bool(np.allclose(P @ [[0, 1], [-2, -3]] + np.array([[0, -2], [1, -3]]) @ P, -np.eye(2)))
    True
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    eye = np.eye(n)
    # row-major vec: vec(M X) = (M kron I) vec(X), vec(X N) = (I kron N^T) vec(X)
    K = np.kron(A.T, eye) + np.kron(eye, A.T)
    P = np.linalg.solve(K, -np.asarray(Q, dtype=float).ravel()).reshape(n, n)
    return (P + P.T) / 2
