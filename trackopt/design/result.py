"""Optimise a model's suspension: :func:`optimize` runs a config's design problem and reports on it.

``python -m trackopt.optimize`` is a thin shell over :func:`optimize`; the result object writes
``result.json``, a markdown report and figures.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from . import problem as design_mod
from ..model import Model
from .optimizer import Box, Result, Settings, minimize, sample_starts
from ..units import format_quantity

__all__ = ["OptimizationResult", "optimize", "check_gradients", "settings_of"]


@dataclasses.dataclass
class OptimizationResult:
    """Baseline and optimised design of one problem, with the optimiser's record."""

    problem: design_mod.Problem
    baseline: dict
    optimized: dict
    result: Result
    seed: int
    starts: int
    wall_time_s: float

    @property
    def converged(self) -> bool:
        return self.result.converged

    @property
    def feasible(self) -> bool:
        return self.result.feasible

    def bands_hz(self) -> list[list[float]]:
        sc = self.problem.model.scenario
        return [] if sc is None else [[b.lo_rad_s / (2 * math.pi), b.hi_rad_s / (2 * math.pi)] for b in sc.bands()]

    def before_after(self) -> dict:
        """The curves of the before/after figure, computed here so that figures compute no physics.

        Models with track inputs: ``kind "frf"``, the transmissibility |H| of the reported body's
        displacement at nominal speed on a log grid over the problem's band, per design and load case.
        Lateral models without track inputs: ``kind "damping"``, the least damping ratio of the oscillating
        roots against speed (1 m/s to 2 V_max). Otherwise ``kind "none"``.
        """
        import jax.numpy as jnp

        from .. import frequency, hunting
        from .._numerics.eig import STABLE_RTOL
        from ..outputs import outputs
        from ..response import reported_response

        pr = self.problem
        model = pr.model
        designs = ((self.baseline, "--", "baseline"), (self.optimized, "-", "optimised"))

        def case_params(d):
            theta = jnp.asarray([d["params"][var.members[0]] for var in pr.variables])
            p_all = pr.params(theta)
            return [{k: val[c] for k, val in p_all.items()} for c in range(pr.n_cases)]

        if model.network.inputs:
            rep = reported_response(model)
            outs = outputs(model, [("displacement", rep.body, 0.0, 0.0, 0.0, rep.direction)])
            f = np.geomspace(max(pr.f_hz[0], 0.05), pr.f_hz[-1], 800)
            v = model.scenario.speed_nominal_m_s if model.scenario is not None else 30.0
            curves = []
            for d, style, name in designs:
                for case, p in zip(pr.case_names, case_params(d)):
                    h = np.abs(np.asarray(frequency.track_frf(model, outs, p, v, 2 * np.pi * jnp.asarray(f))[:, 0]))
                    curves.append((name + ("" if pr.n_cases == 1 else f" [{case}]"), style, h))
            return {"kind": "frf", "f_hz": f, "curves": curves, "body": rep.body, "motion": rep.motion,
                    "speed_m_s": v}
        if not model.network.has_contacts:
            return {"kind": "none"}
        sc = model.scenario
        vmax = sc.speed_max_m_s if sc is not None else model.params.get("speed", 50.0)
        v = np.linspace(1.0, 2.0 * vmax, 300)
        curves = []
        for d, style, name in designs:
            lam = np.asarray(hunting.speed_sweep_eigenvalues(model, case_params(d)[0], v))
            mag = np.abs(lam)
            zeta = np.where(lam.imag > STABLE_RTOL * mag.max(), -lam.real / np.where(mag > 0, mag, 1.0), np.inf)
            curves.append((name, style, zeta.min(axis=1)))
        return {"kind": "damping", "speeds_m_s": v, "curves": curves,
                "band_m_s": None if sc is None else (sc.speed_min_m_s, sc.speed_max_m_s)}

    def plot(self) -> dict:
        """The figures of the result: {file name: matplotlib figure}."""
        from .. import plots

        return {"transmissibility.png": plots.transmissibility_before_after(self.before_after(), self.bands_hz()),
                "frequencies.png": plots.frequencies_against_bands(self),
                "convergence.png": plots.convergence(self)}

    def to_json(self) -> dict:
        def design(d):
            return {
                "params": d["params"],
                "objective": d["objective"],
                "objective_terms": d["objective_terms"],
                "natural_frequencies_hz": d["natural_frequencies_hz"],
                "natural_frequencies_hz_by_case": d["natural_frequencies_hz_by_case"],
                "constraints": [{k: c[k] for k in ("name", "value", "limit", "satisfied", "unit", "g", "active")}
                                for c in d["constraints"]],
            }

        sc = self.problem.model.scenario
        return {
            "model": self.problem.model.name,
            "baseline": design(self.baseline),
            "optimized": design(self.optimized),
            "bands_hz": self.bands_hz(),
            "band_labels": [] if sc is None else [f"{b.excitation} k={b.harmonic}" for b in sc.bands()],
            "feasible": self.feasible,
            "converged": self.converged,
            "interrupted": self.result.interrupted,
            "iterations": self.result.iterations,
            "evaluations": self.result.evaluations,
            "seed": self.seed,
            "starts": self.starts,
            "best_start": self.result.best_start,
            "load_cases": list(self.problem.case_names),
            "wall_time_s": self.wall_time_s,
            "history": self.result.history,
        }

    # ----- text ----------------------------------------------------------------------------------------
    def table(self) -> str:
        pr = self.problem
        lines = [pr.model.name, ""]
        status = "feasible" if self.feasible else "INFEASIBLE: no start satisfied every constraint"
        lines.append(f"Result: {status}; {'converged' if self.converged else 'not converged'}"
                     f"{' (interrupted)' if self.result.interrupted else ''}; best of {self.starts} starts "
                     f"(#{self.result.best_start}), {self.result.iterations} iterations, "
                     f"{self.wall_time_s:.1f} s")
        lines.append("")
        lines.append(f"  {'parameter':<14} {'baseline':>14} {'optimized':>14} {'bounds':>28}")
        for j, v in enumerate(pr.variables):
            b = self.baseline["params"][v.members[0]]
            o = self.optimized["params"][v.members[0]]
            bounds = f"[{format_quantity(v.lo, v.kind)}, {format_quantity(v.hi, v.kind)}]"
            lines.append(f"  {v.name:<14} {format_quantity(b, v.kind):>14} {format_quantity(o, v.kind):>14} {bounds:>28}")
        lines.append("")
        lines.append(f"  {'objective (baseline = weights summed)':<48} {self.baseline['objective']:>12.5g} "
                     f"{self.optimized['objective']:>12.5g}")
        for tb, to in zip(self.baseline["objective_terms"], self.optimized["objective_terms"]):
            for case in tb["values"]:
                name = tb["name"] + ("" if len(tb["values"]) == 1 else f" [{case}]")
                lines.append(f"    {name:<46} {tb['values'][case]:>12.5g} {to['values'][case]:>12.5g} {tb['unit']}")
        lines.append("")
        bands = self.bands_hz()
        sc = pr.model.scenario
        labels = [] if sc is None else [f"{b.excitation} k={b.harmonic}" for b in sc.bands()]
        if bands:
            lines.append("  excited bands [Hz]: " + ", ".join(f"{lab} {lo:.2f}–{hi:.2f}" for (lo, hi), lab in zip(bands, labels)))
        sc = pr.model.scenario
        if sc is not None and not pr.model.network.has_contacts:
            from ..response import band_note, modes_below_band_note

            if sc.spectrum() is not None:
                lines.append("  " + band_note(pr.model, sc.speed_nominal_m_s, pr.f_hz))
            for d, name in ((self.baseline, "baseline"), (self.optimized, "optimised")):
                for case, freqs in d["natural_frequencies_hz_by_case"].items():
                    note = modes_below_band_note(pr.model, sc.speed_nominal_m_s, freqs)
                    if note:
                        lines.append(f"  {name}{'' if pr.n_cases == 1 else f' [{case}]'}: {note}")
        if pr.model.network.has_contacts:
            lines.append("  natural frequencies: not shown (the creep stiffness is not symmetric; see the "
                         "complex modes of `python -m trackopt.analyze`)")
        for case in ([] if pr.model.network.has_contacts else pr.case_names):
            fb = self.baseline["natural_frequencies_hz_by_case"][case]
            fo = self.optimized["natural_frequencies_hz_by_case"][case]
            lines.append(f"  natural frequencies [Hz] {'' if len(pr.case_names) == 1 else f'[{case}]'}")
            for i, (a, b) in enumerate(zip(fb, fo), 1):
                lines.append(f"    mode {i:>2}: {a:>9.3f} -> {b:>9.3f}   {_band_note(a, bands, labels)} -> "
                             f"{_band_note(b, bands, labels)}")
        lines.append("")
        lines.append(f"  {'constraint':<58} {'baseline':>11} {'optimized':>11} {'limit':>11}  status")
        for cb, co in zip(self.baseline["constraints"], self.optimized["constraints"]):
            status = "ok" if co["satisfied"] else "VIOLATED"
            if co["satisfied"] and co.get("active"):
                status = "ok (active)"
            lines.append(f"  {co['name'][:58]:<58} {cb['value']:>11.4g} {co['value']:>11.4g} {co['limit']:>11.4g}  {status}")
        return "\n".join(lines)

    def markdown(self) -> str:
        j = self.to_json()
        out = [f"# Suspension optimisation: {j['model']}", ""]
        out.append(f"- result: {'feasible' if j['feasible'] else '**infeasible**'}, "
                   f"{'converged' if j['converged'] else 'not converged'}; seed {j['seed']}, {j['starts']} starts "
                   f"(best #{j['best_start']}), {j['iterations']} iterations, {j['evaluations']} evaluations, "
                   f"{j['wall_time_s']:.1f} s")
        out.append(f"- load cases: {', '.join(j['load_cases'])}")
        out.append("")
        out.append("```")
        out.append(self.table())
        out.append("```")
        out.append("")
        out.append("Figures: `transmissibility.png` (before/after, excited bands shaded), "
                   "`frequencies.png` (natural frequencies against the bands), `convergence.png`.")
        return "\n".join(out) + "\n"

    def save(self, out: str, progress: Callable[[str], None] | None = None) -> list[str]:
        """Write ``result.json``, ``report.md`` and the figures into ``out`` (each atomically)."""
        from .. import plots
        from ..io import write_json, write_text

        say = progress or (lambda msg: None)
        os.makedirs(out, exist_ok=True)
        written = []
        path = os.path.join(out, "result.json")
        write_json(path, self.to_json())
        written.append(path)
        path = os.path.join(out, "report.md")
        write_text(path, self.markdown())
        written.append(path)
        for name, fig in self.plot().items():
            path = os.path.join(out, name)
            plots.save(fig, path)
            written.append(path)
        for p in written:
            say(f"wrote {p}")
        return written


