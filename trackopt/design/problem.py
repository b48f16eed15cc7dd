"""A design problem: the ``design:`` section's variables, objective and constraints as pure functions of θ.

:func:`problem` turns a :class:`~trackopt.model.Model` with a ``design:`` section into a :class:`Problem`
whose ``objective(θ)`` and ``constraints(θ)`` are pure JAX functions of the design vector θ (SI values of the
design variables, in the order of ``problem.variables``); every load case is evaluated together under
``jax.vmap``. Each load case builds the shared solves its terms and constraints declared
(:class:`~trackopt.design.case.Case`), then calls their registered functions
(:mod:`~trackopt.design.objectives`, :mod:`~trackopt.design.constraints`). The section's syntax is in
:mod:`trackopt.design.spec`. Nothing is compiled until a value is asked for.
"""

from __future__ import annotations

import functools
import math
from typing import Mapping

import jax
import jax.numpy as jnp
import numpy as np

from .. import modal
from ..errors import ConfigError
from ..frequency import track_frf
from ..network import gravity_load, with_speed
from ..outputs import outputs
from .case import GRAVITY, Case
from .objectives import OBJECTIVES
from .spec import DesignSpec, Variable, parse

__all__ = ["Problem", "Variable", "problem"]


class Problem:
    """The design problem of one model (build with :func:`problem`).

    Attributes
    ----------
    model : Model
    spec : DesignSpec
    variables : tuple of Variable
    terms, constraint_specs : tuples of parsed terms and constraints
    case_names : tuple of str
    f_hz : (nf,) numpy array, Hz (log-spaced grid)
    driver : DriverSpec
        The optimiser settings of the section (``starts``, ``seed``, iterations, method).
    bounds : (lo, hi, log) numpy arrays (d,)
    baseline_theta : (d,) numpy array
        The model's values of the variables, clipped into the bounds.
    """

    def __init__(self, model, spec: DesignSpec):
        self.model = model
        self.spec = spec
        self.variables = tuple(spec.variables)
        self.terms = tuple(spec.terms)
        self.constraint_specs = tuple(spec.constraints)
        self.case_names = tuple(c.name for c in spec.cases)
        self.case_objective = spec.case_objective
        self.f_hz = np.asarray(spec.f_hz, float)
        self.driver = spec.driver
        base = [model.parameters(c.overrides) for c in spec.cases]
        self._case_params = {k: jnp.asarray([p[k] for p in base], float) for k in base[0]}
        needs = set()
        for t in self.terms:
            needs |= OBJECTIVES[t.type].needs
        for c in self.constraint_specs:
            needs |= c.needs
        self._needs = frozenset(needs)
        # One FRF solve per speed serves every output: gather all outputs and speeds once.
        outs, speeds = [], []
        for item in self.terms + self.constraint_specs:
            o_set, sp = getattr(item, "outs", None), getattr(item, "speeds", None)
            if o_set is None or not sp:
                continue
            outs += [o for o in o_set.outputs if o not in outs]
            speeds += [v for v in sp if v not in speeds]
        self._frf_outs = outputs(model, outs) if outs and "frf" in self._needs else None
        self._frf_speeds = tuple(speeds)
        self._spectrum = model.scenario.spectrum() if model.scenario is not None else None
        lo = np.array([v.lo for v in self.variables], float)
        hi = np.array([v.hi for v in self.variables], float)
        self.bounds = (lo, hi, np.array([v.log for v in self.variables]))
        self.baseline_theta = np.clip(np.array([model.value(v.name) for v in self.variables], float), lo, hi)

    # ----- parameters ------------------------------------------------------------------------------
    @property
    def n_cases(self) -> int:
        return len(self.case_names)

    @property
    def starts(self) -> int:
        return self.driver.starts

    @property
    def seed(self) -> int:
        return self.driver.seed

    def params(self, theta) -> dict:
        """Stacked parameter dict for every load case (each leaf shape (n_cases,)) at design θ."""
        p = dict(self._case_params)
        for j, v in enumerate(self.variables):
            for m in v.members:
                p[m] = jnp.broadcast_to(theta[j], (self.n_cases,))
        return p

    def params_dict(self, theta) -> dict[str, float]:
        """Design θ as {parameter name: SI value} (group members listed individually)."""
        return {m: float(theta[j]) for j, v in enumerate(self.variables) for m in v.members}

    # ----- one load case ---------------------------------------------------------------------------
    def case(self, p) -> Case:
        """The shared solves of one load case at parameters ``p`` (only those the problem needs)."""
        model, net, needs = self.model, self.model.network, self._needs
        if net.has_contacts and model.scenario is not None:
            # eigenvalue constraints (stability, damping) of a model with creep forces at the top speed,
            # where the creep damping is least; the critical_speed constraint covers the whole band
            mats = model.matrices(with_speed(net, p, model.scenario.speed_max_m_s))
        else:
            mats = model.matrices(p)
        n_massless = model.n_massless
        omega = lam = q_static = H = None
        if "undamped" in needs:
            omega = modal.undamped_modes_condensed(mats.M, mats.C, mats.K, n_massless).omega_rad_s
        if "complex" in needs:
            lam = modal.complex_eigenvalues(mats.M, mats.C, mats.K, n_massless)
        if "static" in needs:  # static deflection under gravity, q_s = K⁻¹ f_g (dampers carry no static force)
            q_static = jnp.linalg.solve(mats.K, gravity_load(net, p, GRAVITY))
        if self._frf_outs is not None:
            w = 2 * jnp.pi * jnp.asarray(self.f_hz)
            H = jax.vmap(lambda v: track_frf(model, self._frf_outs, p, v, w))(
                jnp.asarray(self._frf_speeds))  # (n_speeds, nf, n_outputs)
        return Case(model, p, mats, self.f_hz, self._spectrum, self._frf_outs, self._frf_speeds, H,
                    omega, lam, q_static)

    def _case_values(self, p):
        case = self.case(p)
        out = {"terms": [OBJECTIVES[t.type].evaluate(t, case) for t in self.terms], "g": [], "value": [],
               "limit": []}
        for c in self.constraint_specs:
            g, value, limit = c.evaluate(case)
            out["g"].append(g)
            out["value"].append(value)
            out["limit"].append(limit)
        cat = lambda xs: jnp.concatenate([jnp.atleast_1d(x) for x in xs]) if xs else jnp.zeros(0)  # noqa: E731
        return {k: cat(v) for k, v in out.items()}

    def evaluate(self, theta) -> dict:
        """Every load case at θ: ``terms`` (n_cases, n_terms), ``g``, ``value``, ``limit`` (n_cases, n_entries)."""
        return jax.vmap(self._case_values)(self.params(theta))

    # ----- compiled pieces (built on first use) ----------------------------------------------------------
    @functools.cached_property
    def _jit_evaluate(self):
        return jax.jit(self.evaluate)

    @functools.cached_property
    def baseline_terms(self) -> np.ndarray:
        """The raw term values at the baseline (n_cases, n_terms): the normalisation of the objective.

        Evaluated (and compiled) on first use, also when that is inside a traced objective."""
        with jax.ensure_compile_time_eval():
            return np.asarray(self._jit_evaluate(jnp.asarray(self.baseline_theta))["terms"])

    @property
    def _term_scale(self) -> np.ndarray:
        raw = self.baseline_terms
        return np.where(np.abs(raw) > 0, np.abs(raw), 1.0)

    # ----- what the optimiser sees ---------------------------------------------------------------------
    def _aggregate(self, terms):
        weights = jnp.asarray([t.weight for t in self.terms])
        per_case = jnp.sum(weights * terms / jnp.asarray(self._term_scale), axis=1)
        return jnp.max(per_case) if self.case_objective == "max" else jnp.mean(per_case)

    def objective(self, theta):
        """Weighted sum of the terms, each divided by its baseline value; aggregated over load cases."""
        return self._aggregate(self.evaluate(theta)["terms"])

    def objective_and_constraints(self, theta):
        """(objective, constraints) from one evaluation of every load case: what the optimiser calls."""
        ev = self.evaluate(theta)
        return self._aggregate(ev["terms"]), ev["g"].ravel()

    def constraints(self, theta):
        """All constraint entries of all load cases, normalised, each <= 0 when satisfied."""
        return self.evaluate(theta)["g"].ravel()

    @property
    def constraint_labels(self) -> list[str]:
        labels = [lab for c in self.constraint_specs for lab in c.labels]
        if self.n_cases == 1:
            return labels
        return [f"{lab} [{case}]" for case in self.case_names for lab in labels]

    def report(self, theta, tol: float = 1e-6) -> dict:
        """Concrete evaluation at θ for reports: parameters, objective, terms, frequencies, constraints.

        ``tol``: a constraint entry counts as satisfied when ``g <= tol``.
        """
        theta = jnp.asarray(theta, float)
        ev = jax.tree_util.tree_map(np.asarray, self._jit_evaluate(theta))
        obj = float(self._aggregate(jnp.asarray(ev["terms"])))
        freqs = []
        p_all = self.params(theta)
        for c in range(self.n_cases):
            pc = {k: v[c] for k, v in p_all.items()}
            mats = self.model.matrices(pc)
            om = modal.undamped_modes_condensed(mats.M, mats.C, mats.K, self.model.n_massless).omega_rad_s
            freqs.append([float(x) / (2 * math.pi) for x in np.asarray(om)])
        rows = []
        g = ev["g"]
        for ci, case in enumerate(self.case_names):
            k = 0
            for spec in self.constraint_specs:
                for lab in spec.labels:
                    name = lab if self.n_cases == 1 else f"{lab} [{case}]"
                    rows.append({
                        "name": name,
                        "type": spec.type,
                        "value": float(ev["value"][ci, k]),
                        "limit": float(ev["limit"][ci, k]),
                        "unit": spec.unit,
                        "g": float(g[ci, k]),
                        "satisfied": bool(g[ci, k] <= tol),
                    })
                    k += 1
        terms = [
            {"name": t.label, "unit": t.unit, "values": {case: float(ev["terms"][ci, j])
                                                           for ci, case in enumerate(self.case_names)}}
            for j, t in enumerate(self.terms)
        ]
        return {
            "params": self.params_dict(np.asarray(theta)),
            "objective": obj,
            "objective_terms": terms,
            "natural_frequencies_hz": freqs[0],
            "natural_frequencies_hz_by_case": dict(zip(self.case_names, freqs)),
            "constraints": rows,
        }


def problem(model, design: Mapping | None = None) -> Problem:
    """Read ``design`` (default: the model's ``design:`` section) into a :class:`Problem`.

    Raises ConfigError (one line, naming the file and the key) on bad input. Nothing is compiled here.
    """
    design = model.design if design is None else design
    try:
        return Problem(model, parse(model, design))
    except ConfigError as exc:
        raise exc.with_source(model.source) if model.source and not exc.source else exc
