"""fmpy callbacks whose messages reach the right Python sink, however many FMUs a process loads.

fmpy's logger proxy (`fmpy.logging.addLoggerProxy`) formats an FMU's printf-style message and then
calls ONE process-wide Python logger: the one of the callbacks it was given last. So callbacks
made per FMU and each given to the proxy send every FMU's messages to the newest sink, and once
that sink's ctypes thunk is freed, the next message (of any FMU, fmpy's `simulate_fmu` among them)
jumps into freed memory. Here one module-level router is given to the proxy; it tells the sinks
apart by the component environment and hands the messages of every other FMU (fmpy's default
callbacks carry none) to fmpy's own printer.
"""

import ctypes
import weakref

from fmpy.fmi1 import calloc, free, printLogMessage
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

# sink: a callable (status: int, message: str) -> None, kept while its owner keeps its callbacks.
_SINKS: "weakref.WeakValueDictionary[int, Callbacks]" = weakref.WeakValueDictionary()


def _route(environment, instance, status, category, message):
    owner = _SINKS.get(environment or 0)
    if owner is None:
        printLogMessage(environment, instance, status, category, message)
    else:
        owner.sink(status, message.decode(errors="replace"))


_ROUTER = fmi2CallbackLoggerTYPE(_route)


class Callbacks:
    """`fmi2CallbackFunctions` (in `.functions`, for fmi2Instantiate) whose logger calls `sink`.
    Keep this object alive as long as the FMU instance is (its routing entry goes with it)."""

    def __init__(self, sink):
        self.sink = sink
        self.functions = fmi2CallbackFunctions()
        self.functions.logger = _ROUTER
        self.functions.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.functions.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.functions.componentEnvironment = id(self)
        _SINKS[id(self)] = self
        addLoggerProxy(ctypes.byref(self.functions))  # formats the FMU's printf-style messages