def _band_note(f_hz, bands, labels=None) -> str:
    labels = labels or [f"band {i + 1}" for i in range(len(bands))]
    inside = [lab for (lo, hi), lab in zip(bands, labels) if lo <= f_hz <= hi]
    return ("in " + ", ".join(inside)) if inside else "out of all bands"


def settings_of(driver) -> Settings:
    """The optimiser :class:`~trackopt.design.optimizer.Settings` of a ``design.optimizer`` DriverSpec."""
    return Settings(method=driver.method, outer_iterations=driver.outer_iterations,
                    inner_iterations=driver.inner_iterations, learning_rate=driver.learning_rate)


def optimize(model: Model, *, seed: int | None = None, starts: int | None = None,
             progress: Callable[[dict], None] | None = None, problem: design_mod.Problem | None = None,
             settings: Settings | None = None) -> OptimizationResult:
    """Run the design problem of ``model`` (its ``design:`` section) from many starts at once.

    Parameters
    ----------
    model : Model
    seed, starts : int, optional
        Override the config's ``design.optimizer`` seed and number of starts.
    progress : callable, optional
        Receives a dict after each outer (augmented-Lagrangian) iteration.
    problem : Problem, optional
        An already built problem of ``model`` (default: built from its ``design:`` section).
    settings : Settings, optional
        Optimiser settings replacing those of the config's ``design.optimizer`` (the driver spec).
    """
    t0 = time.perf_counter()
    pr = design_mod.problem(model) if problem is None else problem
    seed = pr.seed if seed is None else int(seed)
    n_starts = pr.starts if starts is None else int(starts)
    settings = settings_of(pr.driver) if settings is None else settings
    box = Box(*pr.bounds)
    x0 = sample_starts(box, n_starts, seed, first=pr.baseline_theta)
    res = minimize(pr.objective_and_constraints, box, x0, settings, progress=progress)
    baseline = pr.report(pr.baseline_theta, settings.feasibility_tol)
    optimized = pr.report(res.theta, settings.feasibility_tol)
    # Active: the augmented-Lagrangian multiplier of the entry is positive (the constraint pushes back).
    for row, lam in zip(optimized["constraints"], np.asarray(res.multipliers).ravel()):
        row["multiplier"] = float(lam)
        row["active"] = bool(row["satisfied"] and (lam > 1e-8 or row["g"] > -1e-3))
    for row in baseline["constraints"]:
        row["active"] = False
    return OptimizationResult(pr, baseline, optimized, res, seed, n_starts, time.perf_counter() - t0)


