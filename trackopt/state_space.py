"""State-space form of the second-order models: ``x = [q_a, q_a', q_b]`` with massless DOFs as first-order states.

Every model is ``M q'' + C q' + K q = M_u u'' + C_u u' + K_u u`` with the last ``n_massless`` DOFs massless
(zero rows of ``M``, invertible ``C[-n_massless:, -n_massless:]``). The state is ``x = [q_a, q_a', q_b]``
with ``q_a`` the ``n_massive`` DOFs that carry mass and ``q_b`` the massless ones
(``N = 2 n_massive + n_massless``).

:func:`state_space_input` gives the python-control quadruple ``(A, B, C, D)`` of the internal state
``z = x − D u``: with the physical state as output (the default), or with the outputs of
:mod:`trackopt.outputs` (``control.ss(*model.state_space(params, outs))``).
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from ._numerics.safe import check_n_massless, is_concrete
from ._compile.staging import jit_entry

__all__ = ["StateSpace", "state_space", "state_space_input", "dof_rows", "PROPER_RTOL"]


class StateSpace(NamedTuple):
    """State-space form ``z' = A z + B u``, ``y = C z + D u`` (python-control naming).

    Attributes
    ----------
    A : (N, N) array
        State matrix, ``N = 2 n_massive + n_massless``.
    B : (N, m) array
        Input matrix.
    C : (p, N) array
        Output matrix: the identity (``p = N``, outputs the physical state ``x = [q_a, q_a', q_b]``) by
        default, or the rows of the requested outputs (:func:`state_space_input` with ``outputs``).
    D : (p, m) array
        Feedthrough. With the state as output it is the ``D`` of the change of state ``z = x − D u``.

    ``control.ss(*ss)`` builds the python-control system (after ``numpy.asarray`` of the fields).
    """

    A: jax.Array
    B: jax.Array
    C: jax.Array
    D: jax.Array


def _first_order_form(M, C, K, n_massless, with_input: bool = True):
    """State matrix A (N, N) and force-input matrix Bf (N, n) for x = [q_a, q_a', q_b], x' = A x + Bf f.

    With ``with_input=False`` Bf is None and the solves skip its right-hand sides (the state matrix
    alone is the hot path of batched eigenvalue studies)."""
    M, C, K = (jnp.asarray(a, float) for a in (M, C, K))
    n = M.shape[-1]
    n_massive = n - n_massless
    if n_massless == 0:
        rhs = [K, C, jnp.eye(n)] if with_input else [K, C]
        sol = jnp.linalg.solve(M, jnp.concatenate(rhs, axis=1))
        minv_k, minv_c = sol[:, :n], sol[:, n : 2 * n]
        A = jnp.block([[jnp.zeros((n, n)), jnp.eye(n)], [-minv_k, -minv_c]])
        if not with_input:
            return A, None
        Bf = jnp.concatenate([jnp.zeros((n, n)), sol[:, 2 * n :]], axis=0)
        return A, Bf
    # Massless rows (b):  C_ba q_a' + C_bb q_b' + K_ba q_a + K_bb q_b = f_b
    #   ⇒ q_b' = −C_bb⁻¹ (C_ba q_a' + K_ba q_a + K_bb q_b − f_b).
    # Substituting q_b' in the mass rows (a):
    #   M_aa q_a'' = f_a − C_ab C_bb⁻¹ f_b − (K_aa − C_ab C_bb⁻¹ K_ba) q_a
    #               − (C_aa − C_ab C_bb⁻¹ C_ba) q_a' − (K_ab − C_ab C_bb⁻¹ K_bb) q_b.
    Maa = M[:n_massive, :n_massive]
    Caa, Cab, Cba, Cbb = C[:n_massive, :n_massive], C[:n_massive, n_massive:], C[n_massive:, :n_massive], C[n_massive:, n_massive:]
    Kaa, Kab, Kba, Kbb = K[:n_massive, :n_massive], K[:n_massive, n_massive:], K[n_massive:, :n_massive], K[n_massive:, n_massive:]
    rhs_b = [Kba, Cba, Kbb, jnp.eye(n_massless)] if with_input else [Kba, Cba, Kbb]
    sb = jnp.linalg.solve(Cbb, jnp.concatenate(rhs_b, axis=1))
    cbb_kba, cbb_cba, cbb_kbb = sb[:, :n_massive], sb[:, n_massive : 2 * n_massive], sb[:, 2 * n_massive : 2 * n_massive + n_massless]
    k_eff = Kaa - Cab @ cbb_kba
    c_eff = Caa - Cab @ cbb_cba
    kab_eff = Kab - Cab @ cbb_kbb
    rhs_a = [k_eff, c_eff, kab_eff]
    if with_input:
        cbb_inv = sb[:, 2 * n_massive + n_massless :]
        rhs_a.append(jnp.concatenate([jnp.eye(n_massive), -Cab @ cbb_inv], axis=1))  # forces on rows a: (n_massive, n)
    sa = jnp.linalg.solve(Maa, jnp.concatenate(rhs_a, axis=1))
    m_k, m_c, m_kab = sa[:, :n_massive], sa[:, n_massive : 2 * n_massive], sa[:, 2 * n_massive : 2 * n_massive + n_massless]
    A = jnp.block(
        [
            [jnp.zeros((n_massive, n_massive)), jnp.eye(n_massive), jnp.zeros((n_massive, n_massless))],
            [-m_k, -m_c, -m_kab],
            [-cbb_kba, -cbb_cba, -cbb_kbb],
        ]
    )
    if not with_input:
        return A, None
    m_f = sa[:, 2 * n_massive + n_massless :]
    Bf = jnp.concatenate(
        [jnp.zeros((n_massive, n)), m_f, jnp.concatenate([jnp.zeros((n_massless, n_massive)), cbb_inv], axis=1)], axis=0
    )
    return A, Bf


def dof_rows(n: int, n_massless: int) -> np.ndarray:
    """Rows of the state x = [q_a, q_a', q_b] that hold the DOFs q = [q_a, q_b] (static numpy indices).

    >>> dof_rows(3, 1).tolist()
    [0, 1, 4]
    """
    n_massive = n - n_massless
    return np.concatenate([np.arange(n_massive), 2 * n_massive + np.arange(n_massless)])


@jit_entry("n_massless")
def state_space(M, C, K, n_massless: int = 0):
    """State matrix of ``M q'' + C q' + K q = f``.

    Parameters
    ----------
    M, C, K : (n, n) arrays
        Mass, damping and stiffness matrices (SI). ``K`` and ``C`` may be non-symmetric.
    n_massless : int, static
        Number ``n_massless`` of trailing massless DOFs (zero rows/cols of ``M``, invertible ``C[-n_massless:, -n_massless:]``).

    Returns
    -------
    (N, N) array
        ``A`` with ``N = 2 n_massive + n_massless``, ``n_massive = n − n_massless``, for the state ``x = [q_a, q_a', q_b]``. For
        ``n_massless = 0`` this is ``[[0, I], [−M⁻¹K, −M⁻¹C]]``. Massless DOFs are eliminated exactly by
        solving their (first-order) rows for ``q_b'``.

    Examples
    --------
    >>> import jax.numpy as jnp, trackopt
    >>> from trackopt.state_space import state_space
    >>> state_space(jnp.eye(1), 0.2 * jnp.eye(1), 4.0 * jnp.eye(1))
    Array([[ 0. ,  1. ],
           [-4. , -0.2]], dtype=float64)
    """
    n_massless = check_n_massless(jnp.shape(M)[-1], n_massless)
    return _first_order_form(M, C, K, n_massless, with_input=False)[0]


#: Relative size, against the terms that make it up, below which the input-rate coefficient of an output
#: counts as round-off (an output that does not depend on u'): see :func:`state_space_input`.
PROPER_RTOL = 1e-9


def state_space_input(M, C, K, M_u, C_u, K_u, n_massless: int = 0, outputs=None, *,
                      names: Sequence[str] | None = None) -> StateSpace:
    """State space of ``M q'' + C q' + K q = M_u u'' + C_u u' + K_u u`` with input ``u``.

    The ``C_u u'`` term is absorbed by the change of state ``z = x − D u`` with ``D = Bf C_u``
    (``Bf`` maps forces into ``x' = A x + Bf f``), which gives ``z' = A z + (A D + Bf K_u) u`` and
    ``x = z + D u``, so that ``H(s) = (sI − A)⁻¹ Bf (K_u + s C_u)``.

    Outputs
    -------
    With ``outputs`` (:class:`trackopt.outputs.OutputMatrices`: ``y = Cq q + Cv q' + Ca q'' + Dq u +
    Dv u' + Da u''``) the output equation ``y = C z + D_y u`` follows from ``x = z + D u`` and
    ``x' = A z + B u + D u'``: ``q`` and ``q_a'`` are rows of ``x``, ``q_b'`` and ``q_a''`` rows of ``x'``.
    Writing ``y = P x + R x' + Dq u + Dv u' + Da u''``,

        C = P + R A,    D_y = P D + R B + Dq,    and the u' coefficient  E = R D + Dv  must vanish.

    An output with a ``u'`` term (``E ≠ 0``: the acceleration of a body tied to the track by a damper,
    a damper force to the track, a wheel force; an improper transfer function), a ``u''`` term
    (``Da ≠ 0``: an inerter to the track) or an acceleration of a massless node (``q_b''``) has no such
    form. ``E`` counts as zero when ``|E_ij| <= PROPER_RTOL · (Σ_k |R_ik| · max|D| + |Dv_ij|)``
    (round-off of the terms that cancel).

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
    outputs : OutputMatrices or None
        The p outputs (``Cq``, ``Cv``, ``Ca`` (p, n); ``Dq``, ``Dv``, ``Da`` (p, m)); None: the state.
    names : sequence of str, optional
        Output labels for error messages (``OutputSet.names``).

    Returns
    -------
    StateSpace
        ``A`` (N, N), ``B`` (N, m); without ``outputs`` ``C`` (N, N) = I and ``D`` (N, m), outputs
        ``y = x = [q_a, q_a', q_b]``; with them ``C`` (p, N) and ``D`` (p, m). An output with no proper
        form raises ValueError naming it when the matrices are concrete; under tracing its rows of
        ``C`` and ``D`` are NaN.

    Examples
    --------
    >>> import jax.numpy as jnp, trackopt
    >>> from trackopt.state_space import state_space_input
    >>> ss = state_space_input(jnp.eye(1), jnp.eye(1), 4 * jnp.eye(1), None, jnp.eye(1), 4 * jnp.eye(1))
    >>> ss.D.ravel()
    Array([0., 1.], dtype=float64)
    """
    n = jnp.shape(M)[-1]
    n_massless = check_n_massless(n, n_massless)
    A, Bf = _first_order_form(M, C, K, n_massless)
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
    if outputs is None:
        return StateSpace(A, B, jnp.eye(A.shape[0]), D)
    Cy, Dy = _output_equation(A, B, D, n, n_massless, outputs, names)
    return StateSpace(A, B, Cy, Dy)


def _output_equation(A, B, D, n, n_massless, om, names):
    """(C, D_y) of y = C z + D_y u for output matrices ``om``; see :func:`state_space_input`."""
    n_massive = n - n_massless
    N = 2 * n_massive + n_massless
    Cq, Cv, Ca, Dq, Dv, Da = (jnp.asarray(a, float) for a in om)
    p = Cq.shape[0]
    if Cq.shape != (p, n) or Cv.shape != (p, n) or Ca.shape != (p, n):
        raise ValueError(f"state_space_input: output matrices Cq, Cv, Ca must be (p, n) = (p, {n}), got "
                         f"{Cq.shape}, {Cv.shape}, {Ca.shape}")
    m = D.shape[1]
    if Dq.shape != (p, m) or Dv.shape != (p, m) or Da.shape != (p, m):
        raise ValueError(f"state_space_input: output matrices Dq, Dv, Da must be (p, m) = ({p}, {m}), got "
                         f"{Dq.shape}, {Dv.shape}, {Da.shape}")
    rows = dof_rows(n, n_massless)
    # y = P x + R x' + Dq u + Dv u' + Da u'': P on x (q at the DOF rows, q_a' at the velocity rows),
    # R on x' (q_b' at the massless rows, q_a'' at the velocity rows).
    P = jnp.zeros((p, N)).at[:, rows].set(Cq).at[:, n_massive : 2 * n_massive].add(Cv[:, :n_massive])
    R = jnp.zeros((p, N)).at[:, 2 * n_massive :].set(Cv[:, n_massive:]).at[:, n_massive : 2 * n_massive].set(Ca[:, :n_massive])
    Cy = P + R @ A
    Dy = P @ D + R @ B + Dq
    E = R @ D + Dv  # coefficient of u'
    scale = jnp.sum(jnp.abs(R), axis=1, keepdims=True) * jnp.max(jnp.abs(D), initial=0.0) + jnp.abs(Dv)
    rate = jnp.any(jnp.abs(E) > PROPER_RTOL * scale, axis=1)
    accel = jnp.any(Da != 0, axis=1)
    node = jnp.any(Ca[:, n_massive:] != 0, axis=1)
    bad = rate | accel | node
    if is_concrete(bad):
        if bool(jnp.any(bad)):
            labels = list(names) if names is not None else [f"output {i}" for i in range(p)]
            why = []
            for i in np.flatnonzero(np.asarray(bad)):
                reasons = [r for r, f in (("the input rate u' (improper transfer function)", rate),
                                          ("the input acceleration u''", accel),
                                          ("the acceleration q_b'' of a massless node", node)) if bool(f[i])]
                why.append(f"'{labels[i]}' depends on {' and '.join(reasons)}")
            raise ValueError("state_space_input: no state-space form y = C z + D u for " + "; ".join(why))
        return Cy, Dy
    Cy = jnp.where(bad[:, None], jnp.nan, Cy)
    Dy = jnp.where(bad[:, None], jnp.nan, Dy)
    return Cy, Dy
