"""Linear solves of dynamic stiffness ``Z(ω) = K − ω²M + iωC`` over a frequency axis.

* :func:`solve` — a hand-unrolled, vectorised LU with partial pivoting (each matrix entry an array over
  frequency, which XLA fuses into one loop), with the derivative rule ``dX = Z⁻¹ (dF − dZ X)``
  reusing the factors.
* :func:`sparse_plan` / :func:`sparse_solve` — Gaussian elimination over the structurally non-zero
  entries of a network's matrices, in a greedy minimum-degree order, without pivoting; differentiated
  as a ``lax.custom_linear_solve`` that reuses the factors (written so that XLA does not duplicate the
  elimination into every fusion that reads it: :func:`_sparse_factor_divided`).
* :class:`DensePlan` / :func:`dense_solve_rows` — LAPACK's pivoted LU (``getrf``/``getrs``, one call over
  the frequency axis) for a network's FRF, for programs compiled to run once: the sparse elimination
  compiles in time that grows with its fill-in (the 20-DOF ICE's report programs 5–20 s), a LAPACK call in
  constant time (the ICE's response summary on 4000 frequencies: lowered and compiled in ~1.6 s instead of
  ~4 s with :func:`solve`'s unrolled LU, and run in 60 instead of 165 ms), and for one design it runs in
  milliseconds.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["solve", "SparsePlan", "sparse_plan", "sparse_solve", "sparse_solve_rows", "DensePlan", "dense_solve_rows",
           "dense_solves", "dense_active", "traced_dense",
           "contract", "dynamic_stiffness_nnw", "input_matrix_nmw"]


def _abs1(z):
    """|Re z| + |Im z| (LAPACK's pivot measure for complex matrices; no square root)."""
    return jnp.abs(z.real) + jnp.abs(z.imag)


def _lu_factor(Z):
    """LU with partial pivoting of ``Z`` (n, n, nw), one array operation per elimination step.

    Returns a list of (one_hot_pivot (s, nw) or None, 1/pivot (nw,), multipliers (s−1, nw),
    U row (s−1, nw)) per step, s = n − k the size of the trailing block.
    """
    n = Z.shape[0]
    A = Z
    factors = []
    for k in range(n):
        size = n - k
        one_hot = None
        if size > 1:
            p = jnp.argmax(_abs1(A[:, 0]), axis=0)
            one_hot = jnp.arange(size)[:, None] == p[None]
            row_p = jnp.take_along_axis(A, p[None, None, :], axis=0)[0]
            A = jnp.where(one_hot[:, None], A[0][None], A).at[0].set(row_p)
        inv = 1.0 / A[0, 0]
        mult = A[1:, 0] * inv
        u = A[0, 1:]
        factors.append((one_hot, inv, mult, u))
        A = A[1:, 1:] - mult[:, None] * u[None]
    return factors


def _lu_solve(factors, b):
    """Solve with :func:`_lu_factor`'s factors; ``b`` (n, nw, r) → x (n, nw, r)."""
    ys = []
    for one_hot, inv, mult, u in factors:
        if one_hot is not None:
            sel = one_hot[:, :, None]
            row_p = jnp.sum(jnp.where(sel, b, 0), axis=0)
            b = jnp.where(sel, b[0][None], b).at[0].set(row_p)
        ys.append(b[0])
        b = b[1:] - mult[:, :, None] * b[0][None]
    x = None
    for (one_hot, inv, mult, u), y in zip(reversed(factors), reversed(ys)):
        if x is not None:
            y = y - jnp.sum(u[:, :, None] * x, axis=0)
        xk = (y * inv[:, None])[None]
        x = xk if x is None else jnp.concatenate([xk, x], axis=0)
    return x


def _dense_jvp(Z, dZ, F, dF):
    """(X, dX) for X = Z⁻¹ F, dX = Z⁻¹ (dF − dZ X), reusing one pivoted LU (:func:`_lu_factor`).

    Layout (n, n, nw) for Z, dZ and (n, nw, r) for F, dF, X. The derivative rule of the matrix-level
    :func:`solve` (receptance, base response). Model FRFs differentiate :func:`sparse_solve` with its own
    sparse factors instead (an elimination that is never differentiated itself: differentiating through
    it made reverse-mode programs compile for minutes). Not a LAPACK call: batched LAPACK calls inside the
    optimiser's vmapped loops hang jaxlib 0.10 (see :mod:`trackopt._xla`)."""
    factors = _lu_factor(Z)
    X = _lu_solve(factors, F)
    dX = _lu_solve(factors, dF - jnp.einsum("ijw,jwr->iwr", dZ, X))
    return _batch_first(X), _batch_first(dX)


def _batch_first(x):
    """``x`` unchanged, with its vmap batch dimension (if any) moved to the front.

    A custom_jvp function under ``vmap`` inside ``jit`` and then differentiated (grad of a vmapped jitted
    FRF) must return its primal output with the same batch layout from its function and from its rule,
    or jax 0.10 mis-tracks it (a broadcast_in_dim shape error). Both end here, so both put it first (the
    batching rule of reshape does)."""
    return x.reshape(-1).reshape(x.shape)


@jax.custom_jvp
def solve(Z, F):
    """X = Z⁻¹ F per frequency. Z: (n, n, nw) complex; F: (n, nw, r) complex; X: (n, nw, r).

    Evaluated by the hand-unrolled LU (fast for many small systems, e.g. 10⁴ designs × 512 frequencies);
    differentiated through the same LU, reusing its factors (:func:`_dense_jvp`), with ``dX = Z⁻¹ (dF − dZ X)``."""
    return _batch_first(_lu_solve(_lu_factor(Z), F))


@solve.defjvp
def _solve_jvp(primals, tangents):
    Z, F = primals
    dZ, dF = tangents
    return _dense_jvp(Z + 0j, dZ + 0j, jnp.asarray(F) + 0j, dF + 0j)


@dataclasses.dataclass(frozen=True)
class SparsePlan:
    """Static structure of a network's dynamic stiffness for :func:`sparse_solve`.

    ``m_pattern, c_pattern, k_pattern``: structurally non-zero (i, j) of M, C, K; ``rhs_rows``: DOFs
    that track inputs load directly; ``order``: elimination order (greedy minimum degree).
    """

    n: int
    m_pattern: frozenset
    c_pattern: frozenset
    k_pattern: frozenset
    rhs_rows: frozenset
    order: tuple


def _pattern(a):
    rows, cols = np.nonzero(np.asarray(a))
    return frozenset((int(i), int(j)) for i, j in zip(rows, cols))


def sparse_plan(M, C, K, M_u, C_u, K_u) -> SparsePlan:
    """The elimination plan of the structure of concrete matrices (numpy arrays, one parameter set).

    Callers pass matrices at generic parameter values (see :mod:`trackopt.frequency`), so that an entry
    that is zero there is structurally zero for every parameter value.
    """
    mats = [np.asarray(a) for a in (M, C, K, M_u, C_u, K_u)]
    M, C, K, M_u, C_u, K_u = mats
    n = M.shape[0]
    m_p, c_p, k_p = _pattern(M), _pattern(C), _pattern(K)
    rhs = np.abs(M_u).sum(1) + np.abs(C_u).sum(1) + np.abs(K_u).sum(1)
    adj = {i: set() for i in range(n)}
    for i, j in m_p | c_p | k_p:
        if i != j:
            adj[i].add(j)
            adj[j].add(i)
    order, remaining = [], set(range(n))
    while remaining:
        v = min(remaining, key=lambda i: (len(adj[i] & remaining), i))
        nb = adj[v] & remaining
        for a in nb:
            adj[a] |= nb - {a}
        order.append(v)
        remaining.remove(v)
    return SparsePlan(n, m_p, c_p, k_p, frozenset(int(i) for i in np.flatnonzero(rhs)), tuple(order))


def _sparse_entries(plan: SparsePlan, M, C, K, w, stacked: bool = False):
    """The structurally non-zero entries of Z(ω) = K − ω²M + iωC, each an array over ω (dict (i, j) → (nw,)).

    The values of K, M and C are gathered in one operation per matrix. ``stacked=False`` then builds
    each entry as its own expression, which XLA fuses into the elimination that reads it: the
    undifferentiated FRF of 10⁴ ICE designs × 512 frequencies in 3.4 s, where one (nnz, nw) array sliced
    per entry took 8.4 s. ``stacked=True`` builds that array as one product ``(nnz, 3) @ (3, nω)`` of the
    entries' (k, m, c) and (1, −ω², iω), whatever the number of entries: the derivative rule uses it (XLA
    keeps a product, where the elementwise sum would be recomputed in every fusion that reads an entry).
    """
    entries = sorted(plan.m_pattern | plan.c_pattern | plan.k_pattern)
    rows = np.array([i for i, _ in entries], int)
    cols = np.array([j for _, j in entries], int)
    w = jnp.asarray(w, dtype=float)

    def values(a, pattern):
        mask = np.array([ij in pattern for ij in entries], bool)
        if not mask.any():
            return None
        v = jnp.asarray(a, dtype=float)[rows, cols]
        return v if mask.all() else jnp.where(mask, v, 0.0)

    k, m, c = values(K, plan.k_pattern), values(M, plan.m_pattern), values(C, plan.c_pattern)
    if stacked:
        zero = jnp.zeros((len(entries),))
        coef = jnp.stack([zero if a is None else a for a in (k, m, c)], axis=1) + 0j
        basis = jnp.stack([jnp.ones_like(w), -(w**2), jnp.zeros_like(w)]) + 1j * jnp.stack(
            [jnp.zeros_like(w), jnp.zeros_like(w), w])
        z = jnp.matmul(coef, basis, precision=jax.lax.Precision.HIGHEST)
        return {ij: z[q] for q, ij in enumerate(entries)}
    w2 = w**2
    out = {}
    for q, ij in enumerate(entries):
        z = jnp.zeros(w.shape, complex)
        if k is not None:
            z = z + k[q]
        if m is not None:
            z = z - m[q] * w2
        if c is not None:
            z = z + 1j * (c[q] * w)
        out[ij] = z
    return out


def _sparse_factor(plan: SparsePlan, A):
    """Gaussian elimination of the entries ``A`` in the plan's order, without pivoting.

    Returns (1/pivot per DOF, multipliers per eliminated entry (i, k), U rows per DOF) for
    :func:`_sparse_substitute`."""
    A = dict(A)
    done, inv_pivot, mults, u_rows = set(), {}, {}, {}
    for k in plan.order:
        done.add(k)
        inv = 1.0 / A[(k, k)]
        rows = [i for i in plan.order if i not in done and (i, k) in A]
        cols = [j for j in plan.order if j not in done and (k, j) in A]
        mults[k] = []
        for i in rows:
            m = A.pop((i, k)) * inv
            mults[k].append((i, m))
            for j in cols:
                upd = m * A[(k, j)]
                A[(i, j)] = A[(i, j)] - upd if (i, j) in A else -upd
        inv_pivot[k] = inv
        u_rows[k] = [(j, A[(k, j)]) for j in cols]
    return inv_pivot, mults, u_rows


def _sparse_substitute(plan: SparsePlan, factors, F):
    """Forward and back substitution with :func:`_sparse_factor`'s factors; F: dict row → (nw, r).
    Returns dict DOF → (nw, r) array, or None for a DOF that is structurally zero."""
    inv_pivot, mults, u_rows = factors
    b = dict(F)
    for k in plan.order:
        if k not in b:
            continue
        for i, m in mults[k]:
            upd = m[:, None] * b[k]
            b[i] = b[i] - upd if i in b else -upd
    x = {}
    for k in reversed(plan.order):
        s = b.get(k)
        for j, u in u_rows[k]:
            if x[j] is not None:
                t = u[:, None] * x[j]
                s = -t if s is None else s - t
        x[k] = None if s is None else s * inv_pivot[k][:, None]
    return x


def _stack(plan: SparsePlan, x):
    shape = next(v for v in x.values() if v is not None).shape
    zero = jnp.zeros(shape, dtype=complex)
    return jnp.stack([zero if x[i] is None else x[i] for i in range(plan.n)])



def _sparse_factor_divided(plan: SparsePlan, A):
    """:func:`_sparse_factor`'s elimination written so that XLA compiles it without duplicating it.

    XLA fuses a cheap elementwise producer into every consumer that reads it, recomputing it there. In
    an elimination unrolled entry by entry every value feeds later values, so each fused consumer
    recomputes the chain of eliminations behind it: the derivative rule's program (its solves read every
    DOF of the solution separately) held 26× the multiplications of its source and compiled in ~8 s for
    the 20-DOF ICE. XLA does not duplicate a division, so here every value with more than one reader is
    either a quotient or a short sum of quotients: step k's update is one array ``(col ⊗ row) / d_k``,
    each entry after elimination its initial value minus slices of those arrays.

    Returns (pivots d_k, unscaled column entries ``[(i, a_ik)]`` and row entries ``[(j, a_kj)]`` per DOF):
    ``Z = L U`` with ``L_ik = a_ik / d_k`` (unit diagonal) and ``U_kj = a_kj``, ``U_kk = d_k``, for
    :func:`_substitute_divided`."""
    A = dict(A)
    done, pivots, cols_of, rows_of = set(), {}, {}, {}
    for k in plan.order:
        done.add(k)
        d = A[(k, k)]
        rows = [i for i in plan.order if i not in done and (i, k) in A]
        cols = [j for j in plan.order if j not in done and (k, j) in A]
        col = [(i, A.pop((i, k))) for i in rows]
        row = [(j, A[(k, j)]) for j in cols]
        if rows and cols:
            P = (jnp.stack([a for _, a in col])[:, None] * jnp.stack([a for _, a in row])[None]) / d
            for r, i in enumerate(rows):
                for c, j in enumerate(cols):
                    A[(i, j)] = A[(i, j)] - P[r, c] if (i, j) in A else -P[r, c]
        pivots[k], cols_of[k], rows_of[k] = d, col, row
    return pivots, cols_of, rows_of


def _substitute_divided(plan: SparsePlan, factors, F, transposed: bool = False):
    """``Z x = F`` (or ``Zᵀ x = F``) with :func:`_sparse_factor_divided`'s factors of ``Z = L U``, each
    solution entry a quotient (see there). F: dict row → (nw, r); returns dict DOF → (nw, r) array, or None
    for a structurally zero DOF.

    ``Z``: ``L y = F`` forward (``t_k = b_k / d_k``, ``b_i −= a_ik t_k`` over the column entries), then
    ``U x = y`` backward (``x_k = (b_k − Σ_j a_kj x_j) / d_k`` over the row entries). ``Zᵀ = Uᵀ Lᵀ``: the
    same with the row and column entries exchanged (``Uᵀ y = F`` with ``y_k = b_k / d_k``, then ``Lᵀ x = y``
    with ``x_k = (b_k − Σ_i a_ik x_i) / d_k``, as ``b_k = d_k y_k``)."""
    pivots, cols_of, rows_of = factors
    forward, backward = (rows_of, cols_of) if transposed else (cols_of, rows_of)
    b = dict(F)
    for k in plan.order:
        if k not in b or not forward[k]:
            continue
        t = b[k] / pivots[k][:, None]
        for i, a in forward[k]:
            upd = a[:, None] * t
            b[i] = b[i] - upd if i in b else -upd
    x = {}
    for k in reversed(plan.order):
        s = b.get(k)
        for j, a in backward[k]:
            if x[j] is not None:
                t = a[:, None] * x[j]
                s = -t if s is None else s - t
        x[k] = None if s is None else s / pivots[k][:, None]
    return x


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def sparse_solve(plan: SparsePlan, M, C, K, w, F):
    """X = Z(ω)⁻¹ F for ``Z = K − ω²M + iωC`` with the static structure of ``plan``.

    Gaussian elimination in the plan's order without pivoting, unrolled over the structurally non-zero
    entries only (each an array over frequency), so that XLA fuses it. F: dict row -> (nw, r) array for
    the structurally non-zero rows. Returns (n, nw, r).

    Differentiated by ``dX = Z⁻¹ (dF − dZ X)`` with one sparse factorisation for X and dX
    (:func:`_factored_tangent_solve`): the elimination itself is never differentiated, and a gradient costs
    a few sparse substitutions. The rule factors and substitutes in the form XLA compiles without
    recomputing it inside every fusion (:func:`_sparse_factor_divided`): the 20-DOF ICE's gradient program
    has ~1.2× the multiplications of its source instead of ~25×.

    Without pivoting the pivots are Schur complements of Z. For a passive network Z is complex symmetric
    with Im Z = ωC ⪰ 0, and every body DOF of a railway model carries damping, so the pivots stay away
    from 0. Creep models (wheel–rail contacts) have a non-symmetric, non-passive K, where that argument
    does not hold: their FRFs are checked against the pivoted :func:`solve` in the tests (lateral
    models), and a zero pivot shows as inf/NaN, never as a silently wrong finite value.
    """
    factors = _sparse_factor(plan, _sparse_entries(plan, M, C, K, w))
    return _batch_first(_stack(plan, _sparse_substitute(plan, factors, F)))


@sparse_solve.defjvp
def _sparse_solve_jvp(plan, primals, tangents):
    M, C, K, w, F = primals
    dM, dC, dK, dw, dF = tangents
    factors = _sparse_factor_divided(plan, _sparse_entries(plan, M, C, K, w, stacked=True))  # one for X and dX
    X = _batch_first(_stack(plan, _substitute_divided(plan, factors, F)))
    # dZ = dK − ω² dM + iω dC + dω (i C − 2ω M)
    dZ = dynamic_stiffness_nnw(dM, dC, dK, w) + (1j * jnp.asarray(C)[..., None] - 2.0 * jnp.asarray(M)[..., None] * w) * dw
    shape = next(iter(F.values())).shape  # (nw, r)
    dF = jnp.stack([dF[i] + 0j if i in dF else jnp.zeros(shape, complex) for i in range(plan.n)])
    return X, _factored_tangent_solve(plan, factors, M, C, K, w, dF - jnp.einsum("ijw,jwr->iwr", dZ, X))


def contract(W, X):
    """``Σ_i W[:, i] X[i]``: (p, nw, r) from output rows W (p, n, nw) and X (n, nw, r)."""
    return jnp.sum(W[..., None] * X[None], axis=1)


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def sparse_solve_rows(plan: SparsePlan, M, C, K, w, F, W):
    """``contract(W, sparse_solve(plan, M, C, K, w, F))``: output rows W (p, n, nw) applied to the solution,
    (p, nw, r), without stacking the solution first.

    Each output is a sum over the DOFs of the substitution's entries, so XLA fuses the elimination, the
    substitution and the outputs into one loop. Stacked first, the solution is a concatenation that XLA
    splits into one fusion per DOF, each recomputing the elimination it needs: the ICE's compiled FRF had
    1623 multiplications where this has 477, and its peak |H| over 10⁴ designs × 512 frequencies took
    2.75 s where this takes 1.13 s (``python benchmarks/bench_frequency.py``, 2-core CPU).

    Differentiated as the composition it equals (its JVP is that of ``contract`` ∘ :func:`sparse_solve`),
    so derivative programs and values are those of the stacked form.
    """
    x = _sparse_substitute(plan, _sparse_factor(plan, _sparse_entries(plan, M, C, K, w)), F)
    y = None
    for i in range(plan.n):
        if x[i] is not None:
            t = W[:, i, :, None] * x[i][None]
            y = t if y is None else y + t
    return _batch_first(y)


@sparse_solve_rows.defjvp
def _sparse_solve_rows_jvp(plan, primals, tangents):
    y, dy = jax.jvp(lambda M, C, K, w, F, W: contract(W, sparse_solve(plan, M, C, K, w, F)), primals, tangents)
    return _batch_first(y), dy


_DENSE = contextvars.ContextVar("trackopt_dense_solves", default=False)


@contextlib.contextmanager
def dense_solves():
    """Model FRFs traced inside this context solve with LAPACK's dense pivoted LU (:func:`dense_solve_rows`)
    instead of the sparse elimination: for a program compiled to run once or a few times (a report, an
    analysis), whose compilation the unrolled elimination would dominate. The same numbers to rounding.
    The choice is made when a function is traced and is part of the traced program's static arguments (the
    plan), so a program traced outside the context keeps the sparse solve."""
    token = _DENSE.set(True)
    try:
        yield
    finally:
        _DENSE.reset(token)


def dense_active() -> bool:
    """Whether :func:`dense_solves` is active (at trace time)."""
    return _DENSE.get()


def traced_dense(fn):
    """``fn`` run inside :func:`dense_solves`: jitted, its program is traced with the dense solves."""

    @functools.wraps(fn)
    def call(*args, **kwargs):
        with dense_solves():
            return fn(*args, **kwargs)

    return call


@dataclasses.dataclass(frozen=True)
class DensePlan:
    """The size of a network's dynamic stiffness and the rows the track inputs load, for
    :func:`dense_solve_rows` (the stand-in for a :class:`SparsePlan` where the solve is dense)."""

    n: int
    rhs_rows: frozenset


def dense_solve_rows(plan: DensePlan, M, C, K, w, F, W):
    """:func:`sparse_solve_rows` by LAPACK's pivoted LU, one batched call over the frequencies (a program
    whose size does not grow with the model, where the sparse elimination's grows with the fill-in), with
    JAX's derivative rule for ``jnp.linalg.solve`` (the factors reused): ``F`` dict row -> (nw, r), ``W``
    (p, n, nw); returns (p, nw, r). Programs that use it are compiled to run once, never inside the
    optimiser's program; in a design run they run under the execution lock
    (:data:`trackopt._compile.lock.EXECUTION_LOCK`), never beside another LAPACK call, which jaxlib 0.10.2
    can hang."""
    shape = next(iter(F.values())).shape  # (nw, r)
    rhs = jnp.stack([F[i] + 0j if i in F else jnp.zeros(shape, complex) for i in range(plan.n)])
    Z = jnp.moveaxis(dynamic_stiffness_nnw(M, C, K, w), -1, 0)  # (nw, n, n)
    X = jnp.moveaxis(jnp.linalg.solve(Z, jnp.moveaxis(rhs, 1, 0)), 0, 1)  # (n, nw, r)
    return _batch_first(contract(W, X))


def _factored_tangent_solve(plan: SparsePlan, factors, M, C, K, w, b):
    """Z⁻¹ b with Z's sparse ``factors``, for a dense right-hand side b (n, nw, r) that is linear in the
    tangents, as a ``lax.custom_linear_solve`` so that reverse mode can transpose it: the transposed solve
    ``Z⁻ᵀ`` reuses the factors of Z = L U (forward substitution with Uᵀ, back substitution with Lᵀ)."""
    rows = lambda rhs: {i: rhs[i] for i in range(plan.n)}  # noqa: E731

    def matvec(x):
        return jnp.einsum("ijw,jwr->iwr", dynamic_stiffness_nnw(M, C, K, w), x)

    x = jax.lax.custom_linear_solve(
        matvec, b,
        solve=lambda _, rhs: _stack(plan, _substitute_divided(plan, factors, rows(rhs))),
        transpose_solve=lambda _, rhs: _stack(plan, _substitute_divided(plan, factors, rows(rhs), transposed=True)))
    return _batch_first(x)


def dynamic_stiffness_nnw(M, C, K, w):
    """Z(ω) = K − ω²M + iωC laid out (n, n, nw)."""
    w = jnp.asarray(w, dtype=float)
    K, C, M = (jnp.asarray(a, dtype=float)[..., None] for a in (K, C, M))
    return (K - w**2 * M) + 1j * (w * C)


def input_matrix_nmw(M_u, C_u, K_u, w):
    """K_u + iω C_u − ω² M_u laid out (n, m, nw)."""
    w = jnp.asarray(w, dtype=float)
    K_u = jnp.asarray(K_u, dtype=float)[..., None]
    B = K_u + 1j * (w * jnp.asarray(C_u, dtype=float)[..., None])
    if M_u is not None:
        B = B - w**2 * jnp.asarray(M_u, dtype=float)[..., None]
    return B

