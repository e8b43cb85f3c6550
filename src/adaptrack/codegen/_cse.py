"""``sympy.cse(..., order="canonical")`` at the cost of the expression DAG, same output.

The canonical order sorts the arguments of every sum and product that CSE rebuilds with
``sympy.core.sorting.ordered``: first by node count of the printed tree, ties broken by
``default_sort_key``. On the DAGs of an LDL^T solve (Algorithm I's adaptation law) both
keys are exponential in the nesting depth as SymPy computes them:

- the node count walks the printed tree (110 s of the 2-link flexible arm's
  ``controller_rhs`` kernel); it is replaced by the same count memoized per node;
- ``ordered`` groups its items in a dict keyed by ``default_sort_key``, a nested tuple
  that mirrors the printed tree. The tuples themselves are shared (``sort_key`` is
  cached), but hashing a tuple is not: every dict insertion hashed the whole tree
  (37 million ``Integer.__hash__`` calls, ~13 s of that kernel). The replacement sorts
  the tied items by the same key with comparisons, which stop at the first differing
  entry and skip identical (shared) subtuples.

Both replacements give the very same order (a stable sort by node count, then by
``default_sort_key``, is what ``ordered``'s grouping computes), hence the same CSE and
the same generated code in every process. They are installed for the length of one
``cse`` call; a lock keeps concurrent compilations from restoring each other's
functions.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import sympy as sp
import sympy.core.sorting as _sorting
from sympy.simplify import cse_main as _cse_main

__all__ = ["canonical_cse", "dag_ordering"]

_LOCK = threading.Lock()


def _ordered_by_key(seq: Iterable[Any], nodes: Any) -> list[Any]:
    """``list(ordered(seq))`` with default keys: node count, then ``default_sort_key``.

    ``ordered`` puts the items in groups of equal node count, sorted by count; a group
    of two or more in subgroups of equal ``default_sort_key``, sorted by key; a subgroup
    keeps the items' order. A stable sort on each key in turn is the same, and it
    computes ``default_sort_key`` only for tied items, as ``ordered`` does.
    """
    items = list(seq)
    if len(items) < 2:
        return items
    counts = [nodes(a) for a in items]
    order = sorted(range(len(items)), key=counts.__getitem__)
    out: list[Any] = []
    i = 0
    while i < len(order):
        j = i + 1
        while j < len(order) and counts[order[j]] == counts[order[i]]:
            j += 1
        group = [items[k] for k in order[i:j]]
        if len(group) > 1:
            group.sort(key=_sorting.default_sort_key)
        out += group
        i = j
    return out


@contextlib.contextmanager
def dag_ordering() -> Iterator[None]:
    """Install the DAG-cost node count and ordering (module docstring) for one block.

    Inside the block, ``sympy.core.sorting._node_count`` is the memoized count and the
    ``ordered`` that ``sympy.simplify.cse_main`` calls is :func:`_ordered_by_key` when
    called with its default keys (other calls go to SymPy's function).
    """
    with _LOCK:
        node_count, ordered = _sorting._node_count, _cse_main.ordered
        memo: dict[int, tuple[sp.Basic, float]] = {}

        def count(e: sp.Basic) -> float:
            hit = memo.get(id(e))
            if hit is not None:
                return hit[1]
            value = 0.5 if e.is_Float else 1 + sum(map(count, e.args))
            memo[id(e)] = (e, value)  # holds e: its id stays unique during the block
            return value

        def fast(seq: Iterable[Any], keys: Any = None, default: bool = True, warn: bool = False):
            if keys is None and default and not warn:
                return iter(_ordered_by_key(seq, _sorting._nodes))
            return ordered(seq, keys, default, warn)

        _sorting._node_count = count
        _cse_main.ordered = fast
        try:
            yield
        finally:
            _sorting._node_count = node_count
            _cse_main.ordered = ordered


def canonical_cse(
    exprs: Sequence[sp.Expr], prefix: str
) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """``sympy.cse(exprs, symbols=numbered_symbols(prefix), order="canonical")``, faster.

    The same replacements and reduced expressions as SymPy's call (module docstring).
    """
    with dag_ordering():
        return sp.cse(list(exprs), symbols=sp.numbered_symbols(prefix), order="canonical")
