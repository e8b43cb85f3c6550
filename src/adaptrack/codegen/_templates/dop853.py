"""The closed-loop step loop's DOP853: Dormand-Prince 8(5,3) with SciPy's step control.

The functions of ``steps.py`` that do not depend on the method (the events, the
initial step, the run loop, the grid fill, the error norm, the batch) are reused:
the generated modules hold copies of those that call a method's function or read
its constants, with the method names mapped to the ones below
(``adaptrack.codegen._engine.DOP853_NAMES``). What is here is what differs from
RK45, each as ``scipy.integrate.DOP853`` computes it: the 12-stage step
(``rk_step``), the error estimates E5 and E3 (combined by ``_error_norm`` as
``DOP853._estimate_error_norm``), the error exponent -1/8, and the 7th-order dense
output (three more stages, ``DOP853._dense_output_impl`` and ``Dop853DenseOutput``)
on the grid points of a step.
"""

import numpy as np

from ._provided import _ijit

# ---- generated module text below ----
# ---------------------------------------------------------------------------
# DOP853: the tableau of scipy.integrate._ivp.dop853_coefficients (Hairer's
# DOP853): stages 0-11 make the step, 12 is f at the new point, 13-15 the dense
# output's extra stages.
# ---------------------------------------------------------------------------
_D8_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [
            0.05260015195876773,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.0197250569845379,
            0.0591751709536137,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.02958758547680685,
            0.0,
            0.08876275643042054,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.2413651341592667,
            0.0,
            -0.8845494793282861,
            0.924834003261792,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.037037037037037035,
            0.0,
            0.0,
            0.17082860872947386,
            0.12546768756682242,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.037109375,
            0.0,
            0.0,
            0.17025221101954405,
            0.06021653898045596,
            -0.017578125,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.03709200011850479,
            0.0,
            0.0,
            0.17038392571223998,
            0.10726203044637328,
            -0.015319437748624402,
            0.008273789163814023,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.6241109587160757,
            0.0,
            0.0,
            -3.3608926294469414,
            -0.868219346841726,
            27.59209969944671,
            20.154067550477894,
            -43.48988418106996,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.47766253643826434,
            0.0,
            0.0,
            -2.4881146199716677,
            -0.590290826836843,
            21.230051448181193,
            15.279233632882423,
            -33.28821096898486,
            -0.020331201708508627,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            -0.9371424300859873,
            0.0,
            0.0,
            5.186372428844064,
            1.0914373489967295,
            -8.149787010746927,
            -18.52006565999696,
            22.739487099350505,
            2.4936055526796523,
            -3.0467644718982196,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            2.273310147516538,
            0.0,
            0.0,
            -10.53449546673725,
            -2.0008720582248625,
            -17.9589318631188,
            27.94888452941996,
            -2.8589982771350235,
            -8.87285693353063,
            12.360567175794303,
            0.6433927460157636,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.054293734116568765,
            0.0,
            0.0,
            0.0,
            0.0,
            4.450312892752409,
            1.8915178993145003,
            -5.801203960010585,
            0.3111643669578199,
            -0.1521609496625161,
            0.20136540080403034,
            0.04471061572777259,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.056167502283047954,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.25350021021662483,
            -0.2462390374708025,
            -0.12419142326381637,
            0.15329179827876568,
            0.00820105229563469,
            0.007567897660545699,
            -0.008298,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.03183464816350214,
            0.0,
            0.0,
            0.0,
            0.0,
            0.028300909672366776,
            0.053541988307438566,
            -0.05492374857139099,
            0.0,
            0.0,
            -0.00010834732869724932,
            0.0003825710908356584,
            -0.00034046500868740456,
            0.1413124436746325,
            0.0,
            0.0,
        ],
        [
            -0.42889630158379194,
            0.0,
            0.0,
            0.0,
            0.0,
            -4.697621415361164,
            7.683421196062599,
            4.06898981839711,
            0.3567271874552811,
            0.0,
            0.0,
            0.0,
            -0.0013990241651590145,
            2.9475147891527724,
            -9.15095847217987,
            0.0,
        ],
    ]
)
_D8_B = np.array(
    [
        0.054293734116568765,
        0.0,
        0.0,
        0.0,
        0.0,
        4.450312892752409,
        1.8915178993145003,
        -5.801203960010585,
        0.3111643669578199,
        -0.1521609496625161,
        0.20136540080403034,
        0.04471061572777259,
    ]
)
_D8_C = np.array(
    [
        0.0,
        0.05260015195876773,
        0.0789002279381516,
        0.1183503419072274,
        0.2816496580927726,
        0.3333333333333333,
        0.25,
        0.3076923076923077,
        0.6512820512820513,
        0.6,
        0.8571428571428571,
        1.0,
        1.0,
        0.1,
        0.2,
        0.7777777777777778,
    ]
)
_D8_E3 = np.array(
    [
        -0.18980075407240762,
        0.0,
        0.0,
        0.0,
        0.0,
        4.450312892752409,
        1.8915178993145003,
        -5.801203960010585,
        -0.4226823213237919,
        -0.1521609496625161,
        0.20136540080403034,
        0.02265179219836082,
        0.0,
    ]
)
_D8_E5 = np.array(
    [
        0.01312004499419488,
        0.0,
        0.0,
        0.0,
        0.0,
        -1.2251564463762044,
        -0.4957589496572502,
        1.6643771824549864,
        -0.35032884874997366,
        0.3341791187130175,
        0.08192320648511571,
        -0.022355307863886294,
        0.0,
    ]
)
_D8_D = np.array(
    [
        [
            -8.428938276109013,
            0.0,
            0.0,
            0.0,
            0.0,
            0.5667149535193777,
            -3.0689499459498917,
            2.38466765651207,
            2.117034582445028,
            -0.871391583777973,
            2.2404374302607883,
            0.6315787787694688,
            -0.08899033645133331,
            18.148505520854727,
            -9.194632392478356,
            -4.436036387594894,
        ],
        [
            10.427508642579134,
            0.0,
            0.0,
            0.0,
            0.0,
            242.28349177525817,
            165.20045171727028,
            -374.5467547226902,
            -22.113666853125306,
            7.733432668472264,
            -30.674084731089398,
            -9.332130526430229,
            15.697238121770845,
            -31.139403219565178,
            -9.35292435884448,
            35.81684148639408,
        ],
        [
            19.985053242002433,
            0.0,
            0.0,
            0.0,
            0.0,
            -387.0373087493518,
            -189.17813819516758,
            527.8081592054236,
            -11.57390253995963,
            6.8812326946963,
            -1.0006050966910838,
            0.7777137798053443,
            -2.778205752353508,
            -60.19669523126412,
            84.32040550667716,
            11.99229113618279,
        ],
        [
            -25.69393346270375,
            0.0,
            0.0,
            0.0,
            0.0,
            -154.18974869023643,
            -231.5293791760455,
            357.6391179106141,
            93.40532418362432,
            -37.45832313645163,
            104.0996495089623,
            29.8402934266605,
            -43.53345659001114,
            96.32455395918828,
            -39.17726167561544,
            -149.72683625798564,
        ],
    ]
)
_D8_N_STAGES = 12
_D8_ROWS = 16  # rows of K: the stages, f(t_new), the three extra stages
_D8_LAST = 12  # the row of f(t_new, y_new), the next step's K_0
_D8_DENSE = 7  # rows of the interpolant F (INTERPOLATOR_POWER)
_D8_STAGE_EVALS = 12  # rhs evaluations of one step attempt
_D8_DENSE_EVALS = 3  # the extra stages of the dense output of a step with grid points
_D8_ERROR_EXPONENT = -1.0 / 8.0  # -1 / (error estimator order 7 + 1)
_D8_INITIAL_EXPONENT = 1.0 / 8.0  # select_initial_step for error estimator order 7
# _error_norm's estimates: E5 and E3 on rows 0-12 of K, combined
_D8_ERROR_ROWS = 13
_D8_TWO_ESTIMATES = True


