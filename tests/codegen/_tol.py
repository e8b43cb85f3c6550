"""Tolerances of the codegen and simulation tests, each with its reason.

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
"""

KERNEL_RTOL = 1e-12
SCIPY_RTOL = 1e-10
SCIPY_KINK_RTOL = 1e-8
SCIPY_NFEV_SLACK = 12
CLOSED_FORM_FACTOR = 100.0
BACKEND_RTOL = 1e-9
BATCH_ATOL = 1e-12
