"""Ctrl-C that is never lost.

Python raises KeyboardInterrupt wherever the main thread happens to be when SIGINT arrives. When that is a
garbage-collection callback (JAX registers one that runs during compilation), Python prints "Exception
ignored in ..." and carries on, and the interrupt is lost. The CLIs install :func:`install`'s handler,
which also records the request; long loops call :func:`check` at their safe points (between outer
iterations, between chunks), so a swallowed interrupt still ends the run, as interrupted.
"""

from __future__ import annotations

import signal
import threading

__all__ = ["install", "request", "requested", "check", "reset"]

_requested = False


def _handler(signum, frame):
    global _requested
    _requested = True
    raise KeyboardInterrupt


def install() -> None:
    """Route SIGINT through the recording handler (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _handler)


def request() -> None:
    """Record an interrupt as the handler does (what a Ctrl-C swallowed by Python leaves behind)."""
    global _requested
    _requested = True


def requested() -> bool:
    """Whether a SIGINT arrived since :func:`install` (or the last :func:`reset`)."""
    return _requested


def check() -> None:
    """Raise KeyboardInterrupt if an interrupt was requested (and possibly swallowed) earlier."""
    if _requested:
        raise KeyboardInterrupt


def reset() -> None:
    """Forget a recorded interrupt."""
    global _requested
    _requested = False
