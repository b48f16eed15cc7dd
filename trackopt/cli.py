"""What every ``python -m trackopt.X`` command shares: error handling, progress messages and the progress bar.

Bad input is a one-line message on stderr and exit code 2, never a traceback: ConfigError from the input
files and ValueError from the library (a bad option value reaching a core function) alike. File output
is in :mod:`trackopt.io`. :func:`enable_compilation_cache` is what every CLI does first (JAX's persistent
compilation cache, and trackopt's traced programs within it); call it in a script for the same.
"""

from __future__ import annotations

import errno
import os
import signal
import sys
import time
from typing import Callable

from ._compile.cache import enable_compilation_cache
from ._compile.flags import configure_xla_cpu
from .errors import ConfigError

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_WRITE_FAILED", "WRITE_ERRNOS", "main_wrapper", "run", "say",
           "Heartbeat", "ProgressBar", "enable_compilation_cache", "cache_note", "silent_for"]

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
EXIT_WRITE_FAILED = 2  # as the study's full-disk message (a ConfigError) has always exited
#: errno values of an output that cannot be written: a full disk, a quota, a file-size limit, a read-only
#: file system, permissions (the CLIs say so in one line instead of a traceback).
WRITE_ERRNOS = {errno.ENOSPC, errno.EFBIG, errno.EROFS, errno.EACCES, errno.EPERM} | (
    {errno.EDQUOT} if hasattr(errno, "EDQUOT") else set())


_LAST_SAID = [time.perf_counter()]


def say(msg: str) -> None:
    """A progress or status line on stderr (stdout carries the tables)."""
    print(msg, file=sys.stderr, flush=True)
    _LAST_SAID[0] = time.perf_counter()


def silent_for() -> float:
    """Seconds since the last :func:`say` line."""
    return time.perf_counter() - _LAST_SAID[0]


class Heartbeat:
    """A line every ``every_s`` seconds while a silent stage runs (a compilation), until :meth:`stop`:
    ``message(elapsed_s)`` gives the line. A daemon thread; ``with Heartbeat(...):`` stops it on leaving.

    >>> with Heartbeat(lambda t: f"still working ({t:.0f} s)", every_s=60.0):
    ...     pass
    """

    def __init__(self, message: Callable[[float], str], every_s: float = 20.0, out: Callable[[str], None] = say):
        import threading

        self._message, self._every, self._out = message, float(every_s), out
        self._stop = threading.Event()
        self._t0 = time.perf_counter()
        self._thread = threading.Thread(target=self._run, name="trackopt-heartbeat", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        # a line only after ``every_s`` without any progress line (its own or another's)
        own = time.perf_counter()
        quiet = lambda: min(silent_for(), time.perf_counter() - own)  # noqa: E731
        while not self._stop.wait(max(0.1 * self._every, self._every - quiet())):
            if quiet() >= self._every * (1 - 1e-6):
                self._out(self._message(time.perf_counter() - self._t0))
                own = time.perf_counter()

    def stop(self) -> None:
        self._stop.set()

    def __enter__(self) -> "Heartbeat":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def main_wrapper(main: Callable[[list[str] | None], int], argv: list[str] | None = None) -> int:
    """Run ``main(argv)``; bad input (ConfigError, ValueError) → one line on stderr, exit 2; Ctrl-C or
    SIGTERM → exit 130 or 143 (128 + the signal number); an output that cannot be written (a full disk, a
    file-size limit, a read-only folder) → one line naming the file, exit 2."""
    from . import interrupts

    prog = interrupts.program_name()
    try:
        rc = int(main(argv) or 0)
        if interrupts.requested() and rc == 0:  # a Ctrl-C that Python swallowed (in a GC callback) still counts
            print(f"{prog}: interrupted", file=sys.stderr)
            return interrupts.exit_status()
        return rc
    except (ConfigError, ValueError) as exc:
        print(f"error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return interrupts.exit_status()
    except OSError as exc:  # writing an output: the disk, a quota, a file-size limit, permissions
        if exc.errno not in WRITE_ERRNOS:
            raise
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"error: cannot write the output: {exc.strerror or exc}{where}", file=sys.stderr)
        return EXIT_WRITE_FAILED


def run(main: Callable[[list[str] | None], int]) -> None:
    """Entry point for ``if __name__ == "__main__"``: the XLA workaround, then :func:`main_wrapper`."""
    from . import interrupts

    configure_xla_cpu(fast_compile=True)  # this process runs trackopt's programs only (see _compile.flags)
    interrupts.install()
    rc = main_wrapper(main)
    # the run has said how it ended: a late signal must not turn its exit status into a death by signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    sys.exit(_finish(rc))


def _finish(rc: int) -> int:
    """End a command whose outputs are written and closed: the streams flushed, then the process ended
    without the interpreter's clean-up, where JAX frees every compiled program one by one (about a second
    after a design run of the ICE) and nothing is written. Returns ``rc`` where the streams cannot be
    flushed (a closed pipe: the normal exit then reports it)."""
    try:
        import jax

        jax.effects_barrier()  # what JAX's own exit handler waits for: no computation is left running
        sys.stdout.flush()
        sys.stderr.flush()
    except Exception:  # noqa: BLE001 (a broken pipe, a closed stream: leave it to the normal exit)
        return rc
    os._exit(rc)


class ProgressBar:
    """A plain-text progress bar on stderr: redrawn in place on a terminal, a line per 10 % otherwise."""

    def __init__(self, label: str = "", stream=None, width: int = 30):
        self.stream = stream or sys.stderr
        self.label = label
        self.width = width
        self.t0 = time.perf_counter()
        self.start = None
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last_decile = -1

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter()
        if self.start is None:
            self.start, self.t0 = done, now
        rate = (done - self.start) / (now - self.t0) if now > self.t0 and done > self.start else 0.0
        frac = done / total if total else 1.0
        eta = f", ETA {(total - done) / rate:.0f} s" if rate > 0 and done < total else ""
        filled = int(round(frac * self.width))
        line = (f"{self.label}[{'#' * filled}{'.' * (self.width - filled)}] {done}/{total} designs "
                f"({100 * frac:.0f} %), {rate:.0f} designs/s{eta}")
        if self.tty:
            self.stream.write("\r" + line + ("\n" if done >= total else ""))
        else:
            decile = int(10 * frac)
            if decile == self._last_decile and done < total:
                return
            self._last_decile = decile
            self.stream.write(line + "\n")
        self.stream.flush()


def cache_note() -> str:
    """Where the compilation cache is and what it holds, for the line a CLI prints before it compiles: an
    empty cache means this run compiles every program (minutes for a large model), a filled one that the
    programs of problems run before are read from it."""
    import jax

    path = jax.config.jax_compilation_cache_dir
    if not path:
        return "no compilation cache (HOME is not a writable folder): every program is compiled in this run"
    try:
        n = sum(1 for e in os.scandir(path) if e.is_file())
    except OSError:
        n = 0
    shown_path = path.replace(os.path.expanduser("~"), "~", 1)
    if n == 0:
        return f"the compilation cache {shown_path} is empty: this first run compiles every program and keeps them there"
    return (f"the compilation cache {shown_path} holds {n} programs: those this problem compiled before are read "
            "from it, anything new is compiled and kept")
