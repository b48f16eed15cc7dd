"""Hunting of railway wheelsets and bogies: critical speed, eigenvalues against speed, kinematic wavelength.

A model with wheel–rail contacts (:class:`~trackopt.network.WheelRailContact`, templates
``wheelset_lateral`` and ``bogie_lateral``) has matrices ``M, C(V), K(V)`` that depend on the forward
speed V through the parameter ``speed`` (m/s): creep damping falls as 1/V and the creep stiffness is
not symmetric. Above the **critical speed** a complex pair of eigenvalues has crossed into the right
half-plane and the vehicle hunts (a self-excited lateral–yaw oscillation).

Everything here is a pure JAX function of the parameter dict (SI), jit/vmap/grad-able:

* :func:`critical_speed` — V* by :func:`trackopt.stability.critical_value` over speed, differentiable in
  every suspension parameter (implicit function theorem);
* :func:`critical_speed_bounded` — the same, NaN-free: the bracket end when there is no crossing in it
  (for constraints inside an optimiser);
* :func:`speed_sweep_eigenvalues` — eigenvalues at many speeds (vmapped), for root loci and damping
  ratio against speed;
* :func:`summary` — all of the above for a report, in one compiled call;
* :func:`kinematic_wavelength` — L = 2πV/ω of the kinematic (lowest-frequency oscillatory) mode;
  :func:`klingel_wavelength` — Klingel's L = 2π√(r₀b/λ) of a free wheelset, which it approaches as
  V → 0 and the suspension stiffness → 0.

Examples
--------
>>> import trackopt
>>> from trackopt import hunting
>>> model = trackopt.load("configs/wheelset.yaml")                       # doctest: +SKIP
>>> round(float(hunting.critical_speed(model, model.params, 1.0, 300.0)) * 3.6, 1)  # km/h  # doctest: +SKIP
343.4
"""

from __future__ import annotations

import functools
import math
from typing import Mapping, NamedTuple

import jax
import jax.numpy as jnp

from ._numerics.eig import STABLE_RTOL
from ._numerics.safe import is_concrete
from .assembly import compiled_assembly, with_speed
from .modal import complex_eigenvalues, damping_ratio
from .network import SPEED_PARAM
from .stability import check, critical_value

__all__ = [
    "critical_speed",
    "critical_speed_bounded",
    "speed_sweep_eigenvalues",
    "damping_ratios",
    "kinematic_wavelength",
    "klingel_wavelength",
    "system_at_speed",
    "HuntingSummary",
    "summary",
]


def _params(model, params):
    return model.params if params is None else params


def system_at_speed(model):
    """``fn(V, params) -> (M, C, K, n_massless)``: the model's matrices at forward speed ``V`` (m/s)."""
    return _system_fn(model.network)


@functools.lru_cache(maxsize=64)
def _system_fn(network):
    matrices, n_massless = compiled_assembly(network), network.n_massless

    def fn(V, p):
        mats = matrices({**p, SPEED_PARAM: V})
        return mats.M, mats.C, mats.K, n_massless

    return fn


def _require_contacts(model):
    if not model.network.has_contacts:
        raise ValueError(f"model '{model.name}' has no wheel–rail contacts: its matrices do not depend on speed")


def _unstable(fn, p, V):
    M, C, K, n_massless = fn(V, p)
    lam = complex_eigenvalues(M, C, K, n_massless)
    return jnp.max(lam.real) > STABLE_RTOL * jnp.max(jnp.abs(lam))


def _first_unstable_bracket(fn, p, lo, hi, n_scan):
    """(a, b): neighbouring scan speeds around the first stable→unstable change, else (lo, hi); no derivative."""
    if n_scan < 2:
        return lo, hi
    p0 = jax.lax.stop_gradient(p)
    v = jnp.exp(jnp.linspace(jnp.log(lo), jnp.log(hi), n_scan))
    v = v.at[0].set(lo).at[-1].set(hi)  # the bracket ends exactly
    unstable = jax.vmap(lambda V: _unstable(fn, p0, V))(v)
    first = jnp.argmax(unstable)
    usable = jnp.any(unstable) & ~unstable[0]
    a = jnp.where(usable, v[jnp.maximum(first - 1, 0)], lo)
    b = jnp.where(usable, v[first], hi)
    return jax.lax.stop_gradient(a), jax.lax.stop_gradient(b)


