"""Driver for ``test_cli_abuse.py``: run each bad-input case through a CLI's own wrapper in this process and
print one JSON line per case: exit code, whether a traceback appeared, the last stderr line, seconds, and
the peak resident memory so far (MiB). Usage: ``python tests/cli_cases.py CASES.json``."""

from __future__ import annotations

import contextlib
import io
import json
import resource
import sys
import time

import trackopt  # noqa: F401  (the XLA:CPU workaround before JAX starts)
from trackopt import analyze, optimize, simulate
from trackopt.cli import main_wrapper
from trackopt.study import __main__ as study

MAINS = {"analyze": analyze.main, "optimize": optimize.main, "simulate": simulate.main, "study": study.main}


def peak_rss_mib() -> float:
    """Peak resident memory of this process, MiB: VmHWM of /proc/self/status (Linux), which starts afresh at
    exec. ``ru_maxrss`` does not: Linux keeps it across execve, so a child started from a pytest worker
    that had grown to 2.6 GB reported 2.6 GB itself."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    cases = json.load(open(sys.argv[1], encoding="utf-8"))
    for case in cases:
        err = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                rc = main_wrapper(MAINS[case["cli"]], case["argv"])
            except SystemExit as exc:  # argparse usage errors
                rc = exc.code if isinstance(exc.code, int) else 2
        text = err.getvalue()
        lines = [l for l in text.splitlines() if l.strip()]
        print(json.dumps({"name": case["name"], "rc": rc, "traceback": "Traceback" in text,
                          "last": lines[-1] if lines else "", "seconds": time.perf_counter() - t0,
                          "rss_mib": peak_rss_mib()}), flush=True)


if __name__ == "__main__":
    main()
