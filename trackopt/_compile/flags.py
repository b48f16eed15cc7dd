"""The XLA:CPU flags and compiler options of trackopt's programs: a workaround for a hang of jaxlib
0.10.2–0.11.x (set at import), and faster compilation of trackopt's own programs on jaxlib 0.10.x.

jaxlib 0.10.2 and 0.11.0 hang (threads wait forever on a futex) on some vmapped graphs: the YNN fusion path
(jax-ml/jax#39257) and the multi-threaded Eigen pool under batched LAPACK calls. The optimiser's vmapped
L-BFGS over frequency responses hits both. The flags below avoid them at a few per cent of speed.

XLA reads ``XLA_FLAGS`` once, when JAX starts its CPU backend, so the flags can only act if they are set
before the first computation. ``import trackopt`` therefore applies the hang workaround (for the affected
jaxlib versions only, :func:`configure_xla_cpu`); nothing else of XLA's behaviour changes for the programs
of a user's process. A user's own ``XLA_FLAGS`` settings are kept and win; ``TRACKOPT_XLA_WORKAROUND=0``
turns every flag and option here off.

Compilation: trackopt's programs are many and small to medium (a model's matrices, an eigen-solve, a
frequency response with its derivative), and on XLA:CPU compiling them costs more than running them.
XLA's newer MLIR fusion emitters cost ~70 ms per program on a 2-core machine even for one multiplication;
the LLVM emitters they replace take ~40 ms, and ~25 % less on the medium programs. The frequency responses
run as fast with them. So trackopt's own programs are compiled with the LLVM emitters, per program
(:func:`program_options`, ``compiler_options`` of their ``jax.jit``), on the jaxlib versions this was
measured on (:data:`FAST_COMPILE_JAXLIB`; XLA aborts on an option it does not know, so it is never set
for a version that might not have it). The CLIs and the test suite, whose processes run trackopt's
programs alone, set the same choice process-wide (``configure_xla_cpu(fast_compile=True)``), which also
covers the operations they run outside ``jit``.

The optimiser's value and gradient, compiled once and run hundreds of times, is one of them: on the ICE
design problem (air springs, damper end bushes, flexible body) the LLVM emitters compile it in 14 s instead
of 39 s and run it as fast (61 against 69 ms for 4 starts); on the small problems they run it up to 40 %
slower, 1–2 ms a call: under a second over a design run (``benchmarks/bench_gradient.py``). At the other
end, a large program compiled to run once (a report's modes and responses) is compiled with LLVM's optimisation off as well (:func:`once_program_options`):
it compiles in less than half the time and runs in a few more milliseconds.

LAPACK threads: jaxlib's CPU eigen-solves and factorisations call scipy's OpenBLAS, whose worker threads
spin after every call. On the 20–40-row matrices of a vehicle they do not speed the call up; they hold a
core that a second thread of the process (a report compiling beside the optimiser, the other test worker)
needs. So the CLIs and the test suite also run OpenBLAS on one thread (``OPENBLAS_NUM_THREADS=1``, read by
OpenBLAS when it loads, at the first LAPACK call): the ICE design problem's value and gradient then runs in
~10 ms and ~16 ms of CPU instead of ~15 ms and ~30 ms. A user's own ``OPENBLAS_NUM_THREADS``,
``GOTO_NUM_THREADS`` or ``OMP_NUM_THREADS`` is kept.

Several CPU devices (``--xla_force_host_platform_device_count``): on jaxlib 0.10.2 two devices that run
LAPACK calls (``solve``, ``eigh``, ``eig``) at the same time hang within a few calls, with every thread of
the process parked. So a study split over several CPU devices runs them one after another on those
versions (:func:`cpu_devices_one_at_a_time`, used by :class:`trackopt.study.devices.Sharded`; the study
CLI says so): the split, its padding and the bit-identical table stay, the parallelism does not.
"""

from __future__ import annotations

import os
import sys
import warnings

__all__ = ["configure_xla_cpu", "program_options", "once_program_options",
           "cpu_devices_one_at_a_time", "AFFECTED_JAXLIB", "FAST_COMPILE_JAXLIB", "OPT_OUT_ENV"]

#: jaxlib versions with the hang: [first, first unaffected).
AFFECTED_JAXLIB = ((0, 10, 2), (0, 12, 0))
#: jaxlib versions on which the faster-compiling emitters were measured (and whose XLA knows the flag).
FAST_COMPILE_JAXLIB = ((0, 10, 2), (0, 11, 0))
#: Environment variable that turns the workaround off when set to 0, false, no or off.
OPT_OUT_ENV = "TRACKOPT_XLA_WORKAROUND"

_FLAGS = (
    ("xla_cpu_experimental_ynn_fusion_type", "--xla_cpu_experimental_ynn_fusion_type="),
    ("xla_cpu_multi_thread_eigen", "--xla_cpu_multi_thread_eigen=false"),
    ("xla_cpu_enable_concurrency_optimized_scheduler", "--xla_cpu_enable_concurrency_optimized_scheduler=false"),
)
#: The environment variables OpenBLAS takes its thread count from (a user's setting is kept).
_LAPACK_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
_FAST_COMPILE_FLAGS = (("xla_cpu_use_fusion_emitters", "--xla_cpu_use_fusion_emitters=false"),)
_warned = False


