"""The process's one FMI 2.0 logger, routing each message an FMU logs to the sink of the instance that sent it.

fmpy's ``addLoggerProxy`` (which formats the FMU's printf-style messages) keeps a single Python callback per process: a
callback owned by one instance would receive the messages of every other live instance, and once its owner is gone a
later message would call freed memory. So the callback lives here, for the process, and instances are told apart by
their instance names (:meth:`LogRouter.unique_name`). The master's FMU adapter (``cosim.fmu_controller``) and the tests'
FMU wrapper both instantiate with :data:`LOG_ROUTER`'s callbacks.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # fmpy is imported where it is used
    from _ctypes import CFuncPtr  # the type of ctypes function pointers, e.g. fmpy's fmi2CallbackLoggerTYPE(...)

    from fmpy.fmi2 import fmi2CallbackFunctions

__all__ = ["LOG_ROUTER", "LogRouter", "LogSink", "formatted"]

LogSink = Callable[[int, str, str], None]
"""``sink(status, category, message)``: one message an FMU logged (status: fmi2OK = 0 ... fmi2Pending = 5)."""

STATUS_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")


def formatted(status: int, category: str, message: str) -> str:
    """``[DISCARD] [logStatusDiscard] message``: one line of an FMU's log as a run reports it."""
    label = STATUS_LABELS[status] if 0 <= status < len(STATUS_LABELS) else str(status)
    return f"[{label}] [{category}] {message}"


class LogRouter:
    """One set of fmi2 callbacks for the whole process; messages go to the sink registered for their instance name."""

    def __init__(self) -> None:
        self._sinks: dict[str, LogSink] = {}
        self._count = itertools.count(1)
        self._callbacks: fmi2CallbackFunctions | None = None
        self._python_logger: CFuncPtr | None = None

    def unique_name(self, name: str) -> str:
        """``name#N``: an instance name no other instance of this process has."""
        return f"{name}#{next(self._count)}"

    def callbacks(self, instance: str, sink: LogSink) -> fmi2CallbackFunctions:
        """The callback struct to instantiate ``instance`` with; its messages go to ``sink``."""
        from ctypes import byref

        from fmpy import calloc, free
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
        from fmpy.logging import addLoggerProxy

        self._sinks[instance] = sink
        cb = self._callbacks
        if cb is None:
            self._python_logger = fmi2CallbackLoggerTYPE(self._log)
            cb = fmi2CallbackFunctions()
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self._callbacks = cb
        cb.logger = self._python_logger  # (re)point the process's proxy here: another fmpy user may have taken it
        addLoggerProxy(byref(cb))
        return cb

    def forget(self, instance: str) -> None:
        self._sinks.pop(instance, None)

    def _log(self, component: object, instance: bytes, status: int, category: bytes, message: bytes) -> None:
        sink = self._sinks.get((instance or b"").decode(errors="replace"))
        if sink is not None:
            sink(int(status), (category or b"").decode(errors="replace"), (message or b"").decode(errors="replace"))


LOG_ROUTER = LogRouter()
"""The process's router (fmpy's logger proxy is process-wide, so there is one)."""
