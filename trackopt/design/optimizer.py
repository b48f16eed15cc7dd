"""Bound-constrained, inequality-constrained minimisation, many starts at once.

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
  L-BFGS (weak Wolfe line search; the default; its curvature pairs carry over from one outer iteration
  to the next) or optax Adam, then updates λ ← max(0, λ + ρ g)
  and raises ρ where the violation did not fall enough. The returned design is checked against the exact constraints; a start
  that ends infeasible is never reported as the answer.
* **Multi-start**: all starts run in one ``jax.vmap``-ed computation; the best feasible start wins.

The outer loop runs in Python (a handful of iterations), so callers see progress and keep the best
design found so far if interrupted. L-BFGS runs its iterations in Python too, on (starts, variables)
NumPy arrays, around one compiled program that evaluates L and ∇L of every start: compiling that one
evaluation is most of a design run's start-up, and a loop compiled into XLA would hold several copies
of it (the line search's and the iteration's). Each run of the program evaluates the next trial point of
every start still iterating, so a start in a long line search does not hold the others back. Adam's
fixed-length loop is one jitted call. With ``program_cache`` that program is traced once per machine
(the traced-program cache, ``trackopt._compile.cache``).
"""

from __future__ import annotations

import dataclasses
import functools
import threading
import time
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax

from .. import interrupts
from .._compile.flags import once_program_options, program_options
from .._compile.cache import cached_program, program_identity
from .._compile.lock import EXECUTION_LOCK

__all__ = ["Box", "Settings", "Result", "Precompiled", "minimize", "sample_starts"]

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
    max_linesearch_steps: int = 20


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
    program_calls: int  # runs of the compiled batched evaluation (L-BFGS) or outer step (Adam)
    thetas: np.ndarray  # (S, d) every start's end point
    objectives: np.ndarray  # (S,)
    max_violations: np.ndarray  # (S,)
    multipliers: np.ndarray  # (c,) λ of the best start
    history: list[dict]  # one entry per outer iteration: objective, max_violation of the best start
    interrupted: bool = False


def _lhs_draws(seed, n: int, d: int):
    """The random draws of a Latin-hypercube sample: ``n`` permutations of ``range(n)`` (n, d) and uniform
    jitter (n, d), as one program compiled to run once (drawn op by op, the ICE problem's took ~1.6 s of
    compilation per process; as one program ~1.0 s, with LLVM's optimisation off ~0.3 s, the same bits:
    integer operations, a sort and a bit cast)."""
    return _lhs_program()(seed, n, d)


@functools.cache
def _lhs_program():
    def draws(seed, n, d):
        k_perm, k_jit = jax.random.split(jax.random.PRNGKey(seed))
        perms = jax.vmap(lambda k: jax.random.permutation(k, n))(jax.random.split(k_perm, d)).T  # (n, d)
        return perms, jax.random.uniform(k_jit, (n, d))

    return jax.jit(draws, static_argnums=(1, 2), compiler_options=once_program_options())


def sample_starts(box: Box, n: int, seed: int, first=None) -> np.ndarray:
    """``n`` starting points (n, d): ``first`` (clipped into the box) then a seeded Latin-hypercube sample
    of the box in the transformed (log or linear) coordinates. Deterministic for a seed."""
    perms, jitter = _lhs_draws(seed, n, len(box.lo))
    u = (np.asarray(perms) + np.asarray(jitter)) / n
    u = np.clip(u, 1e-6, 1 - 1e-6)
    z = np.log(u) - np.log1p(-u)
    starts = np.array(jax.vmap(box.to_physical)(jnp.asarray(z)))
    if first is not None and n > 0:
        starts[0] = np.clip(np.asarray(first, float), box.lo, box.hi)
    return starts


def _augmented_lagrangian(fg, z, lam, rho):
    """(L(z; λ, ρ), (f, g)): the PHR augmented Lagrangian, with the objective and constraints it came from."""
    f, gi = fg(z)
    shifted = jnp.maximum(0.0, lam + rho * gi)
    return f + jnp.sum(shifted**2 - lam**2) / (2.0 * rho), (f, gi)