@functools.lru_cache(maxsize=64)
def _critical_speed_jit(network, rtol, n_scan, bounded):
    """One compiled critical-speed function per network and settings, shared by every call."""
    fn = _system_fn(network)

    def run(p, lo, hi):
        a, b = _first_unstable_bracket(fn, p, lo, hi, n_scan)
        v = critical_value(fn, a, b, p, rtol=rtol)  # traced: NaN (zero derivative) without a crossing
        if not bounded:
            return v
        u_a = jax.lax.stop_gradient(_unstable(fn, p, a))
        u_b = jax.lax.stop_gradient(_unstable(fn, p, b))
        fill = jnp.where(u_a, lo, hi)  # unstable at the low end → lo; stable throughout → hi
        return jnp.where((u_a != u_b) & ~u_a & jnp.isfinite(v), v, fill)

    return jax.jit(run)


def critical_speed(model, params: Mapping | None = None, lo: float = 1.0, hi: float = 300.0, *,
                   rtol: float = 1e-10, n_scan: int = 64):
    """Critical (hunting) speed V* in ``[lo, hi]``, m/s: the lowest speed where max Re λ(V) changes sign.

    The bracket is first scanned at ``n_scan`` geometrically spaced speeds (one vmapped eigenvalue
    solve); the first stable→unstable pair of samples is then refined by
    :func:`trackopt.stability.critical_value`. A vehicle that hunts, restabilises and hunts again so
    gives its lowest critical speed (up to crossings closer together than the scan's spacing).
    Compiled once per network (cached): repeated calls are cheap.

    Parameters
    ----------
    model : Model
        A model with wheel–rail contacts.
    params : dict or None
        Parameter dict (SI; defaults when None). Its ``speed`` entry is ignored. V* is differentiable in
        every entry (``jax.grad`` through :func:`trackopt.stability.critical_value`; the scan carries no
        derivative).
    lo, hi : float
        Speed bracket, m/s; ``lo`` should be stable (the creep damping ∝ 1/V makes any suspended
        wheelset stable at low speed) and some speed in it unstable.
    rtol : float
        Relative tolerance on V*.
    n_scan : int, static
        Number of scan speeds (0: no scan, the whole bracket goes to critical_value).

    Returns
    -------
    scalar float, m/s
        Raises ValueError when no change of stability is found (concrete values); NaN under
        ``jit``/``vmap``.
    """
    _require_contacts(model)
    p = dict(_params(model, params))
    run = _critical_speed_jit(model.network, float(rtol), int(n_scan), False)
    v = run(p, jnp.asarray(lo, float), jnp.asarray(hi, float))
    if is_concrete(v) and not bool(jnp.isfinite(jax.lax.stop_gradient(v))):
        m = model.matrices(with_speed(model.network, p, float(lo)))
        if not bool(check(m.M, m.C, m.K, model.n_massless).stable):
            raise ValueError(f"critical_speed: the system is already unstable at lo = {float(lo):.6g} m/s; "
                             "lower the bracket's lower end")
        raise ValueError(f"critical_speed: no change of stability found in [lo, hi] = [{float(lo):.6g}, "
                         f"{float(hi):.6g}] m/s (scanned at {n_scan} speeds); widen the bracket")
    return v


def critical_speed_bounded(model, params: Mapping | None = None, lo: float = 1.0, hi: float = 300.0, *,
                           rtol: float = 1e-10, n_scan: int = 64):
    """:func:`critical_speed`, but ``hi`` when the system is stable on the whole bracket and ``lo`` when it is
    unstable at ``lo`` (zero derivative there), never NaN or an error: for constraints.

    Returns
    -------
    scalar float, m/s
    """
    _require_contacts(model)
    p = dict(_params(model, params))
    run = _critical_speed_jit(model.network, float(rtol), int(n_scan), True)
    return run(p, jnp.asarray(lo, float), jnp.asarray(hi, float))


def speed_sweep_eigenvalues(model, params: Mapping | None, speeds):
    """State-space eigenvalues at every speed, vmapped.

    Parameters
    ----------
    model : Model with wheel–rail contacts
    params : dict or None
    speeds : (n_v,) array, m/s

    Returns
    -------
    (n_v, N) complex array, rad/s, each row in the order of :func:`trackopt.modal.complex_eigenvalues`
    (ascending |λ|, so a branch may change column where two roots pass in modulus).
    """
    _require_contacts(model)
    p = dict(_params(model, params))
    fn = system_at_speed(model)

    def one(V):
        M, C, K, n_massless = fn(V, p)
        return complex_eigenvalues(M, C, K, n_massless)

    return jax.vmap(one)(jnp.asarray(speeds, float))


