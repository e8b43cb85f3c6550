"""Tolerances of the robot tests, with the reason for each value.

- ``PIN_ATOL`` / ``PIN_RTOL``: our compiled recursive Newton-Euler code against
  Pinocchio's, both in double precision over a few hundred operations on
  O(1)-O(100) numbers: rounding is ~1e-13; 1e-9 leaves a wide margin and
  still catches any wrong frame, sign or parameter (errors of O(1e-3) or more).
- ``BASE_RTOL``: the base-parameter values carry the least-squares rounding of
  the regrouping coefficients (~1e-12 relative); 1e-8 relative to |tau|.
- ``FD_STEP`` / ``FD_ATOL``: central differences of M(q) with step 1e-5 have a
  truncation error ~h^2 |M'''| ~ 1e-10 and a rounding error ~eps |M| / h ~ 1e-10;
  1e-6 is far above both and far below the size of a wrong term.
"""

PIN_ATOL = 1e-9
PIN_RTOL = 1e-9
BASE_RTOL = 1e-8
FD_STEP = 1e-5
FD_ATOL = 1e-6
