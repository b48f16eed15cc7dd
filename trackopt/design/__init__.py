"""Design optimisation: a config's ``design:`` section as a problem, the optimiser, and the result.

The line a design takes through this package:

* :mod:`~trackopt.design.spec` — the ``design:`` section parsed into typed specs (variables, objective
  terms, constraints, load cases, driver settings);
* :mod:`~trackopt.design.objectives`, :mod:`~trackopt.design.constraints` — one pure function per
  objective or constraint type, registered by name (add your own with :func:`register_objective` /
  :func:`register_constraint`);
* :mod:`~trackopt.design.problem` — :class:`Problem`: θ → per-load-case parameters → shared solves →
  objective and constraint values, compiled lazily;
* :mod:`~trackopt.design.optimizer` — model-free minimisation (bounds by reparametrisation, augmented
  Lagrangian, optax, vmapped starts);
* :mod:`~trackopt.design.result` — :func:`optimize` and :class:`OptimizationResult` (table, JSON, report,
  figures), :func:`check_gradients`.
"""

from .case import Case
from .constraints import CONSTRAINTS, register_constraint
from .objectives import OBJECTIVES, Term, register_objective
from .optimizer import Box, Result, Settings, minimize, sample_starts
from .problem import Problem, problem
from .result import OptimizationResult, check_gradients, gradient_summary, optimize, settings_of
from .spec import DesignSpec, DriverSpec, LoadCase, Variable

__all__ = [
    "Case",
    "CONSTRAINTS",
    "register_constraint",
    "OBJECTIVES",
    "Term",
    "register_objective",
    "DesignSpec",
    "DriverSpec",
    "LoadCase",
    "settings_of",
    "Problem",
    "Variable",
    "problem",
    "optimize",
    "OptimizationResult",
    "check_gradients",
    "gradient_summary",
    "minimize",
    "Box",
    "Settings",
    "Result",
    "sample_starts",
]
