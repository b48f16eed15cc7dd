"""Eigenvalue solvers with derivative rules: the symmetric generalised problem (undamped modes) and the
general eigenproblem of a state matrix (complex modes), with the tolerances that go with them.

Derivative policies (first order; eigenvectors carry no derivative):

* :func:`gen_eigh` — ``dλ_i = φ_iᵀ (dK − λ_i dM) φ_i`` for mass-normalised φ; finite at repeated λ.
* :func:`eigvals` / :func:`eig` — ``dλ_k = (w_kᴴ dA v_k)/(w_kᴴ v_k)`` with LAPACK's left vectors, made
  cluster-aware for (nearly) repeated roots (see :func:`eig_tangent`); rigid roots get a zero tangent.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from .safe import sym

__all__ = ["RIGID_RTOL_COMPLEX", "RIGID_RTOL_UNDAMPED", "CLUSTER_RTOL", "EIG_CHUNK", "STABLE_RTOL", "gen_eigh",
           "eig_tangent", "lapack_eigvals", "eigvals", "eig", "eigenvalue_order"]


# Relative tolerance on |λ| under which a state-space eigenvalue counts as a rigid-body (zero) root.
# A rigid mode without damping is a defective double root; LAPACK returns it as ±O(√ε·|A|), which is
# ~1e-9 relative for railway models, so the tolerance sits well above √ε ≈ 1.5e-8.
RIGID_RTOL_COMPLEX = 1e-6
# Relative tolerance on ω² for the symmetric (undamped) problem, whose zero roots are accurate to ε·|λ|.
RIGID_RTOL_UNDAMPED = 1e-10
# Relative distance (to max |λ|) under which state-space eigenvalues form one cluster for the
# derivative (see _eig_tangent). Exactly repeated roots (a symmetric vehicle's front and rear bogie
# modes) come out of LAPACK ~1e-15 apart; treating distinct but close roots as a cluster is harmless,
# since for them W_cᴴ V_c is already diagonal.
CLUSTER_RTOL = 1e-8
# Matrices per LAPACK call when eigenvalues are batched with vmap (see _lapack_eigvals).
EIG_CHUNK = 64

# Relative threshold on Re λ / |λ| above which a root counts as unstable (stability checks, hunting scans).
STABLE_RTOL = 1e-9


def _gen_eigh_primal(M, K):
    # Cholesky reduction M = L Lᵀ: eigh of L⁻¹ K L⁻ᵀ, φ = L⁻ᵀ y (then φᵀ M φ = yᵀ y = I).
    L = jnp.linalg.cholesky(M)
    X = jax.scipy.linalg.solve_triangular(L, K, lower=True)
    S = sym(jax.scipy.linalg.solve_triangular(L, X.T, lower=True))
    lam, y = jnp.linalg.eigh(S)
    phi = jax.scipy.linalg.solve_triangular(L.T, y, lower=False)
    return lam, phi


@jax.custom_jvp
def gen_eigh(M, K):
    """(λ ascending, mass-normalised φ) of symmetric K φ = λ M φ; only λ is differentiated."""
    return _gen_eigh_primal(M, K)


@gen_eigh.defjvp
def _gen_eigh_jvp(primals, tangents):
    # dλ_i = φ_iᵀ (dK − λ_i dM) φ_i: first-order perturbation theory for mass-normalised φ. It needs no
    # 1/(λ_i − λ_j) eigenvector terms, so it is finite for repeated λ (there it gives the diagonal of
    # the projected perturbation, whose sum over the cluster is exact).
    M, K = primals
    dM, dK = tangents
    lam, phi = _gen_eigh_primal(M, K)
    dlam = jnp.einsum("ji,jk,ki->i", phi, sym(dK), phi) - lam * jnp.einsum(
        "ji,jk,ki->i", phi, sym(dM), phi
    )
    return (lam, phi), (dlam, jnp.zeros_like(phi))




def eig_tangent(A, dA, w, vl, vr, rigid_rtol):
    # First-order perturbation: dλ_k = (w_kᴴ dA v_k)/(w_kᴴ v_k) for a simple eigenvalue, with LAPACK's
    # left eigenvectors (w_kᴴ A = λ_k w_kᴴ) rather than rows of V⁻¹, which stay accurate when other
    # eigenvalues are (nearly) defective.
    #
    # Within a cluster of (nearly) repeated eigenvalues — the front and rear bogie modes of a
    # symmetric vehicle — LAPACK's left and right vectors are not biorthogonal (w_iᴴ v_j ≠ 0 for i ≠ j
    # in the cluster), and the simple formula is wrong even for the cluster sum. There the tangent is
    # the diagonal of the projected perturbation (W_cᴴ V_c)⁻¹ W_cᴴ dA V_c in the basis V_c: linear in
    # dA, equal to the simple formula for an isolated eigenvalue, and with the exact cluster sum
    # (its trace). This is ``diag(solve(S ∘ Γ, W^H dA V))`` with ``S = W^H V`` masked to the clusters
    # Γ, which is block diagonal, so one solve handles every cluster.
    #
    # Rigid roots (|λ| tiny) are structural: the perturbations a design makes keep them at 0, so their
    # tangent is 0 (the formula would give 0/0 at the defective zero root of a free body).
    n = w.shape[-1]
    mag = jnp.abs(w)
    scale = jnp.max(mag)
    rigid = mag <= rigid_rtol * scale
    eye = jnp.eye(n, dtype=bool)
    close = (jnp.abs(w[:, None] - w[None, :]) <= CLUSTER_RTOL * scale) & ~rigid[:, None] & ~rigid[None, :]
    # transitive closure, so that each cluster is a full block (log2(n) boolean squarings)
    for _ in range(max(1, int(np.ceil(np.log2(max(n, 2)))))):
        close = (close.astype(jnp.float32) @ close.astype(jnp.float32)) > 0
    cluster = close | eye
    S = vl.conj().T @ vr
    S = jnp.where(cluster, S, 0.0)
    S = jnp.where(eye & rigid[:, None], 1.0, S)
    D = vl.conj().T @ dA.astype(vr.dtype) @ vr
    dlam = jnp.diagonal(jnp.linalg.solve(S, jnp.where(cluster, D, 0.0)))
    return jnp.where(rigid, 0.0, dlam)


@jax.custom_batching.custom_vmap
def lapack_eigvals(A):
    return jnp.linalg.eigvals(A)


@lapack_eigvals.def_vmap
def _lapack_eigvals_vmap(axis_size, in_batched, A):
    # Under vmap, solve the batch in chunks with lax.map rather than in one LAPACK call: jaxlib's
    # batched geev allocates (unused) eigenvector outputs for the whole batch, and on CPU the chunked
    # loop runs ~10 % faster for 10⁴–10⁵ 20×20 state matrices (benchmarks/bench_eig.py).
    (batched,) = in_batched
    if not batched:
        return jnp.broadcast_to(jnp.linalg.eigvals(A), (axis_size,) + A.shape[:-1]), True
    return jax.lax.map(jnp.linalg.eigvals, A, batch_size=min(EIG_CHUNK, axis_size)), True


@partial(jax.custom_jvp, nondiff_argnums=(1,))
def eigvals(A, rigid_rtol):
    return lapack_eigvals(A)


@eigvals.defjvp
def _eigvals_jvp(rigid_rtol, primals, tangents):
    (A,), (dA,) = primals, tangents
    w, vl, vr = jax.lax.linalg.eig(A, compute_left_eigenvectors=True, compute_right_eigenvectors=True)
    return w, eig_tangent(A, dA, w, vl, vr, rigid_rtol)


@partial(jax.custom_jvp, nondiff_argnums=(1,))
def eig(A, rigid_rtol):
    w, vr = jax.lax.linalg.eig(A, compute_left_eigenvectors=False, compute_right_eigenvectors=True)
    return w, vr


@eig.defjvp
def _eig_jvp(rigid_rtol, primals, tangents):
    (A,), (dA,) = primals, tangents
    w, vl, vr = jax.lax.linalg.eig(A, compute_left_eigenvectors=True, compute_right_eigenvectors=True)
    return (w, vr), (eig_tangent(A, dA, w, vl, vr, rigid_rtol), jnp.zeros_like(vr))


def eigenvalue_order(lam):
    """Indices sorting λ by |λ| ascending, then Im λ descending, then Re λ ascending (then position).

    Computed from ranks (how many entries come before each one) rather than a sort: for the ~20
    eigenvalues of a vehicle this is all-pairs comparisons, ~6x faster than lexsort on CPU under vmap.
    NaN keys (a failed solve) count as +inf, so the result is always a permutation."""
    n = lam.shape[-1]
    keys = [jnp.abs(lam), -lam.imag, lam.real]
    keys = [jnp.where(jnp.isnan(k), jnp.inf, k) for k in keys]
    idx = jnp.arange(n)
    before = idx[None, :] < idx[:, None]  # entry j before entry i, built from the last key up
    for k in reversed(keys):
        kj, ki = k[None, :], k[:, None]
        before = (kj < ki) | ((kj == ki) & before)
    rank = jnp.sum(before, axis=1)
    return jnp.zeros(n, dtype=idx.dtype).at[rank].set(idx)
