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

Codegen and simulation

- ``KERNEL_RTOL``: a compiled kernel against the lambdified one and against
  SymPy's ``evalf`` at generic points: the same expression tree evaluated in
  doubles differs by a few ulps per operation over a few dozen operations
  (CSE reorders nothing but may share a rounded temporary): far below 1e-12.
- ``SCIPY_RTOL``: our RK45 against ``solve_ivp(method="RK45")``: same tableau,
  same step control, so the same discrete solution (step for step); what is left
  is rounding (numba vs NumPy arithmetic, BLAS dot vs a loop in the error norm
  and the dense output) amplified by the loop's sensitivity over the run: 1e-10
  leaves two orders of magnitude above what we observe (~1e-13).
- ``SCIPY_KINK_RTOL``: the same comparison through an actuator limit. SciPy's
  dot products go through BLAS (FMA, other summation order), ours through plain
  loops, so the step sizes differ in the last bits from the first steps on; at the
  kink of a saturation the local error is not smooth in the step size and those
  differences show up at ~1e-9 (observed 5e-10), still far below the solver
  tolerance: 1e-8.
- ``SCIPY_NFEV_SLACK``: a rounding difference could flip one borderline
  accept/reject decision; allow two step attempts (6 evaluations each).
- ``CLOSED_FORM_FACTOR``: an ODE result against its closed form within 100x the
  tolerance it was solved with: global error of a
  well-conditioned stable loop stays within a small multiple of the local one.
- ``BACKEND_RTOL``: numba against NumPy kernels inside the same integrator:
  per-evaluation differences of an ulp or so (math vs numpy functions) can move
  an accept/reject decision only if it is borderline; 1e-9 is a generous bound on
  the accumulated difference of two runs that take the same steps.
- ``BATCH_ATOL``: a batch runs the very same compiled ``integrate`` per run; no
  fastmath, so results are bitwise equal; 1e-12 is the brief's bound.
- ``LINEARIZED_LIMIT_RTOL``: the critical mu of a non-adaptive loop found by bisection
  on simulations judged "not regulated" (max |y| over the last 20 % of a 20 s run above
  0.01) against the mu at which its linearization loses stability. Near the limit the
  linear mode grows or decays at a rate close to 0, so the threshold on a finite run
  moves the simulated limit a little below the linear one; on Example 7.3.1 the two
  agree to about 3 %, and 10 % (five times the 2 % bisection resolution) separates that
  from a wrong loop, whose limits differ by far more.

Synthesis

- ``CHAIN_RTOL``: a time derivative computed by the chain rule from a Design's
  compiled expressions is compared with the same quantity written by hand
  (thesis formulas with the errata corrected). Both are double-precision
  evaluations of the same mathematics through different expression trees of at
  most a few hundred operations; with gains up to 1e4 (Ex 6.3.1) cancellation
  costs a few digits, so the two agree to ~1e-12 relative to the size of the
  terms. 1e-9 relative to that size leaves a wide margin and still catches any
  wrong sign or factor (those are O(1) relative).
- ``LYAPUNOV_RTOL``: V' must be <= 0; it is compared with 0 relative to the
  size of its terms, with the same 1e-9.

Robots

- ``PIN_ATOL`` / ``PIN_RTOL``: our compiled recursive Newton-Euler code against
  Pinocchio's, both in double precision over a few hundred operations on
  O(1)-O(100) numbers: rounding is ~1e-13; 1e-9 leaves a wide margin and
  still catches any wrong frame, sign or parameter (errors of O(1e-3) or more).
- ``BASE_RTOL``: the base-parameter values carry the least-squares rounding of
  the regrouping coefficients (~1e-12 relative); 1e-8 relative to |tau|.
- ``FD_STEP`` / ``FD_ATOL``: central differences of M(q) with step 1e-5 have a
  truncation error ~h^2 |M'''| ~ 1e-10 and a rounding error ~eps |M| / h ~ 1e-10;
  1e-6 is far above both and far below the size of a wrong term.

Decentralized control

- ``RICCATI_RTOL``: SciPy's Schur-based ARE solver on 1x1 and 2x2 data is accurate to a few
  hundred ulps; 1e-10 relative is far above that and far below any design-relevant change.
- ``ODE_RTOL``: DOP853 at rtol 1e-9 / atol 1e-12 against a matrix exponential: ~100x the
  solver tolerance.
- ``ESTIMATE_RTOL``: the sampled-then-polished maximisation of a smooth ratio: Nelder-Mead
  with xatol 1e-10 reaches ~1e-9 relative; the limit at 0 is sampled at radius 1e-6 of the
  region, which costs ~1e-12 relative for analytic ratios.
- ``DRE_RTOL``: the backward DOP853 integration of the Riccati equation (rtol 1e-10) against
  the algebraic solution it must converge to: 1e-7 allows for the terminal transient after
  an extension of 10 s at alpha >= 0.5 (decays like exp(-2 alpha 10)).
"""

EIG_ATOL = 1e-9
NUMERIC_RTOL = 1e-9
ROUNDING_RTOL = 1e-12
ROUNDING_ATOL = 1e-12
CLOSED_FORM_FACTOR = 100.0
PINNED_REL = 1e-6
PINNED_ABS = 1e-9
PINNED_UNFINISHED_REL = 1e-2
KERNEL_RTOL = 1e-12
SCIPY_RTOL = 1e-10
SCIPY_KINK_RTOL = 1e-8
SCIPY_NFEV_SLACK = 12
BACKEND_RTOL = 1e-9
BATCH_ATOL = 1e-12
LINEARIZED_LIMIT_RTOL = 0.1
CHAIN_RTOL = 1e-9
LYAPUNOV_RTOL = 1e-9
PIN_ATOL = 1e-9
PIN_RTOL = 1e-9
BASE_RTOL = 1e-8
FD_STEP = 1e-5
FD_ATOL = 1e-6
RICCATI_RTOL = 1e-10
ODE_RTOL = 1e-7
ESTIMATE_RTOL = 1e-7
DRE_RTOL = 1e-7
