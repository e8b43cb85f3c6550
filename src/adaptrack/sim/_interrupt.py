"""Compiled runs that Ctrl-C and a progress hook can stop (:func:`run_interruptible`).

The compiled step loop releases the GIL but never returns to the interpreter, so
a Ctrl-C arriving while the main thread runs it would be seen only at its end
(``t_final = 1e12`` never ends). Instead the main thread hands the call to one
persistent worker thread and waits on it in short slices, where Python delivers
KeyboardInterrupt. The loop shares two slots of its ``aux`` array with the caller:
before each step it writes the time reached (``AUX_T_NOW``) and stops with
``Status.INTERRUPTED`` when ``AUX_CANCEL`` is non-zero, which the waiting thread
sets on Ctrl-C or when the progress hook returns True. The hand-over costs ~30-40 us
of CPU per call, and more wall time where the cores are busy (waking the worker; one
run of Ex 6.3.1: ~2 ms).

A compiled run in the main thread without a hook needs no hand-over: it runs in the
main thread itself while a watcher thread waits on the signal wake-up socket
(``signal.set_wakeup_fd``), to which Python's C-level handler writes each signal's
number as it arrives (``_thread.interrupt_main`` too); the watcher sets the cancel
slot. Python's own handlers run only when the loop has returned: the SIGINT handler is
swapped for one that records the signal during the call, and the original is called
afterwards, so its KeyboardInterrupt arrives where the partial run is kept. A signal
whose handler does not raise (or a SIGINT handler that does not) has stopped the run
for nothing: it is run again from its start through the worker, which gives the same
numbers (the loop is deterministic).
"""

from __future__ import annotations

import os
import signal
import socket
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any

import numpy as np

from ._options import SimulationError

__all__ = [
    "AUX_SIZE",
    "ProgressHook",
    "SimulationInterrupted",
    "check_progress",
    "run_interruptible",
]

# the slots of the step loop's aux array (adaptrack/codegen/_templates/steps.py)
_AUX_CANCEL, _AUX_T_NOW = 4, 5
#: length of the aux array a run gets: the reason slots, the two shared ones, and padding
#: to 64 bytes (the loop writes its row at every step; a batch's rows then do not share
#: cache lines between threads)
AUX_SIZE = 8
#: seconds between two looks at a run in progress (progress hook, Ctrl-C)
POLL_INTERVAL = 0.1

#: ``progress(fraction) -> bool | None``: called about every POLL_INTERVAL seconds
ProgressHook = Callable[[float], Any]

