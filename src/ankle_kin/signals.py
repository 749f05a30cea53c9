"""The signal policy: what SIGTERM and Ctrl-C do to a run, in one place (light: the command line installs it
before its own imports).

- :class:`terminate_as_interrupt`: SIGTERM raised like Ctrl-C (as :class:`Terminated`), so that staged outputs
  are removed; on the command line, for its whole run, and each signal acts once;
- :func:`hold_signals` / :func:`release_signals`: both held back while an output set is being committed.
"""

from __future__ import annotations

import os
import signal
import sys


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived while outputs were staged: raised like Ctrl-C, so that the staged files are removed
    (the default action would kill the process and leave them)."""


class terminate_as_interrupt:
    """While active, SIGTERM raises :class:`Terminated` (once: a second SIGTERM during the cleanup is ignored);
    with ``sigint``, Ctrl-C raises KeyboardInterrupt likewise once, and after either signal both are ignored,
    so that a second one cannot cut the cleanup short (what the command line does, from its start).
    Only in the main thread of a process that is not a worker of a pool (a batch's workers keep the default
    action, so that a batch stopped with SIGTERM stops, and one killed worker is one failed specimen)."""

    def __init__(self, sigint: bool = False):
        self._old: dict = {}
        self.sigint = sigint

    def __enter__(self) -> "terminate_as_interrupt":
        pool = sys.modules.get("multiprocessing")  # (not imported yet: not a pool's worker, and no time spent on it)
        if pool is not None and pool.parent_process() is not None:
            return self
        threads = sys.modules.get("threading")
        if threads is not None and threads.current_thread() is not threads.main_thread():
            return self
        current = signal.getsignal(signal.SIGTERM)
        if getattr(current, "_ankle_kin", False):  # an outer one is active
            return self
        fired: list[int] = []

        def handler(signum, frame):
            if not fired:
                fired.append(signum)
                raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

        handler.__dict__["_ankle_kin"] = True  # (a function's attribute, which mypy does not model)
        for sig in (signal.SIGTERM, signal.SIGINT) if self.sigint else (signal.SIGTERM,):
            self._old[sig] = signal.signal(sig, handler)
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old = {}


def hold_signals():
    """Hold SIGINT/SIGTERM back while a commit runs, so that Ctrl-C never leaves it half-done.

    The Python-level handlers are swapped for ones that only note the signal (a thread mask would not do:
    pyarrow's threads would take the signal); :func:`release_signals` restores them and then acts on what
    came. Main thread only (elsewhere signals cannot be handled anyway)."""
    received: list[int] = []
    try:
        old = {sig: signal.signal(sig, lambda signum, frame: received.append(signum))
               for sig in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread
        return None
    return old, received


def release_signals(held) -> None:
    if held is None:
        return
    old, received = held
    for sig, handler in old.items():
        signal.signal(sig, handler)
    if received:  # now act on it, as if it had come just after the commit
        os.kill(os.getpid(), received[0])