def _two_loop(g, S_hist, Y_hist, n_hist, newest):
    """L-BFGS direction −H g for every start (two-loop recursion; histories in ring buffers).

    g (S, d); S_hist, Y_hist (S, m, d); n_hist (S,) pairs stored; newest (S,) slot of the latest pair."""
    S, m, _ = S_hist.shape
    q = g.copy()
    alphas = np.zeros((S, m))
    rows = np.arange(S)
    order = [(newest - i) % m for i in range(m)]  # newest first
    for i, slot in enumerate(order):
        use = n_hist > i
        s_i, y_i = S_hist[rows, slot], Y_hist[rows, slot]
        sy = np.sum(s_i * y_i, axis=1)
        r = np.where(use, 1.0 / np.where(use, sy, 1.0), 0.0)
        alphas[:, i] = r * np.sum(s_i * q, axis=1)
        q -= alphas[:, i, None] * y_i
    s0, y0 = S_hist[rows, newest], Y_hist[rows, newest]
    yy = np.sum(y0 * y0, axis=1)
    gamma = np.where(n_hist > 0, np.sum(s0 * y0, axis=1) / np.where(yy > 0, yy, 1.0), 1.0)
    q *= gamma[:, None]
    for i in reversed(range(m)):
        slot = order[i]
        use = n_hist > i
        s_i, y_i = S_hist[rows, slot], Y_hist[rows, slot]
        sy = np.sum(s_i * y_i, axis=1)
        r = np.where(use, 1.0 / np.where(use, sy, 1.0), 0.0)
        beta = r * np.sum(y_i * q, axis=1)
        q += (alphas[:, i] - beta)[:, None] * s_i
    return -q


