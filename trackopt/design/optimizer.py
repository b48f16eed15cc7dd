"""Bound-constrained, inequality-constrained minimisation with optax, many starts at once.

The problem is

    minimise f(θ)  subject to  g_i(θ) <= 0,  lo <= θ <= hi,

with f and g pure JAX functions of a vector θ (physical units), given together by one function. This module knows nothing about
vehicles: :mod:`trackopt.design` builds f and g from a config.

Method
------
* **Bounds** by reparametrisation: θ = lo·(hi/lo)^σ(z) (log scale, for positive bounds spanning
  decades: stiffnesses, dampers) or θ = lo + (hi − lo)·σ(z) (linear), σ the logistic function, so every
  unconstrained z maps inside the box.
* **Constraints** by an augmented Lagrangian (Powell–Hestenes–Rockafellar for inequalities):
  L(z; λ, ρ) = f + (1/2ρ) Σ [max(0, λ_i + ρ g_i)² − λ_i²]; each outer iteration minimises L over z with
  optax L-BFGS (zoom line search) or Adam, then updates λ ← max(0, λ + ρ g) and raises ρ where the
  violation did not fall enough. The returned design is checked against the exact constraints; a start
  that ends infeasible is never reported as the answer.
* **Multi-start**: all starts run in one ``jax.vmap``-ed computation; the best feasible start wins.

The outer loop runs in Python (a handful of iterations), so callers see progress and keep the best
design found so far if interrupted; each outer iteration is one jitted call over all starts.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax
import optax.tree_utils as otu

from .. import interrupts

__all__ = ["Box", "Settings", "Result", "minimize", "sample_starts"]

# Logits are kept in [-Z_MAX, Z_MAX]: sigmoid(±18) lies within 1.5e-8 of the bounds, and the gradient
# there is still representable, so a variable can come back from its bound.
_Z_MAX = 18.0


@dataclasses.dataclass(frozen=True)
class Box:
    """Bounds ``lo <= θ <= hi`` (arrays of shape (d,)) and which variables use a log scale."""

    lo: np.ndarray
    hi: np.ndarray
    log: np.ndarray

    def to_physical(self, z):
        """θ(z), inside the box for every real z."""
        s = jax.nn.sigmoid(z)
        lo, hi = jnp.asarray(self.lo), jnp.asarray(self.hi)
        safe_lo = jnp.where(self.log, lo, 1.0)
        safe_hi = jnp.where(self.log, hi, 1.0)
        log_theta = jnp.log(safe_lo) + s * (jnp.log(safe_hi) - jnp.log(safe_lo))
        return jnp.where(self.log, jnp.exp(log_theta), lo + s * (hi - lo))

    def to_unconstrained(self, theta):
        """z(θ) for θ strictly inside the box (clipped 1e-9 of the range away from the edges)."""
        theta = np.asarray(theta, float)
        lo, hi = self.lo, self.hi
        with np.errstate(divide="ignore", invalid="ignore"):
            s_log = (np.log(theta) - np.log(lo)) / (np.log(hi) - np.log(lo))
            s_lin = (theta - lo) / (hi - lo)
        s = np.clip(np.where(self.log, s_log, s_lin), 1e-9, 1 - 1e-9)
        return np.log(s) - np.log1p(-s)


@dataclasses.dataclass(frozen=True)
class Settings:
    """Optimiser settings (defaults suit problems of a few to a few tens of variables)."""

    method: str = "lbfgs"  # "lbfgs" or "adam"
    outer_iterations: int = 12
    inner_iterations: int = 150
    learning_rate: float = 0.05  # Adam only
    rho_initial: float = 10.0
    rho_growth: float = 4.0
    rho_max: float = 1e6
    gradient_tol: float = 1e-9
    ftol: float = 1e-11
    feasibility_tol: float = 1e-6
    memory_size: int = 10


@dataclasses.dataclass
class Result:
    """Outcome of :func:`minimize` (NumPy arrays; ``S`` starts, ``d`` variables, ``c`` constraints)."""

    theta: np.ndarray  # (d,) the best feasible design (or least infeasible when none is feasible)
    objective: float
    constraints: np.ndarray  # (c,) g at theta, exact
    feasible: bool
    converged: bool
    best_start: int
    iterations: int  # inner iterations summed over the outer loop, for the best start
    evaluations: int  # objective+gradient evaluations, all starts together
    thetas: np.ndarray  # (S, d) every start's end point
    objectives: np.ndarray  # (S,)
    max_violations: np.ndarray  # (S,)
    multipliers: np.ndarray  # (c,) λ of the best start
    history: list[dict]  # one entry per outer iteration: objective, max_violation of the best start
    interrupted: bool = False


def sample_starts(box: Box, n: int, seed: int, first=None) -> np.ndarray:
    """``n`` starting points (n, d): ``first`` (clipped into the box) then a seeded Latin-hypercube sample
    of the box in the transformed (log or linear) coordinates. Deterministic for a seed."""
    d = len(box.lo)
    k_perm, k_jit = jax.random.split(jax.random.PRNGKey(seed))
    perms = jax.vmap(lambda k: jax.random.permutation(k, n))(jax.random.split(k_perm, d)).T  # (n, d)
    u = (np.asarray(perms) + np.asarray(jax.random.uniform(k_jit, (n, d)))) / n
    u = np.clip(u, 1e-6, 1 - 1e-6)
    z = np.log(u) - np.log1p(-u)
    starts = np.array(jax.vmap(box.to_physical)(jnp.asarray(z)))
    if first is not None and n > 0:
        starts[0] = np.clip(np.asarray(first, float), box.lo, box.hi)
    return starts


def _augmented_lagrangian(fg, lam, rho):
    def L(z):
        f, gi = fg(z)
        shifted = jnp.maximum(0.0, lam + rho * gi)
        return f + jnp.sum(shifted**2 - lam**2) / (2.0 * rho)

    return L


def _inner_lbfgs(L, z0, settings: Settings):
    linesearch = optax.scale_by_zoom_linesearch(max_linesearch_steps=20, initial_guess_strategy="one")
    opt = optax.lbfgs(memory_size=settings.memory_size, linesearch=linesearch)
    value_and_grad = optax.value_and_grad_from_state(L)

    def cond(carry):
        _, _, it, gnorm, _, df, f = carry
        # Stop on a small gradient or when an iteration no longer lowers L (relative 'ftol', as
        # L-BFGS-B does): a variable pressed against its bound has a vanishing logit gradient.
        small_step = (it > 5) & (df <= settings.ftol * (1.0 + jnp.abs(f)))
        return (it < settings.inner_iterations) & (gnorm > settings.gradient_tol) & ~small_step

    def body(carry):
        z, state, it, _, evals, _, f_prev = carry
        value, grad = value_and_grad(z, state=state)
        updates, state = opt.update(grad, state, z, value=value, grad=grad, value_fn=L)
        z = jnp.clip(optax.apply_updates(z, updates), -_Z_MAX, _Z_MAX)
        ls_evals = otu.tree_get(state, "num_linesearch_steps", 1)
        return z, state, it + 1, otu.tree_norm(grad), evals + 1 + ls_evals, f_prev - value, value

    init = (z0, opt.init(z0), jnp.asarray(0), jnp.asarray(jnp.inf), jnp.asarray(0), jnp.asarray(jnp.inf),
            jnp.asarray(jnp.inf))
    z, _, it, gnorm, evals, _, _ = jax.lax.while_loop(cond, body, init)
    return z, it, evals


def _inner_adam(L, z0, settings: Settings):
    opt = optax.adam(settings.learning_rate)
    grad = jax.grad(L)

    def body(_, carry):
        z, state = carry
        updates, state = opt.update(grad(z), state, z)
        return optax.apply_updates(z, updates), state

    z, _ = jax.lax.fori_loop(0, settings.inner_iterations, body, (z0, opt.init(z0)))
    return z, jnp.asarray(settings.inner_iterations), jnp.asarray(settings.inner_iterations)


def minimize(
    fun: Callable,
    box: Box,
    starts: np.ndarray,
    settings: Settings = Settings(),
    progress: Callable[[dict], None] | None = None,
) -> Result:
    """Minimise ``f(θ)`` subject to ``g(θ) <= 0`` inside ``box``, from every start at once.

    Parameters
    ----------
    fun : θ (d,) -> (f scalar, g (c,))
        Pure JAX function giving the objective and the constraints together (so shared work, such as a
        frequency response both need, is done once). Scale f and g to O(1), e.g. f by its baseline
        value and g relative to its limits; ``c`` may be 0.
    box : Box
        Bounds and scales.
    starts : (S, d) array
        Starting designs (physical units), run together under ``jax.vmap``.
    settings : Settings
    progress : callable, optional
        Called after each outer iteration with a dict (``outer``, ``objective``, ``max_violation``,
        ``feasible_starts``, ``inner_iterations``) for the best start so far.

    Returns
    -------
    Result
        On KeyboardInterrupt (or an interrupt swallowed earlier, see :mod:`trackopt.interrupts`) after at
        least one outer iteration: the best design of the last completed one, with ``interrupted=True``.
        Before the first outer iteration completes the KeyboardInterrupt propagates: the random starts
        are not a result.

    Examples
    --------
    >>> import numpy as np, jax.numpy as jnp
    >>> box = Box(np.array([0.1]), np.array([10.0]), np.array([True]))
    >>> fun = lambda t: ((t[0] - 2.0) ** 2, jnp.array([t[0] - 1.5]))
    >>> r = minimize(fun, box, np.array([[5.0]]))
    >>> round(float(r.theta[0]), 6), r.feasible
    (1.5, True)
    """
    if settings.method not in ("lbfgs", "adam"):
        raise ValueError(f"method must be 'lbfgs' or 'adam', got {settings.method!r}")
    def fg(z):
        f, g = fun(box.to_physical(z))
        return f, jnp.atleast_1d(g)

    inner = _inner_lbfgs if settings.method == "lbfgs" else _inner_adam

    def outer_step(z, lam, rho):
        z, it, evals = inner(_augmented_lagrangian(fg, lam, rho), z, settings)
        fz, gi = fg(z)
        return z, jnp.maximum(0.0, lam + rho * gi), fz, gi, it, evals

    step = jax.jit(jax.vmap(outer_step))

    z = jnp.asarray(np.stack([box.to_unconstrained(s) for s in np.asarray(starts, float)]))
    n_starts = z.shape[0]
    n_con = jax.eval_shape(fg, z[0])[1].shape[0]  # from shapes alone: no compilation
    lam = jnp.zeros((n_starts, n_con))
    rho = jnp.full((n_starts,), settings.rho_initial)
    prev_violation = jnp.full((n_starts,), jnp.inf)
    total_it = np.zeros(n_starts, int)
    total_evals = 0
    history: list[dict] = []
    interrupted = False
    last = None
    try:
        for k in range(settings.outer_iterations):
            interrupts.check()  # an interrupt Python swallowed during compilation ends the run here
            # Block until the step is done before any state changes: an interrupt while it runs leaves
            # (z, λ, ρ) and the history at the last completed outer iteration.
            z_new, lam_new, fz, gz, it, evals = jax.block_until_ready(
                step(z, lam, jnp.broadcast_to(rho, (n_starts,))))
            violation = jnp.max(jnp.maximum(gz, 0.0), axis=1) if n_con else jnp.zeros(n_starts)
            done = (np.asarray(z_new), np.asarray(fz), np.asarray(violation), np.asarray(lam_new), np.asarray(it),
                    np.asarray(gz).reshape(n_starts, n_con))
            z, lam, last = z_new, lam_new, done
            # Raise ρ where the violation did not at least quarter (standard AL safeguard).
            rho = jnp.where(violation > 0.25 * prev_violation, jnp.minimum(rho * settings.rho_growth,
                                                                          settings.rho_max), rho)
            prev_violation = violation
            total_it += last[4]
            total_evals += int(np.sum(np.asarray(evals)))
            best = _pick(last[1], last[2], settings.feasibility_tol)
            entry = {
                "outer": k + 1,
                "objective": float(last[1][best]),
                "max_violation": float(last[2][best]),
                "feasible_starts": int(np.sum(last[2] <= settings.feasibility_tol)),
                "inner_iterations": int(last[4][best]),
            }
            history.append(entry)
            if progress is not None:
                progress(entry)
            f_best = entry["objective"]
            stalled = (
                len(history) >= 2
                and entry["max_violation"] <= settings.feasibility_tol
                and history[-2]["max_violation"] <= settings.feasibility_tol
                and abs(f_best - history[-2]["objective"]) <= 1e-9 * (1.0 + abs(f_best))
            )
            if stalled:
                break
    except KeyboardInterrupt:
        interrupted = True
    interrupted = interrupted or interrupts.requested()
    if last is None:
        # No outer iteration finished: there is no optimised design to report, only the random starts.
        raise KeyboardInterrupt

    zs, fz, viol, lams, _, gs = last
    thetas = np.asarray(jax.vmap(box.to_physical)(jnp.asarray(zs)))
    best = _pick(fz, viol, settings.feasibility_tol)
    f_best, g_best = float(fz[best]), gs[best]
    feasible = bool(viol[best] <= settings.feasibility_tol)
    # Converged: feasible, and the last outer iteration changed the objective by < 1e-9 relative.
    converged = bool(
        feasible
        and not interrupted
        and len(history) >= 2
        and history[-2]["max_violation"] <= settings.feasibility_tol
        and abs(history[-1]["objective"] - history[-2]["objective"]) <= 1e-9 * (1.0 + abs(history[-1]["objective"]))
    )
    return Result(
        theta=thetas[best],
        objective=float(f_best),
        constraints=g_best,
        feasible=feasible,
        converged=converged,
        best_start=int(best),
        iterations=int(total_it[best]),
        evaluations=int(total_evals),
        thetas=thetas,
        objectives=fz,
        max_violations=viol,
        multipliers=lams[best],
        history=history,
        interrupted=interrupted,
    )


def _pick(objectives, violations, tol) -> int:
    """Best feasible start; when none is feasible, the least infeasible."""
    objectives = np.where(np.isfinite(objectives), objectives, np.inf)
    feasible = violations <= tol
    if feasible.any():
        return int(np.argmin(np.where(feasible, objectives, np.inf)))
    return int(np.argmin(np.where(np.isfinite(violations), violations, np.inf)))
