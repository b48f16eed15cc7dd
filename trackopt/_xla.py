"""The XLA:CPU workaround for jaxlib 0.10.2–0.11.x (re-exported as ``trackopt.configure_xla_cpu``).

jaxlib 0.10.2 and 0.11.0 hang (threads wait forever on a futex) on some vmapped graphs: the YNN fusion path
(jax-ml/jax#39257) and the multi-threaded Eigen pool under batched LAPACK calls. The optimiser's vmapped
L-BFGS over frequency responses hits both. The flags below avoid them at a few per cent of speed.

XLA reads ``XLA_FLAGS`` once, when JAX starts its CPU backend, so the flags can only act if they are set
before the first computation. ``import trackopt`` therefore applies them (for the affected jaxlib versions
only); the CLIs and the test suite call :func:`configure_xla_cpu` explicitly as well. A user's own
``XLA_FLAGS`` settings are kept and win; ``TRACKOPT_XLA_WORKAROUND=0`` turns the workaround off.
"""

from __future__ import annotations

import os
import sys
import warnings

__all__ = ["configure_xla_cpu", "AFFECTED_JAXLIB", "OPT_OUT_ENV"]

#: jaxlib versions with the hang: [first, first unaffected).
AFFECTED_JAXLIB = ((0, 10, 2), (0, 12, 0))
#: Environment variable that turns the workaround off when set to 0, false, no or off.
OPT_OUT_ENV = "TRACKOPT_XLA_WORKAROUND"

_FLAGS = (
    ("xla_cpu_experimental_ynn_fusion_type", "--xla_cpu_experimental_ynn_fusion_type="),
    ("xla_cpu_multi_thread_eigen", "--xla_cpu_multi_thread_eigen=false"),
    ("xla_cpu_enable_concurrency_optimized_scheduler", "--xla_cpu_enable_concurrency_optimized_scheduler=false"),
)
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


def configure_xla_cpu() -> list[str]:
    """Add the workaround flags to ``XLA_FLAGS`` when the installed jaxlib needs them.

    Returns the flags added (empty when none were needed, the user opted out, or the user's own
    ``XLA_FLAGS`` already set them). Warns once when a JAX backend already exists, since XLA then ignores
    the change.
    """
    global _warned
    if os.environ.get(OPT_OUT_ENV, "").strip().lower() in ("0", "false", "no", "off"):
        return []
    version = _jaxlib_version()
    lo, hi = AFFECTED_JAXLIB
    if version is None or not lo <= version < hi:
        return []
    flags = os.environ.get("XLA_FLAGS", "")
    extra = [flag for key, flag in _FLAGS if key not in flags]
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