def _inner_lbfgs(vg, z0, settings: Settings, memory=None):
    """Minimise L(z) for every start at once: L-BFGS with a weak Wolfe line search.

    ``vg(z)`` evaluates every start together: (L (S,), ∇L (S, d), aux) as NumPy arrays, ``aux`` a tuple of
    (S, ...) arrays that are carried along with the accepted points (the objective and constraints). The loop itself runs
    in Python on (S, d) arrays (a few variables): the compiled program is the one batched evaluation, not
    a loop that holds several copies of it (the optimiser's former in-XLA L-BFGS with a zoom line search
    took ~60 s to compile for the ICE problem). ``memory``: the curvature pairs a previous call returned
    (the start of a warm start), else None. Returns (z, aux at z, inner iterations per start, evaluations,
    memory).

    The starts do not wait for one another: each call of ``vg`` evaluates the next trial point of every
    start still running, whether that start is in the middle of a line search or has just begun an
    iteration. A start's sequence of trial points is the one it would follow alone; only the number of
    calls changes (the most trial points any start needs, not the sum over iterations of the longest
    line search: the ICE problem's 8 starts take 222 calls, 323 in lockstep, with the same 1359 trial
    points and the same optimum bit for bit).
    """
    S, d = z0.shape
    m = settings.memory_size
    z = np.clip(np.asarray(z0, float), -_Z_MAX, _Z_MAX)
    Lz, g, aux = vg(z)
    Lz, g, aux = np.array(Lz, float), np.array(g, float), tuple(np.array(a) for a in aux)  # updated row by row
    evals = S
    if memory is None:
        S_hist, Y_hist = np.zeros((S, m, d)), np.zeros((S, m, d))
        n_hist, newest = np.zeros(S, int), np.full(S, m - 1)
    else:
        S_hist, Y_hist, n_hist, newest = (np.array(x) for x in memory)
    it = np.zeros(S, int)  # completed iterations (an accepted step), per start
    rounds = np.zeros(S, int)  # iterations begun (with or without an accepted step), per start
    active = np.isfinite(Lz) & np.all(np.isfinite(g), axis=1) & (np.linalg.norm(g, axis=1) > settings.gradient_tol)
    active &= settings.inner_iterations > 0
    c1, c2 = 1e-4, 0.9
    # the line search of the iteration each start is in
    direction, slope, alpha = np.zeros((S, d)), np.zeros(S), np.zeros(S)
    lo, hi = np.zeros(S), np.full(S, np.inf)
    armijo_found, steps = np.zeros(S, bool), np.zeros(S, int)
    z_new, L_new, g_new, aux_new = z.copy(), Lz.copy(), g.copy(), tuple(a.copy() for a in aux)

    def begin(rows):
        """Start an iteration for the starts ``rows`` (bool): the L-BFGS direction and the first step."""
        dirs = _two_loop(g, S_hist, Y_hist, n_hist, newest)
        uphill = rows & ~(np.sum(g * dirs, axis=1) < 0)  # not a descent direction (or NaN): steepest descent
        dirs[uphill] = -g[uphill]
        n_hist[uphill] = 0
        direction[rows] = dirs[rows]
        slope[rows] = np.sum(g[rows] * direction[rows], axis=1)
        gnorm = np.linalg.norm(g[rows], axis=1)
        alpha[rows] = np.where(n_hist[rows] > 0, 1.0, np.minimum(1.0, 1.0 / np.maximum(gnorm, 1e-300)))
        lo[rows], hi[rows] = 0.0, np.inf
        armijo_found[rows], steps[rows] = False, 0
        z_new[rows], L_new[rows], g_new[rows] = z[rows], Lz[rows], g[rows]
        for a_new, a in zip(aux_new, aux):
            a_new[rows] = a[rows]

    begin(active)
    pending = active.copy()  # the starts with a trial point to evaluate
    while pending.any():
        interrupts.check()
        trial = np.where(pending[:, None], np.clip(z + alpha[:, None] * direction, -_Z_MAX, _Z_MAX), z)
        Lt, gt, aux_t = vg(trial)
        evals += int(pending.sum())
        steps += pending
        # Weak Wolfe line search by bracketing (Lewis and Overton, Math. Program. 141, 2013): sound for
        # the kinks a design objective has (a max over load cases), and it keeps sᵀy > 0 for the update.
        finite = np.isfinite(Lt) & np.all(np.isfinite(gt), axis=1)
        armijo = pending & finite & (Lt <= Lz + c1 * alpha * slope)
        curvature = np.sum(gt * direction, axis=1) >= c2 * slope
        # remember the latest point with sufficient decrease: the fallback if the bracket runs out
        z_new[armijo], L_new[armijo], g_new[armijo] = trial[armijo], Lt[armijo], gt[armijo]
        for a_new, a_t in zip(aux_new, aux_t):
            a_new[armijo] = a_t[armijo]
        armijo_found |= armijo
        searching = pending & ~(armijo & curvature)
        hi = np.where(searching & ~armijo, alpha, hi)
        lo = np.where(searching & armijo, alpha, lo)
        alpha = np.where(searching, np.where(np.isfinite(hi), 0.5 * (lo + hi), 2.0 * lo), alpha)
        # a decrease the step could bring is below the rounding of L: no point in bisecting further
        searching &= ~(~armijo_found & (alpha * np.abs(slope) < 1e-13 * (1.0 + np.abs(Lz))))
        out_of_steps = searching & (steps >= settings.max_linesearch_steps)
        ended = pending & ~(searching & ~out_of_steps)
        pending &= ~ended
        if not ended.any():
            continue
        # The iterations that ended: out of steps, take the last sufficient-decrease point if there is one.
        # No acceptable step: along an L-BFGS direction, forget the curvature pairs and try steepest
        # descent next; along steepest descent, this start is done (a kink or the limit of precision).
        failed = out_of_steps & ~armijo_found
        stuck = failed & (n_hist == 0)
        n_hist[failed] = 0
        step, dg = z_new - z, g_new - g
        sy = np.sum(step * dg, axis=1)
        keep = ended & ~failed & (sy > 1e-12 * np.linalg.norm(step, axis=1) * np.linalg.norm(dg, axis=1))
        newest = np.where(keep, (newest + 1) % m, newest)
        rows = np.flatnonzero(keep)
        S_hist[rows, newest[rows]] = step[rows]
        Y_hist[rows, newest[rows]] = dg[rows]
        n_hist = np.where(keep, np.minimum(n_hist + 1, m), n_hist)
        df = Lz - L_new
        it += ended & ~failed
        rounds += ended
        z[ended], Lz[ended], g[ended] = z_new[ended], L_new[ended], g_new[ended]
        for a, a_new in zip(aux, aux_new):
            a[ended] = a_new[ended]
        # Stop on a small gradient or when an iteration no longer lowers L (relative 'ftol', as L-BFGS-B
        # does): a variable pressed against its bound has a vanishing logit gradient.
        small_step = (it > 5) & ~failed & (df <= settings.ftol * (1.0 + np.abs(Lz)))
        active &= ~(ended & (stuck | ~(np.linalg.norm(g, axis=1) > settings.gradient_tol) | small_step
                             | (rounds >= settings.inner_iterations)))
        again = ended & active
        begin(again)
        pending |= again
    return z, aux, it, evals, (S_hist, Y_hist, n_hist, newest)