@_ijit
def _stage_sum_d8(K, s, n, dy):
    """dy = sum_{q < s} A[s, q] K_q (zero entries of the tableau skipped)."""
    a0 = _D8_A[s, 0]
    for i in range(n):
        dy[i] = K[i] * a0
    for q in range(1, s):
        a = _D8_A[s, q]
        if a != 0.0:
            for i in range(n):
                dy[i] += K[q * n + i] * a


@_ijit
def _rk_step_d8(rhs, t, h, y, K, y_stage, y_new, p, d, hold, u_held, u_min, u_max, wk):
    """One DOP853 step as scipy.integrate._ivp.rk.rk_step (K_0 = f(t, y) given).

    K is flat, stage q in K[q n:(q + 1) n]; y_new serves as the stage sums'
    scratch until it takes y + h sum_q B_q K_q; K_12 = f(t + h, y_new).
    """
    n = y.shape[0]
    for s in range(1, _D8_N_STAGES):
        _stage_sum_d8(K, s, n, y_new)
        for i in range(n):
            y_stage[i] = y[i] + y_new[i] * h
        rhs(t + _D8_C[s] * h, y_stage, p, d, hold, u_held, u_min, u_max, wk, K, s * n)
    for i in range(n):
        y_new[i] = K[i] * _D8_B[0]
    for q in range(1, _D8_N_STAGES):
        b = _D8_B[q]
        if b != 0.0:
            for i in range(n):
                y_new[i] += K[q * n + i] * b
    for i in range(n):
        y_new[i] = y[i] + h * y_new[i]
    rhs(t + h, y_new, p, d, hold, u_held, u_min, u_max, wk, K, _D8_LAST * n)


