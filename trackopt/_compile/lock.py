"""The lock under which a design run's threads execute trackopt's programs (:data:`EXECUTION_LOCK`)."""

from __future__ import annotations

import contextlib
import threading

__all__ = ["ExecutionLock", "EXECUTION_LOCK"]


class ExecutionLock:
    """A lock held while a thread runs trackopt's programs, which a holder lets go while it compiles one
    (:meth:`released`): compiling runs no program."""

    def __init__(self):
        self._lock = threading.Lock()
        self._owner = None

    def acquire(self) -> None:
        self._lock.acquire()
        self._owner = threading.get_ident()

    def release(self) -> None:
        self._owner = None
        self._lock.release()

    def __enter__(self):
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def locked(self) -> bool:
        return self._lock.locked()

    @contextlib.contextmanager
    def released(self):
        """Inside: the lock is free if this thread held it (taken back on leaving); else nothing changes."""
        mine = self._owner == threading.get_ident()
        if mine:
            self.release()
        try:
            yield
        finally:
            if mine:
                self.acquire()


#: Held while a design run's threads execute trackopt's programs (the optimiser's value and gradient, the
#: report thread's steps), so that two never run at once: on jaxlib 0.10.2 two programs that run LAPACK's
#: solvers at the same time (the optimiser's eigen-solve and a report's) can park every thread of the process
#: for good. Compilation runs no program: the optimiser compiles its program before it takes the lock, and a
#: report step lets the lock go while it compiles (or loads from the cache) one of its programs
#: (:func:`compile_now`, :func:`~trackopt._compile.cache.identified_program`), so that the optimiser runs
#: meanwhile.
EXECUTION_LOCK = ExecutionLock()
