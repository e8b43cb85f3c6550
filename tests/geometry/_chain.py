"""The strict-feedback chain of ``benchmarks/bench_analysis.py``, as a model file's text.

``x1' = x2 + p sin(x1)``, ``x_i' = x_(i+1)``, ``x_n' = u``, ``y = x1``: relative degree n,
feedback linearizable, no zero dynamics; its symbolic cost grows quickly with n.
"""

from __future__ import annotations

from adaptrack.model import parse_model


def chain(n: int):
    """The chain with ``n`` states (a Plant)."""
    states = ", ".join(f'"x{i}"' for i in range(1, n + 1))
    rows = ['x1 = "x2 + p*sin(x1)"', *[f'x{i} = "x{i + 1}"' for i in range(2, n)], f'x{n} = "u"']
    text = "\n".join(
        [f'name = "chain{n}"', f"states = [{states}]", 'inputs = ["u"]', "[parameters]",
         "p = { value = 1.0 }", "[dynamics]", *rows, "[outputs]", 'y = "x1"']
    )  # fmt: skip
    return parse_model(text, filename=f"chain{n}.toml")
