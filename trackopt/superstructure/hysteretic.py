"""A constant loss factor in the time domain: a causal generalised-Maxwell fit.

Rail pads and ballast dissipate about the same energy per cycle at every frequency: their dynamic stiffness
is ``k (1 + iη sign ω)`` (:func:`.continuous.complex_stiffness`). That law has no causal time-domain
counterpart (its impulse response begins before the impulse), so a time-domain model needs an equivalent.
Two are in trackopt:

* the viscous damper ``c = η k / ω*`` at one frequency ω* (:func:`.continuous.viscous_equivalent`, at
  :data:`~.continuous.REFERENCE_HZ`): exact there, too much damping below it and too little above;
* the generalised Maxwell model here, a spring in parallel with Maxwell branches (a spring in series with
  a damper), ``K(ω) = k (a₀ + Σᵢ aᵢ iωτᵢ / (1 + iωτᵢ))``, whose relaxation times τᵢ are spread over a band
  so that its loss factor stays close to η across the band (Nowick and Berry's relaxation spectra; the
  same construction as the Maxwell-chain fits of rail pads in the track-dynamics literature). It is
  causal and passive (every aᵢ ≥ 0) and needs no frequency of its own; each branch adds one massless
  node to a network.

:func:`maxwell_fit` computes the weights for a loss factor and a band (a non-negative least-squares fit of
``K/k`` to ``1 + iη`` at log-spaced frequencies), :func:`maxwell_stiffness` evaluates the chain's complex
stiffness and :func:`maxwell_elements` builds its network elements between two points, every value
proportional to a stiffness parameter (so a design variable or study axis on that parameter scales the
whole chain, the loss factor unchanged).

A causal model cannot hold both the storage stiffness and the loss factor exactly constant (Kramers–Kronig:
a constant η makes the storage stiffness grow as ω^(2η/π)); the fit spreads that error over the band, and
:attr:`MaxwellChain.max_error` states it.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from ..expr import Expr, as_expr
from ..network import series_spring_damper, spring_damper
from .continuous import REFERENCE_HZ

__all__ = ["MaxwellChain", "constant_q_stiffness", "maxwell_fit", "maxwell_stiffness", "maxwell_elements"]

#: Relaxation frequencies per decade (three fit η = 0.25 over two decades within 0.2 %, η = 1 within 2 %).
BRANCHES_PER_DECADE = 3
#: Fit frequencies per relaxation frequency.
_SAMPLES_PER_BRANCH = 8


@dataclasses.dataclass(frozen=True)
class MaxwellChain:
    """A generalised Maxwell model normalised by the stiffness it stands for: ``K(ω)/k = a0 + Σ a_i iωτ_i /
    (1 + iωτ_i)``.

    Attributes
    ----------
    a0 : float
        The parallel spring's share (the static stiffness over k).
    a : (n,) numpy array
        The branches' spring shares (≥ 0).
    tau : (n,) numpy array
        Their relaxation times c_i/k_i, s.
    eta : float
        The loss factor fitted.
    band_hz : (float, float)
        The band fitted over.
    f_ref_hz : float
        Where the storage stiffness is k.
    max_error : float
        The largest relative difference from :func:`constant_q_stiffness` over the band (on a grid four times
        finer than the fit's).
    """

    a0: float
    a: np.ndarray
    tau: np.ndarray
    eta: float
    band_hz: tuple[float, float]
    f_ref_hz: float
    max_error: float


def _design_matrix(omega, tau):
    s = 1j * omega[:, None] * tau[None, :]
    return np.concatenate([np.ones((omega.size, 1), complex), s / (1.0 + s)], axis=1)


def _nnls(A, b, iterations: int = 200) -> np.ndarray:
    """min ||A x − b|| with x ≥ 0 (Lawson and Hanson's active-set method; A real, small)."""
    n = A.shape[1]
    x = np.zeros(n)
    passive = np.zeros(n, bool)
    for _ in range(iterations):
        w = A.T @ (b - A @ x)
        if passive.all() or np.max(np.where(passive, -np.inf, w)) <= 1e-12 * max(1.0, np.abs(w).max()):
            break
        passive[np.argmax(np.where(passive, -np.inf, w))] = True
        while True:
            z = np.zeros(n)
            z[passive] = np.linalg.lstsq(A[:, passive], b, rcond=None)[0]
            if np.all(z[passive] > 0):
                x = z
                break
            neg = passive & (z <= 0)
            alpha = np.min(x[neg] / (x[neg] - z[neg]))
            x = x + alpha * (z - x)
            passive &= x > 1e-15
    return x


def constant_q_stiffness(k, eta, omega, f_ref_hz: float = REFERENCE_HZ):
    """The causal law with a loss factor η at every frequency (Kjartansson's constant-Q model):
    ``k (ω/ω_ref)^(2γ) (1 + iη sign ω)``, tan(πγ) = η, storage stiffness k at ``f_ref_hz`` and growing as
    ω^(2γ) (×1.43 per decade for η = 0.25). JAX, any shape of ``omega``."""
    w = jnp.abs(jnp.asarray(omega, dtype=jnp.float64))
    gamma = math.atan(eta) / math.pi
    return k * (w / (2.0 * math.pi * f_ref_hz)) ** (2.0 * gamma) * (1.0 + 1j * eta * jnp.sign(omega))


def maxwell_fit(eta: float, band_hz: tuple[float, float] = (10.0, 2000.0), f_ref_hz: float = REFERENCE_HZ,
                branches_per_decade: int = BRANCHES_PER_DECADE) -> MaxwellChain:
    """The generalised Maxwell weights closest, over ``band_hz``, to the causal constant loss factor η with
    the storage stiffness k at ``f_ref_hz`` (:func:`constant_q_stiffness`). Below the band the chain tends
    to its static stiffness ``a0 k`` (a pure power law would have none): for η = 0.25 over 20–2000 Hz
    about half the stiffness at 100 Hz, the dynamic-to-static ratio of about 2 that studded pads show.

    Relaxation frequencies log-spaced from half a decade below the band to half a decade above it,
    ``branches_per_decade`` per decade; the weights by non-negative least squares on the real and
    imaginary parts relative to the target's magnitude at log-spaced frequencies in the band. NumPy (a
    constant of a model, computed once); the chain scales with k.

    Examples
    --------
    >>> chain = maxwell_fit(0.25, (20.0, 2000.0))
    >>> len(chain.a), round(chain.max_error, 4), round(chain.a0, 2)
    (9, 0.0012, 0.52)
    """
    lo, hi = (float(f) for f in band_hz)
    if not (eta > 0 and 0 < lo < hi and f_ref_hz > 0):
        raise ValueError(f"maxwell_fit needs eta > 0, 0 < band low < band high and f_ref > 0, got eta={eta}, "
                         f"band={band_hz}, f_ref={f_ref_hz}")
    n = max(2, int(round((math.log10(hi / lo) + 1.0) * branches_per_decade)))
    f_relax = np.geomspace(lo / math.sqrt(10.0), hi * math.sqrt(10.0), n)
    tau = 1.0 / (2.0 * np.pi * f_relax)

    def target(omega):
        return np.asarray(constant_q_stiffness(1.0, eta, omega, f_ref_hz))

    omega = 2.0 * np.pi * np.geomspace(lo, hi, n * _SAMPLES_PER_BRANCH)
    A = _design_matrix(omega, tau) / np.abs(target(omega))[:, None]
    b = target(omega) / np.abs(target(omega))
    x = _nnls(np.concatenate([A.real, A.imag]), np.concatenate([b.real, b.imag]))
    if x[0] <= 0:
        raise ValueError(f"maxwell_fit: the chain for eta={eta} over {lo:g}-{hi:g} Hz has no static stiffness; "
                         "fit a narrower band")
    check = 2.0 * np.pi * np.geomspace(lo, hi, 4 * omega.size)
    err = np.abs(_design_matrix(check, tau) @ x - target(check)) / np.abs(target(check))
    return MaxwellChain(float(x[0]), x[1:], tau, float(eta), (lo, hi), float(f_ref_hz), float(err.max()))


def maxwell_stiffness(chain: MaxwellChain, k, omega):
    """The chain's complex stiffness ``k (a0 + Σ a_i iωτ_i/(1 + iωτ_i))`` at ω rad/s (JAX; any shape of
    ``omega``, ``k`` traceable)."""
    w = jnp.asarray(omega, dtype=jnp.float64)[..., None]
    s = 1j * w * jnp.asarray(chain.tau)
    return k * (chain.a0 + jnp.sum(jnp.asarray(chain.a) * s / (1.0 + s), axis=-1))


def maxwell_elements(name: str, a, b, k, chain: MaxwellChain, direction: str = "z", label: str = "") -> list:
    """The chain as network elements between points ``a`` and ``b``: the spring ``name`` (a0·k) and one
    series spring–damper ``name_m1`` … per branch with a_i > 0 (a_i·k in series with a_i·k·τ_i), every value
    proportional to the stiffness ``k`` (a parameter name, number or :class:`~trackopt.expr.Expr`).

    Examples
    --------
    >>> from trackopt.network import GROUND, at
    >>> parts = maxwell_elements("pad", at("rail"), GROUND, "k_pad", maxwell_fit(0.25, (20.0, 2000.0)))
    >>> parts[0].kind, parts[1].kind, len(parts)
    ('parallel', 'series', 10)
    """
    k = as_expr(k)

    def scaled(factor: float) -> Expr:
        return Expr(k.const * factor, tuple((n, c * factor) for n, c in k.terms))

    out = [spring_damper(name, a, b, k=scaled(chain.a0), direction=direction, label=label)]
    for i, (ai, ti) in enumerate(zip(chain.a, chain.tau), start=1):
        if ai > 0:
            out.append(series_spring_damper(f"{name}_m{i}", a, b, k=scaled(float(ai)), c=scaled(float(ai * ti)),
                                            direction=direction, label=f"{label or name}, Maxwell branch {i}"))
    return out
