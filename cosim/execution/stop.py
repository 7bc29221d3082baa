"""Stop signals: SIGINT, SIGTERM and SIGHUP turned into a stop request that a run polls, never a kill or a traceback.

:func:`install_early` is the first thing a command does (before its heavy imports): a signal that arrives while
Python still imports numpy, pinocchio or the FMU tools is remembered, and the :class:`StopSignals` entered later
starts with that request (the run then stops before its first step: nothing written, exit status 1).
A command with no step loop to poll (``stewart-design``) uses :class:`RaiseOnStop` instead: the signal raises
:class:`Stopped` at once, until the command holds it off for its swap.
"""

from __future__ import annotations

import contextlib
import signal
import sys
from collections.abc import Iterator
from types import FrameType

__all__ = ["SIGNALS", "RaiseOnStop", "StopSignals", "Stopped", "early_reason", "install_early"]

SIGNALS = tuple(s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None)
_early: list[int] = []


def _remember(signum: int, frame: FrameType | None) -> None:
    _early.append(signum)


def install_early() -> None:
    """Remember the stop signals from now on (the command's first statement; :class:`StopSignals` takes over)."""
    for s in SIGNALS:
        signal.signal(s, _remember)


def early_reason() -> str | None:
    """'stopped by SIGTERM' when a stop signal came before :class:`StopSignals` was entered, else None."""
    return f"stopped by {signal.Signals(_early[0]).name}" if _early else None


class StopSignals:
    """SIGINT, SIGTERM and SIGHUP request a stop (polled by the master at every step) instead of killing the process.

    Used as a context manager around a whole run (a ``compare`` run stops as a whole: the request
    stays set). A second signal does not interrupt the writing of the outputs (only a note on
    stderr); ``kill -9`` is safe too, the previous results stay in place.
    """

    SIGNALS = SIGNALS
    _active: StopSignals | None = None

    def __init__(self) -> None:
        self.reason: str | None = early_reason()  # a signal during the command's start-up
        self._previous: dict[int, object] = {}
        self._outer: StopSignals | None = None

    def __call__(self) -> str | None:
        """The stop request (None: keep going); what the master polls."""
        return self.reason

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        if self.reason is None:
            self.reason = f"stopped by {name}"
            print(f"\n{name}: stopping at the next step and writing the outputs", file=sys.stderr, flush=True)
        else:
            print(f"\n{name}: already stopping, writing the outputs (the previous results stay until the last step)", file=sys.stderr)

    def __enter__(self) -> StopSignals:
        import threading

        if self.reason is None:
            self.reason = early_reason()
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._previous[s] = signal.signal(s, self._handler)
        self._outer = StopSignals._active
        if self._outer is not None and self.reason is None:
            self.reason = self._outer.reason  # a signal before this run started (while validating)
        StopSignals._active = self
        return self

    def __exit__(self, *exc: object) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)  # type: ignore[arg-type]
        self._previous.clear()
        if self._outer is not None and self._outer.reason is None:
            self._outer.reason = self.reason
        StopSignals._active = self._outer

    @staticmethod
    @contextlib.contextmanager
    def deferred() -> Iterator[None]:
        """Block the stop signals for a few system calls (the swap), so that no handler runs in between."""
        mask = set(StopSignals.SIGNALS)
        try:
            old = signal.pthread_sigmask(signal.SIG_BLOCK, mask)
        except (OSError, ValueError):
            old = None
        try:
            yield
        finally:
            if old is not None:
                signal.pthread_sigmask(signal.SIG_SETMASK, old)


class Stopped(BaseException):
    """A stop signal raised at once (:class:`RaiseOnStop`); a BaseException, like KeyboardInterrupt, so that no library's
    ``except Exception`` takes it for an error of its own."""


class RaiseOnStop:
    """SIGINT, SIGTERM and SIGHUP raise :class:`Stopped` at once (a signal during start-up too, on entering), for a
    command whose work has no step loop that could poll a request (a controller design: one long computation).

    After the first signal, or from :meth:`hold` on (the swap of the outputs), a signal is only remembered
    (``reason``): the clean-up, or the swap, runs to its end.
    """

    def __init__(self) -> None:
        self.reason: str | None = None
        self.held = False
        self._previous: dict[int, object] = {}

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        first = self.reason is None
        if first:
            self.reason = f"stopped by {signal.Signals(signum).name}"
        if first and not self.held:
            self.held = True
            raise Stopped(self.reason)

    def hold(self) -> None:
        """From now on a signal is only remembered (``reason``), not raised."""
        self.held = True

    def __enter__(self) -> RaiseOnStop:
        import threading

        if threading.current_thread() is threading.main_thread():  # signals reach the main thread only
            for s in SIGNALS:
                self._previous[s] = signal.signal(s, self._handler)
        early = early_reason()
        if early is not None:
            self.__exit__()
            raise Stopped(early)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)  # type: ignore[arg-type]
        self._previous.clear()
