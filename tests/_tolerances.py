"""Test tolerances, in one place, with the policy and the reason for each value.

Policy

- **Symbolic results are compared exactly** (``sympy.expand(a - b) == 0``, or
  ``simplify`` for trigonometric identities, or equal at many exact rational points):
  no tolerance.
- **Floating point against a closed form evaluated in floating point** (a compiled
  kernel against SymPy's ``evalf``, a trapezoid sum against its exact value on a grid
  where the rule is exact): ``ROUNDING_RTOL`` = 1e-12, a few ulps per operation over a
  few thousand operations.
- **An ODE solution against its closed form**: ``CLOSED_FORM_FACTOR`` (100) times the
  tolerance it was solved with; the global error of a well-conditioned stable loop stays
  within a small multiple of the local one.
- **The Lyapunov check** uses the slack of ``adaptrack.analysis.lyapunov_check``, tied to
  the solver tolerances (``SLACK_FACTOR * (atol + rtol * max|V|)``), never a constant.
- **Where the expected value can be zero**, an explicit absolute tolerance is given
  (``ROUNDING_ATOL`` or a derived one): a relative tolerance alone would demand exact
  zeros.

Values

- ``EIG_ATOL``: zero-dynamics eigenvalues come from a double-precision Jacobian of exact
  expressions; 1e-9 is far above rounding (~1e-15) and far below any margin that changes a
  verdict.
- ``NUMERIC_RTOL``: a parsed expression evaluated by SymPy against the same tree evaluated
  with ``math`` in floats: a few ulps per operation over at most a few dozen operations
  stays well inside 1e-9.
- ``ROUNDING_RTOL``, ``ROUNDING_ATOL``: see the policy; 1e-12 leaves three to four orders
  of magnitude above double rounding for the sums of a few thousand terms the metrics
  tests form, and is far below any discretisation error of their grids.
- ``PINNED_REL``, ``PINNED_ABS``: the pinned verdicts (``tests/scenarios/
  pinned_verdicts.json``) are compared with ``|a - b| <= PINNED_REL |b| + PINNED_ABS``.
  Runs use rtol 1e-8, atol 1e-10; a change that keeps the mathematics (an equivalent
  state, another summation order) moves results at 1e-9 relative or less, and a relative
  1e-6 still catches any change of a result that a reader of the report would see (the
  report prints 3-4 digits). Numbers below 1e-9 (tail errors of exact runs, rises of V
  of 1e-19) are at the solver's own noise level; an absolute 1e-9 ignores their
  rounding-level motion and cannot move a verdict: no claim threshold is below 1e-6.
- ``PINNED_UNFINISHED_REL``: numbers of a run that did not finish (a divergence) are
  measured up to where its state crossed the bound; the instability amplifies any
  perturbation of the law (Algorithm III integrating P1 instead of P1^-1, a change at
  1e-9, moves the tail error of ex5_6_1's diverging sweep point Gamma = 1, P1(0) = 10 I
  by 5e-4 relative), while its verdict rests on the stop itself. They are pinned to 1 %.
- The codegen and simulation tolerances (``tests/codegen/_tol.py``) and those of the
  synthesis helpers (``tests/synthesis/_support.py``) are still defined there.
"""

EIG_ATOL = 1e-9
NUMERIC_RTOL = 1e-9
ROUNDING_RTOL = 1e-12
ROUNDING_ATOL = 1e-12
CLOSED_FORM_FACTOR = 100.0
PINNED_REL = 1e-6
PINNED_ABS = 1e-9
PINNED_UNFINISHED_REL = 1e-2
