"""Run a config's design problem: :func:`optimize` (the starts, the optimiser, the reports of the baseline
and the optimum) and the memory estimate that refuses a run before it starts (:func:`check_memory`).

``python -m trackopt.optimize`` is a thin shell over these.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Callable

import numpy as np

from .. import interrupts
from ..errors import ConfigError
from ..limits import memory_limit
from ..model import Model
from .optimizer import Box, Precompiled, Settings, minimize, sample_starts
from .problem import Problem, problem as build_problem
from .report import PreparedReport
from .result import OptimizationResult

__all__ = ["optimize", "settings_of", "check_memory"]


def settings_of(driver) -> Settings:
    """The optimiser :class:`~trackopt.design.optimizer.Settings` of a ``design.optimizer`` DriverSpec."""
    return Settings(method=driver.method, outer_iterations=driver.outer_iterations,
                    inner_iterations=driver.inner_iterations, learning_rate=driver.learning_rate)


def optimize(model: Model, *, seed: int | None = None, starts: int | None = None,
             progress: Callable[[dict], None] | None = None, problem: Problem | None = None,
             settings: Settings | None = None) -> OptimizationResult:
    """Run the design problem of ``model`` (its ``design:`` section) from many starts at once.

    Once the baseline is checked, a background thread computes the baseline's half of the report (its
    report, trade-off rows and figure curves; :class:`PreparedReport`), joined before this returns, while
    the optimiser's program is traced and then compiled in another
    (:class:`~trackopt.design.optimizer.Precompiled`).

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
    pr = build_problem(model) if problem is None else problem
    seed = pr.seed if seed is None else int(seed)
    n_starts = pr.starts if starts is None else int(starts)
    settings = settings_of(pr.driver) if settings is None else settings
    box = Box(*pr.bounds)
    x0 = sample_starts(box, n_starts, seed, first=pr.start_theta)
    prepared = PreparedReport(pr, settings.feasibility_tol)
    pr.baseline_terms  # noqa: B018  (the objective's normalisation: computed here, before the thread reads pr)
    pr.check_baseline()
    # The report thread compiles its first programs while this one traces the optimiser's program, which
    # is then compiled in a background thread (XLA's compilation releases the GIL).
    prepared.start()
    try:
        precompiled = Precompiled(pr.objective_and_constraints, box, x0, settings, program_cache=True,
                                  identity=pr.program_identity)
        res = minimize(pr.objective_and_constraints, box, x0, settings, progress=progress, program_cache=True,
                       identity=pr.program_identity, precompiled=precompiled)
    except BaseException:
        prepared.cancel()
        # also on an interrupt or an error no report thread outlives the call (an optimiser's compilation in
        # progress finishes on its own: it holds nothing); not deferred: before a design exists the CLI's
        # watchdog may end the process while the thread finishes its compilation
        prepared.join()
        raise
    # The optimum exists: what follows (the report thread, the reports) is not interrupted; an interrupt
    # now marks the result interrupted, and the caller saves it.
    with interrupts.deferred(raise_pending=False):
        prepared.join()
        baseline = prepared.report or pr.report(pr.baseline_theta, settings.feasibility_tol)
        optimized = pr.report(res.theta, settings.feasibility_tol)
    if interrupts.requested() and not res.interrupted:
        res = dataclasses.replace(res, interrupted=True, converged=False)
    # Active: the augmented-Lagrangian multiplier of the entry is positive (the constraint pushes back).
    multipliers = np.asarray(res.multipliers).ravel()
    for row in optimized["constraints"]:
        lam = multipliers[row["index"]]
        row["multiplier"] = float(lam)
        row["active"] = bool(row["satisfied"] and (lam > 1e-8 or row["g"] > -1e-3))
    for row in baseline["constraints"]:
        row["active"] = False
    return OptimizationResult(pr, baseline, optimized, res, seed, n_starts, time.perf_counter() - t0, prepared)


def check_memory(pr, n_starts: int, limit=None, option: str = "design.optimizer.starts") -> int:
    """A conservative estimate (bytes) of one value-and-gradient evaluation of every start, refused with a
    one-line ConfigError naming ``option`` when it exceeds what one run may use (``limit``: bytes, default
    :func:`trackopt.limits.memory_limit`, half the physical memory).

    Per start and load case: the dynamic stiffness and its input columns, ``n² + n·m`` complex (16-byte)
    numbers, at every frequency point (:attr:`Problem.frequency_points`), held for the value, its tangent
    and the reverse pass (× 3, × 2 for a solution beside its matrix), as the study limits count a chunk."""
    model = pr.model
    n = max(part.model.n_dof for part in pr.parts)
    need = int(n_starts) * sum(part.n_cases * 3 * 2 * 16 * part.frequency_points
                               * (part.model.n_dof ** 2 + part.model.n_dof * max(len(part.model.network.inputs), 1))
                               for part in pr.parts)
    cases = sum(part.n_cases for part in pr.parts)
    if limit is None:
        limit, words = memory_limit()
    else:
        words = f"the {limit / 1e9:.1f} GB given"
    if need > limit:
        over = f"{cases} load case(s)" + (f" of {len(pr.parts)} variants" if pr.variants else "")
        exc = ConfigError(option, f"{n_starts} starts of this {n}-DOF model over {over} and "
                          f"{pr.frequency_points} frequency points need about {need / 1e9:.1f} GB, more than "
                          f"{words}: use fewer starts (--starts) or fewer design.frequencies points")
        raise exc.with_source(model.source) if model.source and option.startswith("design") else exc
    return need
