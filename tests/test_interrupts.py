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

import jax.numpy as jnp
import numpy as np
import pytest

from trackopt import interrupts
from trackopt.design.optimizer import Box, minimize

from conftest import ROOT, config_path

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


# ----- an interrupt swallowed during the optimisation ----------------------------------------------------------

BOX = Box(np.array([0.1]), np.array([10.0]), np.array([True]))


def _fun(t):
    return (t[0] - 2.0) ** 2, jnp.array([t[0] - 1.5])


@pytest.fixture
def clean_interrupts():
    interrupts.reset()
    yield
    interrupts.reset()


def test_an_interrupt_before_the_first_outer_iteration_is_not_a_result(clean_interrupts):
    interrupts.request()  # as if a Ctrl-C had been swallowed during compilation
    with pytest.raises(KeyboardInterrupt):
        minimize(_fun, BOX, np.array([[5.0], [0.2]]))


def test_a_swallowed_interrupt_ends_the_run_as_interrupted_after_the_outer_iteration(clean_interrupts):
    def progress(entry):
        interrupts.request()  # arrives during the first outer iteration and is swallowed

    r = minimize(_fun, BOX, np.array([[5.0], [0.2]]), progress=progress)
    assert r.interrupted and not r.converged
    assert len(r.history) == 1 and r.iterations > 0  # the completed iteration counts
    assert r.objective == pytest.approx(r.history[0]["objective"], rel=1e-12)


@pytest.mark.slow
def test_optimize_cli_reports_an_interrupt_before_the_first_iteration(clean_interrupts, tmp_path, capsys):
    from trackopt import optimize as cli

    interrupts.request()
    rc = cli.main([config_path("paper_wagon.yaml"), "--starts", "1", "--out", str(tmp_path / "o")])
    assert rc == 130
    assert "nothing written" in capsys.readouterr().err
    assert not (tmp_path / "o" / "result.json").exists()


def test_an_interrupt_before_the_first_design_leaves_the_report_thread_to_the_watchdog(wagon, monkeypatch,
                                                                                         clean_interrupts):
    # The baseline report's thread may be compiling for many seconds when a Ctrl-C ends the optimiser
    # before its first design: the driver joins it outside deferred(), so that the CLI's watchdog, which
    # stands aside while a save is deferred, can still end an abandonable run at once.
    from trackopt.design import driver

    deferring_at_join = []

    class Watched(driver.PreparedReport):
        def join(self):
            deferring_at_join.append(interrupts._deferring)
            return super().join()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(driver, "PreparedReport", Watched)
    monkeypatch.setattr(driver, "minimize", interrupted)
    with pytest.raises(KeyboardInterrupt):
        driver.optimize(wagon, starts=1)
    assert deferring_at_join == [0]