# the worker thread and the signal watcher, each one per process id: a child forked after
# a run inherits them but not their threads, and would wait forever on them
_PER_PROCESS: dict[str, tuple[int, Any]] = {}
_PER_PROCESS_LOCK = threading.Lock()


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a run; ``trajectories`` holds what was computed (``Status.INTERRUPTED``).

    A KeyboardInterrupt, so a script or the command line stops as on any Ctrl-C;
    catch it to keep the partial runs: one Trajectory for :func:`simulate`, every
    run of the batch for :func:`simulate_batch` (finished runs keep their status).
    """

    def __init__(self, message: str, trajectories: list[Any]):
        super().__init__(message)
        self.trajectories = trajectories


def check_progress(progress: Any) -> None:
    """Refuse a ``progress`` that is neither None nor callable (one line)."""
    if progress is not None and not callable(progress):
        raise SimulationError(
            "progress must be a callable progress(fraction) -> bool or None (True stops "
            f"the run); got {type(progress).__name__}"
        )


def _per_process(name: str, make: Callable[[], Any]) -> Any:
    """The object ``name`` of this process, made by ``make()`` on first use."""
    pid = os.getpid()
    hit = _PER_PROCESS.get(name)
    if hit is None or hit[0] != pid:
        with _PER_PROCESS_LOCK:
            hit = _PER_PROCESS.get(name)
            if hit is None or hit[0] != pid:
                hit = (pid, make())
                _PER_PROCESS[name] = hit
    return hit[1]


def _pool() -> ThreadPoolExecutor:
    return _per_process(  # type: ignore[no-any-return]
        "pool", lambda: ThreadPoolExecutor(max_workers=1, thread_name_prefix="adaptrack-run")
    )


class _Watcher:
    """A thread that sets the cancel slot of the run in progress when a signal arrives."""

    def __init__(self) -> None:
        self.receiver, self.sender = socket.socketpair()
        self.sender.setblocking(False)  # set_wakeup_fd requires it
        self.aux: np.ndarray | None = None
        self.hit = False
        threading.Thread(target=self._watch, name="adaptrack-signals", daemon=True).start()

    def _watch(self) -> None:
        while self.receiver.recv(64):
            aux = self.aux
            if aux is not None:
                self.hit = True
                aux[..., _AUX_CANCEL] = 1.0


def _watcher() -> _Watcher:
    return _per_process("watcher", _Watcher)  # type: ignore[no-any-return]


def _run_direct(call: Callable[[], Any], aux: np.ndarray) -> tuple[Any, bool] | None:
    """``call()`` in this (main) thread, stopped through the watcher; None: use the worker."""
    watcher = _watcher()
    previous = signal.set_wakeup_fd(watcher.sender.fileno(), warn_on_full_buffer=False)
    if previous != -1:  # in use (an event loop's): give it back and take the worker path
        signal.set_wakeup_fd(previous, warn_on_full_buffer=False)
        return None
    handler = signal.getsignal(signal.SIGINT)
    caught: list[Any] = []
    if callable(handler):
        signal.signal(signal.SIGINT, lambda signum, frame: caught.append(frame))
    start = aux.copy()
    watcher.hit = False
    watcher.aux = aux
    try:
        result = call()
    finally:
        watcher.aux = None
        signal.set_wakeup_fd(-1)
        if callable(handler):
            signal.signal(signal.SIGINT, handler)
    if caught and callable(handler):
        try:
            handler(signal.SIGINT, caught[0])
        except KeyboardInterrupt:
            return result, True
    if watcher.hit:
        aux[...] = start
        return None
    return result, False


def _fraction(aux: np.ndarray, t_final: float) -> float:
    """Share of [0, t_final] covered, averaged over the runs of a batch."""
    reached = np.clip(np.atleast_2d(aux)[:, _AUX_T_NOW] / t_final, 0.0, 1.0)
    return float(np.mean(reached))


def run_interruptible(
    call: Callable[[], Any],
    aux: np.ndarray,
    t_final: float,
    progress: ProgressHook | None,
    *,
    compiled: bool = False,
) -> tuple[Any, bool]:
    """``call()`` stoppable by Ctrl-C and ``progress``: (its result, whether Ctrl-C stopped it).

    Parameters
    ----------
    call
        The compiled run (it releases the GIL), reading ``aux`` (one run's, or the
        (N, AUX_SIZE) block of a batch).
    aux
        The run's aux array, whose shared slots this thread writes and reads.
    t_final
        End of the span (for the progress fraction).
    progress
        Called with the fraction done about every :data:`POLL_INTERVAL` seconds
        (never for a run that ends before); True stops the run.
    compiled
        True when ``call`` is compiled code that releases the GIL and reads the
        cancel slot: without a hook it then runs in the main thread itself (no
        hand-over to the worker), stopped on Ctrl-C through the signal watcher.

    Notes
    -----
    Outside the main thread (where no KeyboardInterrupt arrives) and without a
    hook the call runs directly, so threads of a caller's pool do not queue on
    the one worker.
    """
    if progress is None and threading.current_thread() is not threading.main_thread():
        return call(), False
    if compiled and progress is None:
        done = _run_direct(call, aux)
        if done is not None:
            return done
    future: Future = _pool().submit(call)
    interrupted = False
    try:
        while True:
            try:
                return future.result(POLL_INTERVAL), interrupted
            except FutureTimeout:
                pass
            if progress is not None and not interrupted and progress(_fraction(aux, t_final)):
                aux[..., _AUX_CANCEL] = 1.0
    except KeyboardInterrupt:
        aux[..., _AUX_CANCEL] = 1.0
        interrupted = True
    except BaseException:  # the hook failed: stop the run too, then report it
        aux[..., _AUX_CANCEL] = 1.0
        raise
    # the loop stops at its next step: wait for it, so its arrays are complete (a
    # second Ctrl-C here leaves it to finish on its own)
    return future.result(), interrupted
