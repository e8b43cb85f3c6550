"""Tolerances of the decentralized tests, with the reason for each value.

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

RICCATI_RTOL = 1e-10
ODE_RTOL = 1e-7
ESTIMATE_RTOL = 1e-7
DRE_RTOL = 1e-7