def _jaxlib_version():
    try:
        from importlib.metadata import version

        return tuple(int(x) for x in version("jaxlib").split(".")[:3])
    except Exception:  # no metadata, or a development version string: leave XLA alone
        return None


def _backend_started() -> bool:
    """True when JAX has already created a backend (the flags would come too late)."""
    xb = sys.modules.get("jax._src.xla_bridge")
    backends = getattr(xb, "_backends", None) if xb is not None else None
    return bool(backends)


def _in_range(version, bounds) -> bool:
    """jaxlib ``version`` (None when unknown) lies in ``bounds`` = [first, first outside)."""
    return version is not None and bounds[0] <= version < bounds[1]


def _wanted_flags(version, fast_compile: bool = False) -> tuple:
    """The (key, flag) pairs for jaxlib ``version``: the hang workaround, and with ``fast_compile`` the
    compile-speed flag, each only inside its version range."""
    return ((_FLAGS if _in_range(version, AFFECTED_JAXLIB) else ())
            + (_FAST_COMPILE_FLAGS if fast_compile and _in_range(version, FAST_COMPILE_JAXLIB) else ()))


def _opted_out() -> bool:
    return os.environ.get(OPT_OUT_ENV, "").strip().lower() in ("0", "false", "no", "off")


def _compile_options_apply() -> bool:
    """Whether the per-program compiler options below apply: a jaxlib of :data:`FAST_COMPILE_JAXLIB`, where
    they were measured, and no opt-out."""
    return not _opted_out() and _in_range(_jaxlib_version(), FAST_COMPILE_JAXLIB)


def program_options() -> dict | None:
    """``compiler_options`` for ``jax.jit`` of one of trackopt's ordinary programs (compiled once, run a few
    times: a model's matrices, an eigen-solve, a response): the LLVM emitters, which compile faster. None
    (XLA's defaults) outside :data:`FAST_COMPILE_JAXLIB` or when the flags are opted out of."""
    return {"xla_cpu_use_fusion_emitters": False} if _compile_options_apply() else None


def once_program_options() -> dict | None:
    """``compiler_options`` for ``jax.jit`` of a large program that runs once or a few times after its
    compilation: a design problem's baseline evaluation, a report's modes and response summaries. LLVM's
    optimisation passes off (``xla_backend_optimization_level=0``; the HLO passes are unchanged), which
    compiles the ICE design problem's evaluation in ~3.3 s instead of ~8.5 s, and runs it in ~25 ms
    instead of ~10 ms; the values agree to rounding (measured ≤ 1.3e-15 relative); with the LLVM
    emitters of :func:`program_options`. None (XLA's defaults) outside :data:`FAST_COMPILE_JAXLIB`, where
    it was not measured, or when the flags are opted out of; the emitters alone when the user's
    ``XLA_FLAGS`` sets an optimisation level of its own."""
    if not _compile_options_apply():
        return None
    if "xla_backend_optimization_level" in os.environ.get("XLA_FLAGS", ""):
        return program_options()
    return {"xla_backend_optimization_level": 0, **program_options()}


def configure_xla_cpu(fast_compile: bool = False) -> list[str]:
    """Add the hang workaround to ``XLA_FLAGS`` for the installed jaxlib (what ``import trackopt`` does);
    ``fast_compile`` also sets the LLVM emitters process-wide and one OpenBLAS thread for LAPACK (the CLIs
    and the test suite, whose processes run trackopt's programs only; see the module docstring).

    Returns the flags added (empty when none were needed, the user opted out, or the user's own
    ``XLA_FLAGS`` already set them). Warns once when a JAX backend already exists, since XLA then ignores
    the change.
    """
    global _warned
    if _opted_out():
        return []
    if fast_compile and not any(os.environ.get(v) for v in _LAPACK_THREAD_VARS):
        os.environ["OPENBLAS_NUM_THREADS"] = "1"  # read when OpenBLAS loads (jaxlib's first LAPACK call)
    wanted = _wanted_flags(_jaxlib_version(), fast_compile)
    flags = os.environ.get("XLA_FLAGS", "")
    extra = [flag for key, flag in wanted if key not in flags]
    if not extra:
        return []
    if _backend_started():
        if not _warned:
            warnings.warn("trackopt: JAX started its backend before trackopt could set the XLA:CPU workaround "
                          "flags (jaxlib 0.10.2–0.11 hangs on some vmapped programs); import trackopt first, or "
                          f"set XLA_FLAGS yourself ({' '.join(extra)})", RuntimeWarning, stacklevel=2)
            _warned = True
        return []
    os.environ["XLA_FLAGS"] = " ".join([flags] + extra).strip()
    return extra


def cpu_devices_one_at_a_time(devices) -> bool:
    """Whether programs on ``devices`` must run one after another rather than at once: more than one CPU
    device on a jaxlib of :data:`AFFECTED_JAXLIB` (measured hanging on 0.10.2, see the module docstring),
    unless the workarounds are opted out of. GPUs and TPUs, and a single device, are unaffected."""
    return (len(devices) > 1 and all(d.platform == "cpu" for d in devices)
            and not _opted_out() and _in_range(_jaxlib_version(), AFFECTED_JAXLIB))
