"""The compiled ``tau`` and regressor take any vector-like arguments: float64 vectors go
straight to the kernel (its signature and length checks refuse anything else), every
other form is converted first, with the same numbers as the result, and a wrong length
is the one-line error it always was."""

from __future__ import annotations

import numpy as np
import pytest

from adaptrack import ProblemsError
from adaptrack.robots import load_robot


@pytest.fixture(scope="module")
def dyn():
    # the default kernel cache: the other robot tests compile the same kernels
    return load_robot("arm2_ex6_4_1").compile()


def _forms(v: np.ndarray) -> dict[str, object]:
    ro = v.copy()
    ro.flags.writeable = False
    strided = np.zeros(2 * v.size)
    strided[::2] = v
    return {
        "array": v,
        "list": v.tolist(),
        "tuple": tuple(v.tolist()),
        "read-only": ro,
        "strided": strided[::2],
        "float32": v.astype(np.float32),
        "column": v.reshape(-1, 1)[:, 0],
    }


# method -> (kernel, number of vector arguments, whether the method returns column 0)
_METHODS = {
    "tau": ("tau", 3, True),
    "regressor": ("Y", 3, False),
    "mass_matrix": ("M", 1, False),
    "coriolis": ("Cqd", 2, True),
    "coriolis_matrix": ("C", 2, False),
    "gravity": ("g", 1, True),
    "standard_regressor": ("Y_standard", 3, False),
    "slotine_li_regressor": ("Y_slotine_li", 4, False),
    "mass_matrix_derivative": ("Mdot", 2, False),
}


@pytest.mark.parametrize("method", sorted(_METHODS))
def test_every_vector_form_gives_the_numbers_of_float64_arrays(dyn, method):
    name, count, column = _METHODS[method]
    rng = np.random.default_rng(11)
    first, *rest = rng.standard_normal((count, 2))
    fn, kernel = getattr(dyn, method), dyn.kernel(name)
    for label, form in _forms(first).items():
        want = kernel(np.array(form, dtype=np.float64), *rest)  # a fresh C vector
        got = fn(form, *rest)
        assert np.array_equal(got, want[:, 0] if column else want), label


def test_tau_is_m_qdd_plus_c_qd_plus_g(dyn):
    q, qd, qdd = np.random.default_rng(12).standard_normal((3, 2))
    tau = dyn.mass_matrix(q) @ qdd + dyn.coriolis(q, qd) + dyn.gravity(q)  # rounding only
    np.testing.assert_allclose(dyn.tau(q, qd, qdd), tau, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dyn.regressor(q, qd, qdd) @ dyn.theta, tau, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("method", sorted(_METHODS))
@pytest.mark.parametrize("bad", [np.zeros(3), [0.1], np.zeros((2, 2))])
def test_a_wrong_length_is_a_one_line_error(dyn, method, bad):
    count = _METHODS[method][1]
    fn = getattr(dyn, method)
    fn(*np.zeros((count, 2)))  # the kernel is compiled: the direct path
    args = [np.zeros(2)] * count
    args[-1] = bad
    what = {1: "q", 2: "qd", 3: "qdd", 4: "qr''"}[count]
    with pytest.raises(ProblemsError, match=rf"{what} must be a vector of 2 numbers; got shape"):
        fn(*args)


def test_the_kernel_itself_refuses_other_types_and_lengths(dyn):
    kernel = dyn.kernel("tau")
    z = np.zeros(2)
    with pytest.raises(TypeError):
        kernel([0.0, 0.0], z, z)
    with pytest.raises(TypeError):
        kernel(np.zeros(2, dtype=np.int64), z, z)
    with pytest.raises(ValueError, match="qdd must have 2 entries"):
        kernel(z, z, np.zeros(5))
    assert len(kernel.signatures) == 1  # no second specialisation was compiled
