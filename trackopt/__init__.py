"""trackopt: vibration analysis and differentiable design optimisation of railway vehicle suspensions.

Importing trackopt switches JAX to float64 (``jax_enable_x64``): every array in the numerical core is
float64 or complex128, and all quantities inside are SI.
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

__version__ = "0.1.0"

from .config import load  # noqa: E402
from .errors import ConfigError  # noqa: E402
from .model import Model, Scenario  # noqa: E402
from .network import Matrices, Network  # noqa: E402

__all__ = ["load", "ConfigError", "Model", "Scenario", "Matrices", "Network"]
