"""trackopt: vibration analysis and differentiable design optimisation of railway vehicle suspensions.

Importing trackopt switches JAX to float64 (``jax_enable_x64``) for the whole process: every array in the
numerical core is float64 or complex128, and all quantities inside are SI. For the jaxlib versions with a
known XLA:CPU hang it also sets workaround flags before JAX starts, and on jaxlib 0.10 a faster-compiling
choice of XLA's emitters (see :func:`configure_xla_cpu` and :func:`hot_program_options`;
``TRACKOPT_XLA_WORKAROUND=0`` opts out).

The public surface: :func:`load` (a config file → :class:`Model`), the core modules (``network``,
``outputs``, ``state_space``, ``modal``, ``stability``, ``frequency``, ``random_response``, ``sdof``,
``aggregates``, ``comfort``, ``track`` (irregularity spectra), ``superstructure`` (rails, pads, sleepers,
ballast), ``flexible`` (bending modes of a free–free beam), ``profiles``, ``simulation``, ``hunting``, ``friction``,
``response``), and the analysis, design and study layers (``analysis``, ``design``, ``study``).
"""

import sys as _sys

if _sys.argv[:1] == ["-m"]:  # ``python -m trackopt.X`` is importing its package: an interrupt during the imports
    from . import interrupts as _interrupts  # ends it quietly (the command installs its own handler)

    _interrupts.install_early()

from ._xla import configure_xla_cpu, cpu_devices_one_at_a_time, hot_program_options, once_program_options  # noqa: E402

configure_xla_cpu()

import jax as _jax  # noqa: E402

_jax.config.update("jax_enable_x64", True)

from importlib.metadata import PackageNotFoundError as _PackageNotFoundError, version as _version  # noqa: E402

try:
    __version__ = _version("trackopt")
except _PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

from . import (aggregates, comfort, flexible, frequency, friction, hunting, modal, outputs, profiles,  # noqa: E402
               random_response, sdof, simulation, stability, state_space, superstructure, track)
from .config import load  # noqa: E402
from .errors import ConfigError  # noqa: E402
from .model import Model, Scenario  # noqa: E402
from .network import Matrices, Network  # noqa: E402

__all__ = [
    "__version__",
    "configure_xla_cpu",
    "cpu_devices_one_at_a_time",
    "hot_program_options",
    "once_program_options",
    "load",
    "ConfigError",
    "Model",
    "Scenario",
    "Matrices",
    "Network",
    "aggregates",
    "comfort",
    "frequency",
    "friction",
    "hunting",
    "modal",
    "outputs",
    "profiles",
    "random_response",
    "sdof",
    "simulation",
    "stability",
    "state_space",
    "track",
]
