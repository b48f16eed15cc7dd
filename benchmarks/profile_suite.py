"""Where the test suite's time goes: for each test file and test, the seconds spent in JAX's tracing,
lowering, XLA's compilation, reads of the compilation cache, and the subprocesses the tests start (the CLIs).

Runs the README's test command (``python -m pytest -q``; further arguments are passed on) with this file
as a pytest plugin in every xdist worker. The JAX times come from ``jax.monitoring``'s event spans, as
in ``profile_main_job.py``, each instant counted once and in the first of: subprocess, cache read,
compile, lower, trace (a program compiled while another is traced counts as compiling). A span belongs
to the test that is running when it ends. "other" is the rest of a test's time (setup, call and
teardown): running the compiled programs, NumPy, SciPy and Python. Times are summed over the workers,
so on two workers the suite's wall time is about half the total plus the collection.

    python benchmarks/profile_suite.py [--cold] [--top 20] [--programs N] [pytest arguments ...]

``--programs N`` also lists the N longest compilations with the test that made each; every worker's
busy time and the end of its last test are printed, to show whether the split between workers is even.

``--cold`` profiles a first run, as CI's fresh clone makes it: the suite's compilation cache
(``.cache/jax``, git-ignored) is moved aside for the run and put back afterwards.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT_ENV = "TRACKOPT_PROFILE_SUITE_OUT"
KINDS = ("subprocess", "cache reads", "compile", "lower", "trace")  # profile_main_job.exclusive's priority

# ----- the plugin (in each pytest process) ---------------------------------------------------------------
_spans: list = []  # (kind, start, end, nodeid)
_tests: dict = defaultdict(float)  # nodeid -> seconds (setup + call + teardown)
_programs: list = []  # (seconds, name, nodeid) of each compile span
_window: list = []  # [when this process started profiling, when its last test ended]


def _current_test() -> str:
    return os.environ.get("PYTEST_CURRENT_TEST", "").rpartition(" (")[0] or "(collection)"


def _profiling(config) -> bool:
    """Whether this process records: a profiled run's xdist worker, or the one process of ``-n 0`` (the
    xdist controller runs no tests, only starts the workers)."""
    workers = getattr(config.option, "numprocesses", None)
    return bool(os.environ.get(OUT_ENV)) and (bool(os.environ.get("PYTEST_XDIST_WORKER")) or not workers)


def pytest_configure(config):
    if not _profiling(config):
        return
    import jax.monitoring as monitoring

    _window[:] = [time.time(), time.time()]
    from profile_main_job import EVENTS, RETRIEVAL

    by_event = {v: k for k, v in EVENTS.items()}

    def on_span(event, start, end, **kw):
        kind = by_event.get(event)
        if kind is not None:
            test = _current_test()
            _spans.append((kind, start, end, test))
            if kind == "compile":
                _programs.append((end - start, kw.get("fun_name", "?"), test))

    def on_duration(event, duration, **kw):
        if event == RETRIEVAL:
            now = time.time()
            _spans.append(("cache reads", now - duration, now, _current_test()))

    monitoring.register_event_time_span_listener(on_span)
    monitoring.register_event_duration_secs_listener(on_duration)

    init, wait, communicate = subprocess.Popen.__init__, subprocess.Popen.wait, subprocess.Popen.communicate

    def record(proc):
        start = getattr(proc, "_profile_start", None)
        if start is not None and proc.returncode is not None:
            _spans.append(("subprocess", start, time.time(), _current_test()))
            proc._profile_start = None

    def timed_init(self, *args, **kwargs):
        self._profile_start = time.time()
        init(self, *args, **kwargs)

    def timed_wait(self, *args, **kwargs):
        try:
            return wait(self, *args, **kwargs)
        finally:
            record(self)

    def timed_communicate(self, *args, **kwargs):
        try:
            return communicate(self, *args, **kwargs)
        finally:
            record(self)

    subprocess.Popen.__init__ = timed_init
    subprocess.Popen.wait = timed_wait
    subprocess.Popen.communicate = timed_communicate


def pytest_runtest_logreport(report):
    _tests[report.nodeid] += report.duration  # in the controller too (the workers' reports): not written
    if _window:
        _window[1] = time.time()


def pytest_unconfigure(config):
    if not _profiling(config):
        return
    with open(os.path.join(os.environ[OUT_ENV], f"{os.getpid()}.json"), "w") as fh:
        json.dump({"spans": _spans, "tests": _tests, "programs": _programs, "window": _window}, fh)


# ----- the report (in the process that started pytest) ---------------------------------------------------
def _per_test(spans: list) -> dict:
    """nodeid -> {kind: exclusive seconds}, from the spans that ended during that test."""
    from profile_main_job import exclusive

    by_test: dict = defaultdict(lambda: {k: [] for k in KINDS})  # in KINDS' order: exclusive's priority
    for kind, start, end, test in spans:
        by_test[test][kind].append((start, end))
    return {test: exclusive(kinds, min(s for v in kinds.values() for s, _ in v),
                            max(e for v in kinds.values() for _, e in v))
            for test, kinds in by_test.items()}


def _row(label: str, n: int, total: float, parts: dict) -> str:
    other = total - sum(parts.get(k, 0.0) for k in KINDS)
    return (f"{total:8.1f} {n:6d} " + "".join(f"{parts.get(k, 0.0):>12.1f}" for k in KINDS)
            + f"{other:>9.1f}  {label}")


def report(folder: str, top: int, programs_top: int = 0) -> None:
    spans, tests, programs, workers = [], {}, [], []
    for name in sorted(os.listdir(folder)):
        with open(os.path.join(folder, name)) as fh:
            data = json.load(fh)
        spans += data["spans"]
        tests.update(data["tests"])
        programs += data["programs"]
        workers.append((len(data["tests"]), sum(data["tests"].values()), data["window"]))
    per_test = _per_test(spans)
    header = f"{'seconds':>8} {'tests':>6} " + "".join(f"{k:>12}" for k in KINDS) + f"{'other':>9}"
    collection = per_test.pop("(collection)", {})
    total = {k: sum(p.get(k, 0.0) for p in per_test.values()) for k in KINDS}
    n_sub = sum(1 for s in spans if s[0] == "subprocess")
    print(f"\n{len(tests)} tests, {sum(tests.values()):.1f} s summed over the workers; {len(programs)} programs "
          f"compiled or read from the cache; {n_sub} subprocesses")
    print(header)
    print(_row("all", len(tests), sum(tests.values()), total))
    t0 = min(w[2][0] for w in workers)
    for i, (n, busy, (start, end)) in enumerate(workers):
        print(f"  worker {i}: {n} tests, {busy:.1f} s in them; profiling from {start - t0:.1f} s to its last "
              f"test's end at {end - t0:.1f} s")
    print("  and while collecting (imports, models built by test modules), all workers: "
          + ", ".join(f"{k} {v:.1f} s" for k, v in collection.items() if v))
    files: dict = defaultdict(lambda: [0, 0.0, defaultdict(float)])
    for test, seconds in tests.items():
        f = files[test.split("::")[0]]
        f[0] += 1
        f[1] += seconds
        for k, v in per_test.get(test, {}).items():
            f[2][k] += v
    print(f"\nby file (the {top} longest)\n{header}")
    for name, (n, seconds, parts) in sorted(files.items(), key=lambda kv: -kv[1][1])[:top]:
        print(_row(name, n, seconds, parts))
    print(f"\nthe {top} longest tests\n{header}")
    for test, seconds in sorted(tests.items(), key=lambda kv: -kv[1])[:top]:
        print(_row(test, 1, seconds, per_test.get(test, {})))
    sizes = [(0.05, "< 0.05 s"), (0.2, "0.05-0.2 s"), (1.0, "0.2-1 s"), (float("inf"), ">= 1 s")]
    print("\nprograms by compile time (XLA, or a cache read)")
    for i, (hi, label) in enumerate(sizes):
        lo = sizes[i - 1][0] if i else 0.0
        sel = [d for d, _, _ in programs if lo <= d < hi]
        print(f"  {label:>11}: {len(sel):6d} programs, {sum(sel):7.1f} s")
    print(f"  the longest: " + ", ".join(f"{name} {d:.1f} s" for d, name, _ in sorted(programs, reverse=True)[:8]))
    if programs_top:
        print(f"\nthe {programs_top} longest compilations (seconds, program, test)")
        for d, name, test in sorted(programs, reverse=True)[:programs_top]:
            print(f"{d:8.2f}  {name:<28} {test}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cold", action="store_true", help="run on an empty compilation cache (put back after)")
    parser.add_argument("--top", type=int, default=20)
    parser.add_argument("--programs", type=int, default=0, metavar="N",
                        help="also list the N longest compilations with the test that made each")
    args, pytest_args = parser.parse_known_args(argv)
    cache = os.path.join(ROOT, ".cache", "jax")
    saved = f"{cache}-before-profile-{os.getpid()}"
    if args.cold and os.path.exists(cache):
        os.rename(cache, saved)
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join(filter(None, [os.path.dirname(os.path.abspath(__file__)),
                                                        os.environ.get("PYTHONPATH")])))
    with tempfile.TemporaryDirectory(prefix="trackopt-profile-suite-") as folder:
        env[OUT_ENV] = folder
        try:
            t0 = time.time()
            rc = subprocess.call([sys.executable, "-m", "pytest", "-q", "-p", "profile_suite", *pytest_args],
                                 cwd=ROOT, env=env)
            print(f"\npytest exit {rc}, {time.time() - t0:.1f} s wall"
                  + (" (empty compilation cache)" if args.cold else ""))
        finally:
            if args.cold:
                shutil.rmtree(cache, ignore_errors=True)
                if os.path.exists(saved):
                    os.rename(saved, cache)
        report(folder, args.top, args.programs)
    return rc


if __name__ == "__main__":
    sys.exit(main())