def _inner_adam(L, z0, settings: Settings):
    opt = optax.adam(settings.learning_rate)
    grad = jax.grad(L)

    def body(_, carry):
        z, state = carry
        updates, state = opt.update(grad(z), state, z)
        return optax.apply_updates(z, updates), state

    z, _ = jax.lax.fori_loop(0, settings.inner_iterations, body, (z0, opt.init(z0)))
    return z, jnp.asarray(settings.inner_iterations), jnp.asarray(settings.inner_iterations)


def _evaluation(fun, box: Box, starts, settings: Settings, program_cache: bool, identity):
    """What :func:`minimize` runs: (fg, z, n_con, program), ``fg(z)`` = (f, g) at the unconstrained z, ``z``
    the starts' (S, d), ``program`` L-BFGS's batched value and gradient (None for Adam), not yet compiled."""
    def fg(z):
        f, g = fun(box.to_physical(z))
        return f, jnp.atleast_1d(g)

    z = jnp.asarray(np.stack([box.to_unconstrained(s) for s in np.asarray(starts, float)]))
    named = program_identity(identity[0], "box", box) if program_cache and identity is not None else None
    if named is not None:  # named by the caller: fun is not traced when its program is kept
        forward, n_con = named, int(identity[1])
    else:
        forward = jax.make_jaxpr(fg)(z[0])  # traced once: the constraint count, and the program's identity
        n_con = forward.out_avals[1].shape[0]
    if settings.method != "lbfgs":
        return fg, z, n_con, None
    # One compiled program: L, ∇L, f and g of every start, with (λ, ρ) as arguments, so that every outer
    # iteration reuses it.
    evaluation = jax.vmap(jax.value_and_grad(functools.partial(_augmented_lagrangian, fg), has_aux=True))
    options = program_options()
    args = (z, jnp.zeros((z.shape[0], n_con)), jnp.full((z.shape[0],), settings.rho_initial))
    program = (cached_program(evaluation, args, forward, compiler_options=options) if program_cache
               else jax.jit(evaluation, compiler_options=options))
    return fg, z, n_con, program


class Precompiled:
    """:func:`minimize`'s batched value and gradient for these arguments (the same as minimize's), traced and
    lowered when this is made and compiled by XLA in a background thread, which leaves the caller's thread
    free (XLA's compilation releases the GIL): pass it to ``minimize(..., precompiled=...)``, which waits
    for it at its first evaluation. Nothing is compiled ahead for Adam."""

    def __init__(self, fun: Callable, box: Box, starts: np.ndarray, settings: Settings = Settings(),
                 program_cache: bool = False, identity: tuple[str, int] | None = None):
        if settings.method not in ("lbfgs", "adam"):
            raise ValueError(f"method must be 'lbfgs' or 'adam', got {settings.method!r}")
        self.built = _evaluation(fun, box, starts, settings, program_cache, identity)
        self._compiled = self._error = self._thread = None
        _, z, n_con, program = self.built
        if program is not None:
            # the arguments' shapes and types as minimize passes them (NumPy float64 arrays)
            n = z.shape[0]
            self._lowered = program.lower(np.asarray(z), np.zeros((n, n_con)), np.zeros(n))
            self._thread = threading.Thread(target=self._compile, name="trackopt-compile", daemon=True)
            self._thread.start()

    def _compile(self) -> None:
        try:
            self._compiled = self._lowered.compile()
        except BaseException as exc:  # noqa: BLE001 (raised again in the caller's thread, by result())
            self._error = exc

    def result(self):
        """The compiled program (waits for the compilation; raises its error)."""
        if self._thread is None:
            return None
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._compiled