def check_gradients(pr: design_mod.Problem, theta=None, rel_step: float = 1e-6) -> list[dict]:
    """Gradients of the objective and of every constraint entry against central finite differences.

    Derivatives are taken in the physical design variables at ``theta`` (default: the baseline), with a
    step ``h_j = rel_step · |θ_j|``. Returns rows ``{function, variable, analytic, fd, rel_error}``.
    """
    theta = jnp.asarray(pr.baseline_theta if theta is None else theta, float)
    fun = jax.jit(lambda t: jnp.concatenate([pr.objective(t)[None], pr.constraints(t)]))
    jac = np.asarray(jax.jit(jax.jacrev(lambda t: jnp.concatenate([pr.objective(t)[None], pr.constraints(t)])))(theta))
    names = ["objective"] + pr.constraint_labels
    rows = []
    for j, v in enumerate(pr.variables):
        h = rel_step * max(abs(float(theta[j])), 1e-12)
        e = jnp.zeros_like(theta).at[j].set(h)
        fd = (np.asarray(fun(theta + e)) - np.asarray(fun(theta - e))) / (2 * h)
        for i, name in enumerate(names):
            a, b = float(jac[i, j]), float(fd[i])
            scale = max(abs(a), abs(b))
            rows.append({"function": name, "variable": v.name, "analytic": a, "fd": b,
                         "rel_error": 0.0 if scale == 0 else abs(a - b) / scale})
    return rows
