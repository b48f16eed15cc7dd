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
                          "rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}), flush=True)


if __name__ == "__main__":
    main()