def minimize(
    fun: Callable,
    box: Box,
    starts: np.ndarray,
    settings: Settings = Settings(),
    progress: Callable[[dict], None] | None = None,
    program_cache: bool = False,
    identity: tuple[str, int] | None = None,
    precompiled: Precompiled | None = None,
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
        Called after each outer iteration with a dict (``outer``, ``elapsed_s``, ``objective``,
        ``max_violation``, ``feasible_starts``, ``inner_iterations``) for the best start so far.
    program_cache : bool
        Keep L-BFGS's compiled evaluation for later processes (the traced-program cache, ``trackopt._compile.cache``, when the
        persistent compilation cache is on), keyed by the jaxpr of ``fun``: only for a ``fun`` whose custom
        derivative rules are all trackopt's or JAX's, as the design problems' are.
    identity : (str, int), optional
        With ``program_cache``: a string that determines ``fun`` (given the trackopt sources; e.g.
        :attr:`~trackopt.design.Problem.program_identity`) and the number of constraints it returns. The
        program is then keyed by it and the box instead of by the jaxpr, so that a later process does not
        trace ``fun`` at all.
    precompiled : Precompiled, optional
        The program made (and being compiled) ahead of the call, from the same ``fun``, ``box``, ``starts``,
        ``settings``, ``program_cache`` and ``identity``.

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
    t_start = time.perf_counter()
    if settings.method not in ("lbfgs", "adam"):
        raise ValueError(f"method must be 'lbfgs' or 'adam', got {settings.method!r}")
    fg, z, n_con, value_and_grad = (_evaluation(fun, box, starts, settings, program_cache, identity)
                                    if precompiled is None else precompiled.built)
    n_starts = z.shape[0]
    lam = jnp.zeros((n_starts, n_con))
    rho = jnp.full((n_starts,), settings.rho_initial)
    calls = [0]  # runs of the compiled program: the batched evaluation (L-BFGS) or the outer step (Adam)
    if settings.method == "lbfgs":
        # L-BFGS's curvature pairs carry over from one outer iteration to the next: the augmented
        # Lagrangian changes with (λ, ρ) only in its constraint terms, so the first step of the next inner
        # solve is a quasi-Newton step rather than a short steepest-descent one (ICE: 1547 -> 1346
        # evaluations, same optimum and active set)
        memory = [None]
        compiled = []

        def step(z, lam, rho):
            lam_np, rho_np = np.asarray(lam), np.asarray(rho)

            def vg(zz):
                calls[0] += 1
                args = (jnp.asarray(zz), lam_np, rho_np)
                if not compiled:  # compiled outside the lock: a report thread's programs may run meanwhile
                    compiled.append(precompiled.result() if precompiled is not None
                                    else value_and_grad.lower(*args).compile())
                with EXECUTION_LOCK:  # run alone (see EXECUTION_LOCK)
                    (value, (f, gi)), grad = compiled[0](*args)
                    return np.asarray(value), np.asarray(grad), (np.asarray(f), np.asarray(gi))

            # f and g at the end point come with its evaluation: no extra one
            z, (fz, gi), it, evals, memory[0] = _inner_lbfgs(vg, np.asarray(z), settings, memory[0])
            fz, gi = jnp.asarray(fz), jnp.asarray(gi)
            return (jnp.asarray(z), jnp.maximum(0.0, lam + rho[:, None] * gi), fz, gi, jnp.asarray(it),
                    jnp.asarray(evals))
    else:
        def outer_step(z, lam, rho):
            z, it, evals = _inner_adam(lambda zz: _augmented_lagrangian(fg, zz, lam, rho)[0], z, settings)
            fz, gi = fg(z)
            return z, jnp.maximum(0.0, lam + rho * gi), fz, gi, it, evals

        jitted_step = jax.jit(jax.vmap(outer_step), compiler_options=program_options())

        def step(z, lam, rho):
            calls[0] += 1
            with EXECUTION_LOCK:
                return jax.block_until_ready(jitted_step(z, lam, rho))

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
            # The iteration's bookkeeping is one step for an interrupt: it lands before or after it, so a
            # design is never recorded without its iterations, evaluations and history entry.
            with interrupts.deferred():
                violation = jnp.max(jnp.maximum(gz, 0.0), axis=1) if n_con else jnp.zeros(n_starts)
                done = (np.asarray(z_new), np.asarray(fz), np.asarray(violation), np.asarray(lam_new), np.asarray(it),
                        np.asarray(gz).reshape(n_starts, n_con))
                z, lam, last = z_new, lam_new, done
                interrupts.note_result()  # a design exists: an interrupt from here on saves it
                # Raise ρ where the violation did not at least quarter (standard AL safeguard).
                rho = jnp.where(violation > 0.25 * prev_violation, jnp.minimum(rho * settings.rho_growth,
                                                                              settings.rho_max), rho)
                prev_violation = violation
                total_it += last[4]
                total_evals += int(np.sum(np.asarray(evals)))
                best = _pick(last[1], last[2], settings.feasibility_tol)
                entry = {
                    "outer": k + 1,
                    "elapsed_s": time.perf_counter() - t_start,  # since minimize began (the first includes compiling)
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
        program_calls=int(calls[0]),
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
