"""``progress=True``: a tqdm bar for :func:`simulate` and :func:`simulate_batch`.

The simulators take a hook ``progress(fraction) -> bool | None`` (``_interrupt``);
:func:`with_progress_bar` lets them take ``progress=True`` as well, which draws a
bar of the share of the work done: in a notebook (an IPython kernel) the
``tqdm.auto`` widget, on a terminal the text bar on stderr, and nothing when
stderr is neither (a pipe, a log file, CI), so scripts and tests stay quiet.
``progress=False`` is no bar and no hook. A callable goes through unchanged.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import ParamSpec, TypeVar, cast

from ._interrupt import ProgressHook, check_progress

__all__ = ["ProgressBar", "hook_of", "with_progress_bar"]

_P = ParamSpec("_P")
_R = TypeVar("_R")

#: the bar counts percent of the work (a batch's share is the mean over its runs)
_TOTAL = 100.0


def _in_notebook() -> bool:
    """Whether this process is an IPython kernel (Jupyter), without importing IPython."""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    shell = getattr(ipython, "get_ipython", lambda: None)()
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


class ProgressBar:
    """A tqdm bar fed by the simulators' progress hook (``hook(fraction)``).

    Parameters
    ----------
    label
        The bar's description (the function that runs).

    Examples
    --------
    >>> bar = ProgressBar("simulate")   # doctest output is not a terminal: silent
    >>> bar.hook(0.25)
    >>> bar.done
    25.0
    >>> bar.finish()
    >>> bar.done
    100.0
    >>> bar.close()
    """

    def __init__(self, label: str) -> None:
        #: percent of the work done (a disabled tqdm bar does not count)
        self.done = 0.0
        if _in_notebook():
            from tqdm.auto import tqdm

            self.bar = tqdm(total=_TOTAL, desc=label, unit="%")
        else:
            from tqdm import tqdm

            disable = not sys.stderr.isatty()
            self.bar = tqdm(
                total=_TOTAL,
                desc=label,
                unit="%",
                file=sys.stderr,
                disable=disable,
                bar_format="{l_bar}{bar}| [{elapsed}<{remaining}]",
            )

    def hook(self, fraction: float) -> None:
        """Move the bar to ``fraction`` of the work; returns None (never stops the run)."""
        step = _TOTAL * min(max(fraction, 0.0), 1.0) - self.done
        if step > 0:
            self.done += step
            self.bar.update(step)

    def finish(self) -> None:
        """The call returned: all its work is done (a run that stopped early ended too)."""
        self.hook(1.0)

    def close(self) -> None:
        """Release the bar (left where it was when the call raised)."""
        self.bar.close()


def with_progress_bar(function: Callable[_P, _R]) -> Callable[_P, _R]:
    """Let ``function(..., progress=True/False)`` stand for a bar or no hook.

    Parameters
    ----------
    function
        :func:`simulate` or :func:`simulate_batch`: it takes ``progress=`` as a hook
        or None, and the wrapper passes it :meth:`ProgressBar.hook` for True and None
        for False; any other value goes through unchanged (and is checked there).
    """

    @functools.wraps(function)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        progress = kwargs.get("progress")
        if not isinstance(progress, bool):
            return function(*args, **kwargs)
        if not progress:
            kwargs["progress"] = None
            return function(*args, **kwargs)
        bar = ProgressBar(function.__name__)
        kwargs["progress"] = bar.hook
        try:
            result = function(*args, **kwargs)
            bar.finish()
            return result
        finally:
            bar.close()

    return wrapper


def hook_of(progress: ProgressHook | bool | None) -> ProgressHook | None:
    """The hook a simulator's ``progress`` is, once :func:`with_progress_bar` has run.

    The wrapper has replaced a bool by a hook or None; anything else that is not
    callable is refused here with one line (``check_progress``).
    """
    check_progress(progress)
    return cast("ProgressHook | None", progress)
