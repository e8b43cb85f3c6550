"""Every field of ``analyze(...).to_dict()`` against a stored result.

``data/analysis_reference.json.gz`` holds the JSON of every bundled plant and of the
strict-feedback chain ``x1' = x2 + p sin(x1), x_i' = x_(i+1), x_n' = u, y = x1`` for
n = 4..10, written by the analysis before its evaluation and ring paths were
restructured for speed (adaptrack commit 14d0270: rank tests on lambdified
matrices, every Lie derivative converted back and forth between tree and ring,
the transformation differentiated again in the estimates). For the smaller plants
it also holds ``yhat``, its Jacobians, ``alpha_hat``, ``beta_hat``, ``Y_x``, ``Y_p``,
the Lie derivatives and the decoupling matrix, which synthesis consumes.

Fields are compared one by one: numbers and verdicts exactly (eigenvalues to
``EIG_ATOL``), expressions as text and, where the text differs, by the difference
vanishing at random rational points (``is_generically_zero``).
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import pytest
import sympy as sp

from _tolerances import EIG_ATOL
from adaptrack import analyze, load_model
from adaptrack.geometry import is_generically_zero
from adaptrack.model import bundled_names
from adaptrack.model._expr import parse_expression
from geometry._chain import chain

_REFERENCE = Path(__file__).parent / "data" / "analysis_reference.json.gz"


def _reference() -> dict:
    with gzip.open(_REFERENCE, "rt") as f:
        return json.load(f)


def _plant(name: str):
    return chain(int(name[5:])) if name.startswith("chain") else load_model(name)


def _fields(a) -> dict:
    d = a.to_dict()
    d.pop("analysis_seconds")
    tr = a.transformation
    if tr is not None:
        keys = ("yhat", "dyhat_dx", "dyhat_dphat", "alpha_hat", "beta_hat", "Y_x", "Y_p")
        d["_internal"] = {k: [str(e) for e in getattr(tr, k)] for k in keys}
        d["_internal"]["lie"] = [[str(e) for e in c] for c in a.relative_degree.lie]
        d["_internal"]["S"] = [str(e) for e in a.relative_degree.decoupling_matrix]
        d["_internal"]["linmatrix"] = [str(e) for e in a.linearizability.matrix]
    return d


def _symbols(a) -> dict[str, sp.Symbol]:
    m = a.model
    syms = [*m.states, *m.inputs, *m.parameter_symbols, *m.constant_symbols]
    if a.transformation is not None:
        syms += list(a.transformation.estimates)
    return {str(s): s for s in syms}


def _same(new, old, names, path: str) -> None:
    if isinstance(old, dict):
        assert isinstance(new, dict) and set(new) == set(old), path
        for k in old:
            _same(new[k], old[k], names, f"{path}/{k}")
    elif isinstance(old, list):
        assert isinstance(new, list) and len(new) == len(old), path
        for i, (u, v) in enumerate(zip(new, old, strict=True)):
            _same(u, v, names, f"{path}[{i}]")
    elif isinstance(old, float) and not isinstance(old, bool):
        assert new == pytest.approx(old, rel=0, abs=EIG_ATOL), path
    elif isinstance(old, str) and new != old:
        # another form of the same expression is the same answer
        field = path.replace("/", ".")
        e_new = parse_expression(new, names, field=field)
        e_old = parse_expression(old, names, field=field)
        assert is_generically_zero(e_new - e_old, list(names.values())), f"{path}: {new} != {old}"
    else:
        assert new == old, f"{path}: {new!r} != {old!r}"


# chains of 9 and 10 states take seconds each: the slow suite
_NAMES = [
    *bundled_names(),
    *(f"chain{n}" for n in range(4, 9)),
    *(pytest.param(f"chain{n}", marks=pytest.mark.slow) for n in (9, 10)),
]


def test_the_reference_covers_every_bundled_plant():
    assert set(bundled_names()) <= set(_reference())


@pytest.mark.parametrize("name", _NAMES)
def test_every_field_equals_the_stored_result(name):
    old = _reference()[name]
    a = analyze(_plant(name))
    new = _fields(a)
    if "_internal" not in old:
        new.pop("_internal", None)
    _same(new, old, _symbols(a), name)
