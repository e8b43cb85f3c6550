"""The registry records of the six methods of Chapters 3-5 (and their public factories).

Every adaptive factory here is the method's function wrapped by
:func:`with_modifications`, so it takes the robust options ``projection=``,
``sigma=`` and ``dead_zone=`` (docs/robust.md), and by ``with_adaptation_gain``, so it
takes ``adaptation_gain=`` (W of ``phat' = W tau``, the same quantity for every method,
beside the thesis's ``Gamma``); the private modules keep the unwrapped functions. A
keyword added to a factory and not to its record fails a test
(tests/synthesis/test_registry.py compares the records with the signatures).
"""

from __future__ import annotations

from . import _augmented_error, _exact, _input_output, _mrac, _nonadaptive, _pole_placement
from ._adaptation import with_adaptation_gain
from ._registry import Method, MethodOption, register_method
from ._robust import MODIFICATION_OPTIONS, with_modifications

__all__ = ["augmented_error", "exact", "input_output", "mrac", "nonadaptive", "pole_placement"]

exact = _exact.exact
nonadaptive = _nonadaptive.nonadaptive
mrac = with_modifications(with_adaptation_gain(_mrac.mrac, "inverse"))
pole_placement = with_modifications(with_adaptation_gain(_pole_placement.pole_placement, "inverse"))
input_output = with_modifications(with_adaptation_gain(_input_output.input_output, "inverse"))
augmented_error = with_modifications(
    with_adaptation_gain(_augmented_error.augmented_error, "direct")
)

_GAINS = tuple(MethodOption(name=k, kind="gains") for k in ("poles", "coefficients", "gains"))
_ROBUST = tuple(MethodOption(name=k, kind="value") for k in MODIFICATION_OPTIONS)
_PHAT0 = MethodOption(name="phat0", kind="estimate")
_GAIN = MethodOption(name="adaptation_gain", kind="matrix")

for _record in (
    Method(
        name="exact",
        factory=exact,
        options=_GAINS,
        adaptive=False,
        summary="exact feedback linearization with the true parameters (3.3.3)",
    ),
    Method(
        name="nonadaptive",
        factory=nonadaptive,
        options=(
            *_GAINS,
            MethodOption(name="phat", kind="estimate", required="the fixed estimates"),
        ),
        adaptive=False,
        estimate="phat",
        summary="certainty equivalence with fixed estimates (3.3.11)",
    ),
    Method(
        name="mrac",
        factory=mrac,
        options=(
            *_GAINS,
            MethodOption(
                name="Gamma",
                kind="matrix",
                required="the adaptation law uses Gamma^-1",
                unless=("adaptation_gain",),
            ),
            _GAIN,
            MethodOption(name="P0", kind="matrix", required="P1(0) > 0: a number times I or n x n"),
            MethodOption(name="a0", kind="positive"),
            MethodOption(name="Q", kind="matrix"),
            _PHAT0,
            MethodOption(name="variant", kind="choice", choices=_mrac.VARIANTS),
            *_ROBUST,
        ),
        adaptive=True,
        estimate="phat0",
        metric="inverse",
        summary="Algorithm I, state-space MRAC (Theorems 3.4.1/3.4.2, 3.6.1, 3.7.1)",
    ),
    Method(
        name="pole_placement",
        factory=pole_placement,
        options=(
            *_GAINS,
            MethodOption(
                name="Gamma",
                kind="matrix",
                required="the adaptation law uses Gamma^-1",
                unless=("adaptation_gain",),
            ),
            _GAIN,
            MethodOption(name="Q2", kind="matrix"),
            _PHAT0,
            *_ROBUST,
        ),
        adaptive=True,
        estimate="phat0",
        metric="inverse",
        summary="Algorithm II, adaptive pole placement (section 4.2, Theorem 4.2.1)",
    ),
    Method(
        name="input_output",
        factory=input_output,
        options=(
            *_GAINS,
            MethodOption(name="Gamma", kind="matrix"),
            _GAIN,
            MethodOption(name="P0", kind="matrix"),
            MethodOption(name="a0", kind="positive"),
            _PHAT0,
            MethodOption(name="zero_dynamics_feedback", kind="value"),
            MethodOption(name="variant", kind="choice", choices=_input_output.VARIANTS),
            MethodOption(name="Q2", kind="matrix"),
            *_ROBUST,
        ),
        adaptive=True,
        estimate="phat0",
        metric="inverse",
        summary="Algorithm III, input-output adaptive control with zero dynamics (Ch. 5)",
    ),
    Method(
        name="augmented_error",
        factory=augmented_error,
        options=(
            *_GAINS,
            MethodOption(
                name="Gamma",
                kind="matrix",
                required="the adaptation law uses Gamma",
                unless=("adaptation_gain",),
            ),
            _GAIN,
            _PHAT0,
            MethodOption(name="filter_init", kind="value", run=True),
            *_ROBUST,
        ),
        adaptive=True,
        estimate="phat0",
        metric="direct",
        initial_state=_augmented_error.filter_initial_state,
        signals={"epsilon": _augmented_error.epsilon_signal, "xi": _augmented_error.xi_signal},
        summary="Algorithm IV, augmented-error adaptive control (sections 4.3-4.4)",
    ),
):
    register_method(_record)
