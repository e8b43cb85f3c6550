"""The method registry: one record per synthesis method, read by every layer that needs one.

A :class:`Method` says everything the rest of adaptrack needs to know about a method
without knowing the method: its factory ``Plant, options -> Design``, the options a
scenario's ``[[design]]`` table may give (with the kind of check each gets and whether
it is required), whether it adapts and which option holds the initial estimates, the
metric of its adaptation law (what projection, sigma-modification and dead zone act
in, docs/robust.md), the run options that set the initial controller state from
``x0`` and the reference, and the signals a run's saved states give.

The six methods of Chapters 3-5 are registered when :mod:`adaptrack.synthesis` is
imported. A later package (robot baselines, a new law) adds its own with
:func:`register_method`: one module with the factory, one call, and the scenario
files, ``adaptrack run`` and ``adaptrack compare`` accept it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._design import METRICS, Design
from ._options import SynthesisError

__all__ = [
    "OPTION_KINDS",
    "Method",
    "MethodOption",
    "method",
    "methods",
    "register_method",
]

#: how a scenario file's value of an option is checked before it reaches the factory:
#: ``gains`` (numbers, or one list per output; exactly one gain option per design),
#: ``matrix`` (a number or a square matrix), ``positive`` (a number > 0),
#: ``estimate`` (one number per parameter, or a list of such vectors: one run each),
#: ``choice`` (one of ``choices``), ``value`` (passed as written; the factory checks it)
OPTION_KINDS = ("gains", "matrix", "positive", "estimate", "choice", "value")

#: initial state of a run: ``(design, x0, reference, run_options) -> c0`` or None for the
#: Design's own ``controller_init``
InitialState = Callable[[Design, np.ndarray, Any, Mapping[str, Any]], np.ndarray | None]
#: a signal derived from a run: ``(c, e, q) -> array (n_times, width)`` or None when the
#: saved states do not have its layout
Signal = Callable[[np.ndarray, np.ndarray, int], np.ndarray | None]


@dataclass(frozen=True, kw_only=True)
class MethodOption:
    """One option a method takes, and how a scenario file's value of it is checked.

    Parameters
    ----------
    name
        The keyword of the factory (and key of a ``[[design]]`` table).
    kind
        One of :data:`OPTION_KINDS`.
    required
        Why the option is required (non-empty: a design without it is refused
        when the scenario file is read, with this reason); empty when optional.
    choices
        The allowed values of a ``choice`` option.
    unless
        Options that stand in for this one: a required option is not required when one
        of them is given (``Gamma`` unless ``adaptation_gain``).
    run
        True for an option of the run, not of the factory (``filter_init``): it is
        given to the method's ``initial_state``, never to the factory.

    Examples
    --------
    >>> MethodOption(name="Gamma", kind="matrix", required="the law uses Gamma^-1").name
    'Gamma'
    """

    name: str
    kind: str
    required: str = ""
    choices: tuple[str, ...] = ()
    unless: tuple[str, ...] = ()
    run: bool = False

    def __post_init__(self) -> None:
        if self.kind not in OPTION_KINDS:
            raise SynthesisError(
                f"option {self.name!r}: kind must be one of {', '.join(OPTION_KINDS)}; "
                f"got {self.kind!r}"
            )
        if (self.kind == "choice") != bool(self.choices):
            raise SynthesisError(
                f"option {self.name!r}: a 'choice' option needs choices, and only it has them"
            )


@dataclass(frozen=True, kw_only=True)
class Method:
    """Everything adaptrack needs to know about one synthesis method.

    Parameters
    ----------
    name
        The method's name (``Design.method`` of its Designs, ``method = ...`` in a
        scenario file).
    factory
        ``factory(plant, analysis=None, **options) -> Design``.
    options
        The options it takes (:class:`MethodOption`), in documentation order;
        ``analysis`` is implied.
    adaptive
        True when its Designs adapt estimates (claims select them as "all-adaptive").
    estimate
        The option holding the estimates (``"phat0"``: initial values of an adaptive
        law; ``"phat"``: the fixed estimates of certainty equivalence), or None.
    metric
        The metric of the adaptation law (a key of ``METRICS``: ``"inverse"``,
        W = Gamma^-1; ``"direct"``, W = Gamma), or None for a method that does not adapt.
        Its Designs carry the same in ``Design.adaptation``.
    initial_state
        ``(design, x0, reference, run_options) -> c0`` for a method whose initial
        controller state depends on the run (None: ``design.controller_init``).
    signals
        Signals derived from a run's saved states, by name (``run_signal`` of the
        scenarios): ``(c, e, q) -> (n_times, width)`` array, or None when the layout
        does not match.
    summary
        One line: the thesis's name of the method and its equations.

    Examples
    --------
    >>> import adaptrack.synthesis as syn
    >>> m = syn.method("mrac")
    >>> m.adaptive, m.estimate, m.metric, [o.name for o in m.options if o.required]
    (True, 'phat0', 'inverse', ['Gamma', 'P0'])
    """

    name: str
    factory: Callable[..., Design]
    options: tuple[MethodOption, ...]
    adaptive: bool
    estimate: str | None = None
    metric: str | None = None
    initial_state: InitialState | None = field(default=None, compare=False)
    signals: Mapping[str, Signal] = field(default_factory=dict, compare=False)
    summary: str = ""

    def __post_init__(self) -> None:
        problems = []
        names = [o.name for o in self.options]
        if len(set(names)) != len(names):
            problems.append(f"options are listed twice: {sorted(names)}")
        if self.estimate is not None and self.estimate not in names:
            problems.append(f"estimate {self.estimate!r} is not one of its options {names}")
        if self.adaptive != (self.metric is not None):
            problems.append("an adaptive method needs a metric, and only it has one")
        if self.metric is not None and self.metric not in METRICS:
            problems.append(f"metric must be one of {', '.join(METRICS)}; got {self.metric!r}")
        if not callable(self.factory):
            problems.append(f"factory must be callable; got {self.factory!r}")
        if problems:
            raise SynthesisError(f"method {self.name!r}: " + "; ".join(problems))

    @property
    def option_names(self) -> tuple[str, ...]:
        """The names of every option, factory and run options alike."""
        return tuple(o.name for o in self.options)

    def option(self, name: str) -> MethodOption | None:
        """The option called ``name``, or None.

        Parameters
        ----------
        name
            An option name.

        Examples
        --------
        >>> import adaptrack.synthesis as syn
        >>> syn.method("input_output").option("variant").choices
        ('A', 'B')
        """
        return next((o for o in self.options if o.name == name), None)

    def synthesize(self, plant: Any, *, analysis: Any = None, **options: Any) -> Design:
        """Call the factory with the factory's options (run options are left out).

        Parameters
        ----------
        plant
            The plant to design for.
        analysis
            ``analyze(plant)`` if already computed.
        **options
            The design's options; those marked ``run`` are dropped here.

        Returns
        -------
        Design
        """
        run = {o.name for o in self.options if o.run}
        given = {k: v for k, v in options.items() if k not in run}
        return self.factory(plant, analysis=analysis, **given)

    def initial(
        self, design: Design, x0: np.ndarray, reference: Any, run_options: Mapping[str, Any]
    ) -> np.ndarray | None:
        """The run's initial controller state, or None for ``design.controller_init``.

        Parameters
        ----------
        design
            A Design of this method.
        x0
            The run's initial plant state.
        reference
            The run's reference.
        run_options
            The design's options (only the ``run`` ones are read).

        Returns
        -------
        numpy.ndarray or None
        """
        if self.initial_state is None:
            return None
        run = {o.name: run_options[o.name] for o in self.options if o.run and o.name in run_options}
        return self.initial_state(design, x0, reference, run)


_REGISTRY: dict[str, Method] = {}


def register_method(record: Method, *, replace: bool = False) -> Method:
    """Add a method to the registry (the extension hook for new controllers).

    Parameters
    ----------
    record
        The method's :class:`Method` record.
    replace
        Allow replacing a registered method of the same name (default: refused).

    Returns
    -------
    Method
        ``record``.

    Raises
    ------
    SynthesisError
        A method of that name is registered and ``replace`` is False.

    Examples
    --------
    A new method is a :class:`Method` record around its factory (tests/synthesis/
    test_registry.py registers one and runs it from a scenario file); registering the
    same record again is a no-op:

    >>> import adaptrack.synthesis as syn
    >>> syn.register_method(syn.method("exact")).name
    'exact'
    """
    if not isinstance(record, Method):
        raise SynthesisError(f"register_method needs a Method; got {type(record).__name__}")
    if record.name in _REGISTRY and not replace and _REGISTRY[record.name] != record:
        raise SynthesisError(
            f"a method named {record.name!r} is already registered; choose another name "
            "or pass replace=True"
        )
    _REGISTRY[record.name] = record
    return record


def method(name: str) -> Method:
    """The registered method called ``name``.

    Parameters
    ----------
    name
        A method name (``Design.method``).

    Returns
    -------
    Method

    Raises
    ------
    SynthesisError
        No method has that name (the message lists the registered ones).

    Examples
    --------
    >>> import adaptrack.synthesis as syn
    >>> syn.method("augmented_error").metric
    'direct'
    """
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise SynthesisError(
            f"unknown method {name!r} (registered: {', '.join(_REGISTRY)})"
        ) from None


def methods() -> tuple[str, ...]:
    """The names of every registered method, in registration order.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> import adaptrack.synthesis as syn
    >>> syn.methods()[:6]
    ('exact', 'nonadaptive', 'mrac', 'pole_placement', 'input_output', 'augmented_error')
    """
    return tuple(_REGISTRY)