@_ijit
def _dense_coefficients_d8(
    rhs, t_old, h, y, y_new, y_stage, K, Q, p, d, hold, u_held, u_min, u_max, wk, xd
):
    """DOP853's dense output of the step from t_old: three more stages, then Q = F (n x 7).

    As DOP853._dense_output_impl; xd is scratch for the stage sums and D K.
    """
    n = y.shape[0]
    for s in range(_D8_LAST + 1, _D8_ROWS):
        _stage_sum_d8(K, s, n, xd)
        for i in range(n):
            y_stage[i] = y[i] + xd[i] * h
        rhs(t_old + _D8_C[s] * h, y_stage, p, d, hold, u_held, u_min, u_max, wk, K, s * n)
    for i in range(n):
        dy = y_new[i] - y[i]
        f_old = K[i]
        Q[i, 0] = dy
        Q[i, 1] = h * f_old - dy
        Q[i, 2] = 2 * dy - h * (K[_D8_LAST * n + i] + f_old)
    # rows 3-6: h D K, formed stage by stage into xd (the loops over i vectorise; the
    # zero columns of D skipped), each state's terms in the order of q as before
    for r in range(4):
        for i in range(n):
            xd[i] = 0.0
        for q in range(_D8_ROWS):
            c = _D8_D[r, q]
            if c != 0.0:
                for i in range(n):
                    xd[i] += c * K[q * n + i]
        for i in range(n):
            Q[i, 3 + r] = h * xd[i]


@_ijit
def _dense_state_d8(Q, h, x, y, xd):
    """DOP853's dense state at x = (t - t_old) / h (Dop853DenseOutput: F reversed, x, 1 - x)."""
    for i in range(y.shape[0]):
        v = 0.0
        for m in range(_D8_DENSE):
            v += Q[i, _D8_DENSE - 1 - m]
            if m % 2 == 0:
                v *= x
            else:
                v *= 1 - x
        xd[i] = v + y[i]
