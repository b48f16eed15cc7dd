"""Design optimisation: a config's ``design:`` section as a problem, the optimiser, and the result.

The line a design takes through this package:

* :mod:`~trackopt.design.spec` — the ``design:`` section parsed into typed specs (variables, objective
  terms, constraints, load cases, driver settings);
* :mod:`~trackopt.design.quantity` — the one protocol of what a problem evaluates: a quantity of a load
  case (what it needs and reads across cases, its value) and, for a constraint, its bound;
* :mod:`~trackopt.design.objectives`, :mod:`~trackopt.design.constraints` — the objective and constraint
  types, registered by name (add your own with :func:`register_objective` / :func:`register_constraint`);
* :mod:`~trackopt.design.problem` — :class:`Problem`: θ → per-load-case parameters → shared solves →
  objective and constraint values, compiled lazily;
* :mod:`~trackopt.design.optimizer` — model-free minimisation (bounds by reparametrisation, augmented
  Lagrangian, optax, vmapped starts);
* :mod:`~trackopt.design.driver` — :func:`optimize` (a problem's starts, the optimiser and the reports);
* :mod:`~trackopt.design.report`, :mod:`~trackopt.design.result` — the report's figures and
  :class:`OptimizationResult` (table, markdown, JSON, figures, save);
* :mod:`~trackopt.design.check` — :func:`check_gradients`, AD against finite differences with a verdict.
"""

from .case import Case
from .constraints import CONSTRAINTS, register_constraint
from .objectives import OBJECTIVES, Term, register_objective
from .optimizer import Box, Result, Settings, minimize, sample_starts
from .problem import Problem, problem
from .check import check_gradients, gradient_summary
from .driver import optimize, settings_of
from .quantity import Constraint, FrfRequest, Quantity
from .result import OptimizationResult
from .spec import DesignSpec, DriverSpec, LoadCase, Variable

__all__ = [
    "Case",
    "CONSTRAINTS",
    "register_constraint",
    "Constraint",
    "Quantity",
    "FrfRequest",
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
