"""Ctrl-C and SIGTERM that are never lost, never lose a result, and act at once during a compilation.

Python raises KeyboardInterrupt wherever the main thread happens to be when SIGINT arrives. When that is a
garbage-collection callback (JAX registers one that runs during compilation), Python prints "Exception
ignored in ..." and carries on, and the interrupt is lost. The CLIs install :func:`install`'s handler,
which also records the request; long loops call :func:`check` at their safe points (between outer
iterations, between chunks), so a swallowed interrupt still ends the run, as interrupted.

SIGTERM (``kill``, a batch scheduler's stop) is handled as SIGINT is; the exit status is 128 + the signal
number (130 for SIGINT, 143 for SIGTERM).

Three more rules:

* **Saving is not interrupted.** Inside :func:`deferred` (a result set being written) a signal is
  recorded and acts when the block ends, so a folder never holds half a result set; a second signal
  there is only reported.
* **A compilation does not hold an interrupt up.** Python runs its handler only between bytecodes, and
  XLA compiles a large program for a minute in native code. A watchdog thread sees the signal at once
  (:func:`signal.set_wakeup_fd`); where the run is still in a phase that holds nothing that would be
  lost (:func:`abandonable`: before an optimisation's first outer iteration, for example) 2 s later, it
  ends the process with the interrupt's exit status and message.
* **A second interrupt outside a save ends the run at once** (rather than raising inside the clean-up
  of the first, where Python prints a traceback it cannot deliver).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time

__all__ = ["install", "install_early", "running_a_trackopt_command", "note_result", "request", "requested", "check", "reset", "exit_status", "deferred", "abandonable",
           "program_name", "WATCHDOG_GRACE_S"]

#: Seconds the watchdog gives Python's own handler before it ends an abandonable run.
WATCHDOG_GRACE_S = 2.0

_requested = False
_signum = signal.SIGINT
_deferring = 0  # depth of deferred() blocks
_pending = False  # a signal arrived inside deferred()
_abandonable = 0  # depth of abandonable() blocks
_holding = False  # a computed result exists (note_result): the watchdog never abandons the run then
_message = "interrupted"
_installed = False


def program_name() -> str:
    """The running command as a user typed it: ``python -m trackopt.optimize`` (else the script's name)."""
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    name = getattr(spec, "name", None)
    if name:
        return "python -m " + name.removesuffix(".__main__")
    if sys.argv[:1] == ["-m"]:  # still importing the package of ``python -m trackopt.X``
        return "python -m trackopt"
    return os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] not in ("", "-c") else "trackopt"


_prog = program_name


def _handler(signum, frame):
    global _requested, _signum, _pending
    first = not _requested
    _requested = True
    _signum = signum
    if _deferring:
        if _pending:
            print(f"{_prog()}: still saving the result; it stops when the save is complete", file=sys.stderr,
                  flush=True)
        _pending = True
        return
    if not first:  # the first one is being handled (clean-up, a best-so-far save): leave at once
        print(f"{_prog()}: interrupted again: stopping now", file=sys.stderr, flush=True)
        os._exit(exit_status())
    raise KeyboardInterrupt


def _watchdog(fd: int) -> None:
    """Wake on every signal byte Python's C-level handler writes to ``fd``; end a run that is still in an
    abandonable phase :data:`WATCHDOG_GRACE_S` later."""
    while True:
        try:
            data = os.read(fd, 64)
        except OSError:
            return
        if not data:
            return
        signum = data[-1]
        if signum not in (signal.SIGINT, signal.SIGTERM):  # another handler's signal: not an interrupt
            continue
        time.sleep(WATCHDOG_GRACE_S)
        # still in a phase that holds nothing (the handler did not run, or its KeyboardInterrupt was swallowed
        # in a garbage-collection callback, or the unwinding waits for a compiling thread): end it here
        if _deferring or _holding or not _abandonable:
            continue
        print(f"{_prog()}: {_message}", file=sys.stderr, flush=True)
        os._exit(128 + signum)


def install() -> None:
    """Route SIGINT and SIGTERM through the recording handler and start the watchdog (main thread only;
    elsewhere a no-op)."""
    global _installed
    if threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)
    if _installed:
        return
    try:
        r, w = os.pipe()
        os.set_blocking(w, False)
        signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    except (OSError, ValueError, AttributeError):  # no pipes or wakeup fd here: no watchdog
        return
    threading.Thread(target=_watchdog, args=(r,), name="trackopt-interrupts", daemon=True).start()
    _installed = True


def _leave(signum, frame):
    print(f"{program_name()}: interrupted (while starting: nothing written)", file=sys.stderr, flush=True)
    os._exit(128 + signum)


def running_a_trackopt_command() -> bool:
    """Whether this process is ``python -m trackopt.X`` (its command line names a trackopt module)."""
    argv = getattr(sys, "orig_argv", [])
    if "-m" not in argv[:-1]:
        return False
    return argv[argv.index("-m") + 1].split(".")[0] == "trackopt"


def install_early() -> None:
    """For ``python -m trackopt.X`` while its modules are imported (JAX's import takes seconds): SIGINT and
    SIGTERM end the process at once with their exit status, before anything has been written;
    :func:`install` replaces this when the command starts. Any other program (a user's own ``python -m
    tool`` that imports trackopt) keeps its handlers."""
    if threading.current_thread() is threading.main_thread() and running_a_trackopt_command():
        signal.signal(signal.SIGINT, _leave)
        signal.signal(signal.SIGTERM, _leave)


def request() -> None:
    """Record an interrupt as the handler does (what a Ctrl-C swallowed by Python leaves behind)."""
    global _requested
    _requested = True


def requested() -> bool:
    """Whether a SIGINT or SIGTERM arrived since :func:`install` (or the last :func:`reset`)."""
    return _requested


def exit_status() -> int:
    """The exit status of an interrupted run: 128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + int(_signum)


def check() -> None:
    """Raise KeyboardInterrupt if an interrupt was requested (and possibly swallowed) earlier."""
    if _requested:
        raise KeyboardInterrupt


def reset() -> None:
    """Forget a recorded interrupt (and that a result is held)."""
    global _requested, _pending, _signum, _holding
    _requested = _pending = _holding = False
    _signum = signal.SIGINT


def note_result() -> None:
    """Say that a computed result now exists (an optimisation's first outer iteration has finished): from
    here on the watchdog never ends the run, whatever phase the caller declared abandonable, and an
    interrupt acts where the run can save what it has."""
    global _holding
    _holding = True


@contextlib.contextmanager
def deferred(raise_pending: bool = True):
    """A block that a signal does not interrupt (writing a result set): the signal is recorded, and
    KeyboardInterrupt is raised when the block ends (with ``raise_pending=False`` it stays recorded:
    :func:`requested` says so, for a caller that marks its result interrupted instead)."""
    global _deferring, _pending
    _deferring += 1
    try:
        yield
    finally:
        _deferring -= 1
        if not _deferring and _pending:
            _pending = False
            if raise_pending:
                raise KeyboardInterrupt


@contextlib.contextmanager
def abandonable(message: str = "interrupted"):
    """A phase whose work an interrupt may simply drop (nothing computed yet would be lost): the
    watchdog ends the process there, printing ``message``, when a compilation holds the handler up."""
    global _abandonable, _message
    _abandonable += 1
    previous, _message = _message, message
    try:
        yield
    finally:
        _abandonable -= 1
        _message = previous
