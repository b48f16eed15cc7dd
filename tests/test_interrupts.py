"""Ctrl-C and SIGTERM: acted on at once in a native computation that holds nothing of value, deferred while a
result is saved, SIGTERM handled as SIGINT, exit status 128 + the signal number.

The long native computation stands in for an XLA compilation (which holds the main thread in C++ for up
to minutes, so that Python's own handler cannot run): an eigen-decomposition of a large random matrix in
LAPACK, several seconds on two cores.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from conftest import ROOT

SCRIPT = textwrap.dedent("""
    import sys, time
    import numpy as np
    from trackopt import interrupts
    from trackopt.cli import main_wrapper
    interrupts.install()
    mode = sys.argv[1]

    def main(argv):
        a = np.random.default_rng(0).random((3600, 3600))
        if mode in ("abandonable", "holding"):
            with interrupts.abandonable("interrupted while compiling: nothing written"):
                if mode == "holding":
                    interrupts.note_result()  # a result exists: the run must reach its save
                print("busy", flush=True)
                np.linalg.eigvals(a)  # native: Python's handler waits for it
            print("not reached", flush=True)
        elif mode == "deferred":
            with interrupts.deferred():
                print("busy", flush=True)
                time.sleep(1.0)
                print("block finished", flush=True)
            print("not reached", flush=True)
        elif mode == "python":
            print("busy", flush=True)
            time.sleep(30)
        return 0

    sys.exit(main_wrapper(main))
""")


def _run(mode, sig, delay=0.3):
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT, mode], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "busy"
    time.sleep(delay)
    t0 = time.perf_counter()
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, time.perf_counter() - t0, out, err


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_an_interrupt_during_a_native_computation_that_holds_nothing_acts_at_once(sig):
    rc, waited, out, err = _run("abandonable", sig)
    assert rc == 128 + sig
    assert waited < 2.0 + 3.0  # the watchdog's grace (2 s), not the computation's length
    assert "interrupted while compiling: nothing written" in err and "Traceback" not in err
    assert "not reached" not in out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_sigterm_is_handled_as_sigint(sig):
    rc, waited, out, err = _run("python", sig)
    assert rc == 128 + sig and waited < 5
    assert err.strip().endswith("interrupted") and "Traceback" not in err


def test_a_signal_inside_a_save_waits_for_the_save_and_then_stops_the_run():
    rc, waited, out, err = _run("deferred", signal.SIGINT, delay=0.1)
    assert "block finished" in out and "not reached" not in out
    assert rc == 130 and "Traceback" not in err


@pytest.mark.slow
def test_once_a_result_exists_the_watchdog_leaves_the_run_to_save_it():
    rc, waited, out, err = _run("holding", signal.SIGINT)
    assert rc == 130 and "nothing written" not in err  # Python's handler acted, after the computation
    assert waited > 2.0 + 0.5  # not ended by the watchdog's grace


def test_a_users_own_command_that_imports_trackopt_keeps_its_interrupt_handling(tmp_path):
    # trackopt takes over Ctrl-C while it imports only for its own commands (python -m trackopt.X)
    pkg = tmp_path / "mytool"
    pkg.mkdir()
    # its own handler first (a test runner's worker may start it with SIGINT ignored), then trackopt
    (pkg / "__init__.py").write_text("import signal\nsignal.signal(signal.SIGINT, signal.default_int_handler)\n"
                                     "import trackopt\n")
    (pkg / "__main__.py").write_text(textwrap.dedent("""
        import time
        try:
            print("busy", flush=True)
            time.sleep(30)
        except KeyboardInterrupt:
            print("my cleanup ran", flush=True)
        """))
    proc = subprocess.Popen([sys.executable, "-m", "mytool"], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert proc.stdout.readline().strip() == "busy"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert "my cleanup ran" in out and "trackopt" not in err, (proc.returncode, out, err[-1500:])
