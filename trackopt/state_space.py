"""State-space form of the second-order models: ``x = [q2, q2', q1]`` with massless DOFs as first-order states.

Every model is ``M q'' + C q' + K q = M_u u'' + C_u u' + K_u u`` with the last ``n1`` DOFs massless
(zero rows of ``M``, invertible ``C[-n1:, -n1:]``). The state is ``x = [q2, q2', q1]`` (``N = 2 n2 + n1``).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ._numerics.safe import check_n_massless, is_concrete

__all__ = ["StateSpace", "state_space", "state_space_input", "dof_rows"]


class StateSpace(NamedTuple):
    """State-space form ``z' = A z + B u``, ``y = C z + D u`` (python-control naming).

    Attributes
    ----------
    A : (N, N) array
        State matrix, ``N = 2 n2 + n1``.
    B : (N, m) array
        Input matrix.
    C : (N, N) array
        Output matrix (the identity: the outputs are the physical state ``x = [q2, q2', q1]``).
    D : (N, m) array
        Feedthrough; the internal state is ``z = x − D u``.
    """

    A: jax.Array
    B: jax.Array
    C: jax.Array
    D: jax.Array


def _first_order_form(M, C, K, n1, with_input: bool = True):
    """State matrix A (N, N) and force-input matrix Bf (N, n) for x = [q2, q2', q1], x' = A x + Bf f.

    With ``with_input=False`` Bf is None and the solves skip its right-hand sides (the state matrix
    alone is the hot path of batched eigenvalue studies)."""
    M, C, K = (jnp.asarray(a, float) for a in (M, C, K))
    n = M.shape[-1]
    n2 = n - n1
    if n1 == 0:
        rhs = [K, C, jnp.eye(n)] if with_input else [K, C]
        sol = jnp.linalg.solve(M, jnp.concatenate(rhs, axis=1))
        minv_k, minv_c = sol[:, :n], sol[:, n : 2 * n]
        A = jnp.block([[jnp.zeros((n, n)), jnp.eye(n)], [-minv_k, -minv_c]])
        if not with_input:
            return A, None
        Bf = jnp.concatenate([jnp.zeros((n, n)), sol[:, 2 * n :]], axis=0)
        return A, Bf
    # Massless rows (b):  C_ba q2' + C_bb q1' + K_ba q2 + K_bb q1 = f_b
    #   ⇒ q1' = −C_bb⁻¹ (C_ba q2' + K_ba q2 + K_bb q1 − f_b).
    # Substituting q1' in the mass rows (a):
    #   M_aa q2'' = f_a − C_ab C_bb⁻¹ f_b − (K_aa − C_ab C_bb⁻¹ K_ba) q2
    #               − (C_aa − C_ab C_bb⁻¹ C_ba) q2' − (K_ab − C_ab C_bb⁻¹ K_bb) q1.
    Maa = M[:n2, :n2]
    Caa, Cab, Cba, Cbb = C[:n2, :n2], C[:n2, n2:], C[n2:, :n2], C[n2:, n2:]
    Kaa, Kab, Kba, Kbb = K[:n2, :n2], K[:n2, n2:], K[n2:, :n2], K[n2:, n2:]
    rhs_b = [Kba, Cba, Kbb, jnp.eye(n1)] if with_input else [Kba, Cba, Kbb]
    sb = jnp.linalg.solve(Cbb, jnp.concatenate(rhs_b, axis=1))
    cbb_kba, cbb_cba, cbb_kbb = sb[:, :n2], sb[:, n2 : 2 * n2], sb[:, 2 * n2 : 2 * n2 + n1]
    k_eff = Kaa - Cab @ cbb_kba
    c_eff = Caa - Cab @ cbb_cba
    kab_eff = Kab - Cab @ cbb_kbb
    rhs_a = [k_eff, c_eff, kab_eff]
    if with_input:
        cbb_inv = sb[:, 2 * n2 + n1 :]
        rhs_a.append(jnp.concatenate([jnp.eye(n2), -Cab @ cbb_inv], axis=1))  # forces on rows a: (n2, n)
    sa = jnp.linalg.solve(Maa, jnp.concatenate(rhs_a, axis=1))
    m_k, m_c, m_kab = sa[:, :n2], sa[:, n2 : 2 * n2], sa[:, 2 * n2 : 2 * n2 + n1]
    A = jnp.block(
        [
            [jnp.zeros((n2, n2)), jnp.eye(n2), jnp.zeros((n2, n1))],
            [-m_k, -m_c, -m_kab],
            [-cbb_kba, -cbb_cba, -cbb_kbb],
        ]
    )
    if not with_input:
        return A, None
    m_f = sa[:, 2 * n2 + n1 :]
    Bf = jnp.concatenate(
        [jnp.zeros((n2, n)), m_f, jnp.concatenate([jnp.zeros((n1, n2)), cbb_inv], axis=1)], axis=0
    )
    return A, Bf


def dof_rows(n: int, n1: int) -> np.ndarray:
    """Rows of the state x = [q2, q2', q1] that hold the DOFs q = [q2, q1] (static numpy indices).

    >>> dof_rows(3, 1).tolist()
    [0, 1, 4]
    """
    n2 = n - n1
    return np.concatenate([np.arange(n2), 2 * n2 + np.arange(n1)])


def state_space(M, C, K, n_massless: int = 0):
    """State matrix of ``M q'' + C q' + K q = f``.

    Parameters
    ----------
    M, C, K : (n, n) arrays
        Mass, damping and stiffness matrices (SI). ``K`` and ``C`` may be non-symmetric.
    n_massless : int, static
        Number ``n1`` of trailing massless DOFs (zero rows/cols of ``M``, invertible ``C[-n1:, -n1:]``).

    Returns
    -------
    (N, N) array
        ``A`` with ``N = 2 n2 + n1``, ``n2 = n − n1``, for the state ``x = [q2, q2', q1]``. For
        ``n1 = 0`` this is ``[[0, I], [−M⁻¹K, −M⁻¹C]]``. Massless DOFs are eliminated exactly by
        solving their (first-order) rows for ``q1'``.

    Examples
    --------
    >>> import jax.numpy as jnp, trackopt
    >>> from trackopt.state_space import state_space
    >>> state_space(jnp.eye(1), 0.2 * jnp.eye(1), 4.0 * jnp.eye(1))
    Array([[ 0. ,  1. ],
           [-4. , -0.2]], dtype=float64)
    """
    n1 = check_n_massless(jnp.shape(M)[-1], n_massless)
    return _first_order_form(M, C, K, n1, with_input=False)[0]


def state_space_input(M, C, K, M_u, C_u, K_u, n_massless: int = 0) -> StateSpace:
    """State space of ``M q'' + C q' + K q = M_u u'' + C_u u' + K_u u`` with input ``u``.

    The ``C_u u'`` term is absorbed by the change of state ``z = x − D u`` with ``D = Bf C_u``
    (``Bf`` maps forces into ``x' = A x + Bf f``), which gives ``z' = A z + (A D + Bf K_u) u`` and
    ``x = z + D u``, so that ``H(s) = (sI − A)⁻¹ Bf (K_u + s C_u)``.

    Parameters
    ----------
    M, C, K : (n, n) arrays
        System matrices (SI).
    M_u : (n, m) array or None
        Must be zero (or None): an input acceleration term has no proper state-space form with the
        state as output. A concrete non-zero ``M_u`` raises ValueError; under tracing a non-zero
        ``M_u`` turns ``B`` and ``D`` into NaN.
    C_u, K_u : (n, m) arrays
        Input damping (N·s/m) and stiffness (N/m) matrices.
    n_massless : int, static
        Number of trailing massless DOFs.

    Returns
    -------
    StateSpace
        ``A`` (N, N), ``B`` (N, m), ``C`` (N, N) = I, ``D`` (N, m); outputs ``y = x = [q2, q2', q1]``.

    Examples
    --------
    >>> import jax.numpy as jnp, trackopt
    >>> from trackopt.state_space import state_space_input
    >>> ss = state_space_input(jnp.eye(1), jnp.eye(1), 4 * jnp.eye(1), None, jnp.eye(1), 4 * jnp.eye(1))
    >>> ss.D.ravel()
    Array([0., 1.], dtype=float64)
    """
    n = jnp.shape(M)[-1]
    n1 = check_n_massless(n, n_massless)
    A, Bf = _first_order_form(M, C, K, n1)
    D = Bf @ jnp.asarray(C_u, float)
    B = A @ D + Bf @ jnp.asarray(K_u, float)
    if M_u is not None:
        bad = jnp.any(jnp.asarray(M_u) != 0)
        if is_concrete(bad):
            if bool(bad):
                raise ValueError("state_space_input requires M_u == 0 (no input-acceleration term)")
        else:
            B = jnp.where(bad, jnp.nan, B)
            D = jnp.where(bad, jnp.nan, D)
    return StateSpace(A, B, jnp.eye(A.shape[0]), D)