#: ζ = −Re λ/|λ| of eigenvalues of any shape, 0 where λ = 0: :func:`trackopt.modal.damping_ratio` (one
#: formula; the plural name is kept for the eigenvalues-against-speed arrays of this module).
damping_ratios = damping_ratio


def kinematic_wavelength(model, params: Mapping | None = None, speed: float = 1.0):
    """Wavelength L = 2πV/ω of the kinematic mode at speed V, m.

    The kinematic mode is the oscillatory root (Im λ > 0) of smallest |λ|: at low speed the creep forces
    dominate inertia and the wheelset rolls along a sinusoid whose wavelength hardly depends on V.

    Parameters
    ----------
    speed : float, m/s

    Returns
    -------
    scalar float, m
    """
    _require_contacts(model)
    return _kinematic_wavelength(_system_fn(model.network), dict(_params(model, params)), speed)


def _kinematic_wavelength(fn, p, speed):
    M, C, K, n_massless = fn(jnp.asarray(speed, float), p)
    lam = complex_eigenvalues(M, C, K, n_massless)
    osc = lam.imag > 1e-12 * jnp.max(jnp.abs(lam))
    i = jnp.argmin(jnp.where(osc, jnp.abs(lam), jnp.inf))
    return 2.0 * jnp.pi * speed / lam.imag[i]


def klingel_wavelength(r0, b, conicity):
    """Klingel's kinematic wavelength of a free wheelset, L = 2π√(r₀ b/λ), m (r₀, b in m; λ dimensionless)."""
    return 2.0 * math.pi * jnp.sqrt(r0 * b / conicity)


class HuntingSummary(NamedTuple):
    """Result of :func:`summary` (arrays; SI).

    Attributes
    ----------
    critical_speed : () float, m/s
        :func:`critical_speed_bounded` on the bracket.
    found : () bool
        Whether the bracket held a crossing (else ``critical_speed`` is a bracket end).
    eigenvalues_at_critical : (N,) complex, rad/s
    kinematic_wavelength : () float, m
    speeds : (n_speeds,) float, m/s
        From ``lo`` to 1.5 × max(V*, top speed).
    eigenvalues : (n_speeds, N) complex, rad/s
    """

    critical_speed: jax.Array
    found: jax.Array
    eigenvalues_at_critical: jax.Array
    kinematic_wavelength: jax.Array
    speeds: jax.Array
    eigenvalues: jax.Array


def summary(model, params: Mapping | None = None, lo: float = 1.0, hi: float = 300.0, top_speed: float = 0.0,
            n_speeds: int = 300, kinematic_speed: float = 1.0) -> HuntingSummary:
    """Critical speed, eigenvalues against speed and the kinematic wavelength in one compiled call.

    Parameters
    ----------
    lo, hi : float, m/s
        Bracket of the critical speed.
    top_speed : float, m/s
        The sweep reaches 1.5 × max(V*, top_speed).
    n_speeds : int, static
    kinematic_speed : float, m/s
        Speed of :func:`kinematic_wavelength`.
    """
    _require_contacts(model)
    p = dict(_params(model, params))
    return _summary_jit(model.network, int(n_speeds))(p, jnp.asarray(lo, float), jnp.asarray(hi, float),
                                              jnp.asarray(top_speed, float), jnp.asarray(kinematic_speed, float))


@functools.lru_cache(maxsize=16)
def _summary_jit(network, n_speeds):
    fn = _system_fn(network)
    bounded = _critical_speed_jit(network, 1e-10, 64, True)

    def eig(V, p):
        M, C, K, n_massless = fn(V, p)
        return complex_eigenvalues(M, C, K, n_massless)

    @jax.jit
    def run(p, lo, hi, top, v_kin):
        v = bounded(p, lo, hi)
        found = (v > lo) & (v < hi)
        v_end = 1.5 * jnp.maximum(jnp.where(found, v, hi / 1.5), top)
        speeds = jnp.linspace(lo, v_end, n_speeds)
        return HuntingSummary(v, found, eig(v, p), _kinematic_wavelength(fn, p, v_kin), speeds,
                              jax.vmap(lambda s: eig(s, p))(speeds))

    return run
