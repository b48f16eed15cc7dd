"""Smooth aggregates for objectives and constraints: soft maxima and minima, distances to frequency bands.

Pure JAX functions, differentiable everywhere (log-sum-exp instead of max; log-distances instead of
band membership), safe on modes that swap order during an optimisation.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["soft_max", "soft_min", "band_distance", "band_violation"]


def soft_max(x, temperature, axis=-1):
    """Smooth maximum ``T · log Σ exp(x_i / T)`` (log-sum-exp).

    Parameters
    ----------
    x : array
        Values (any unit).
    temperature : float
        ``T`` > 0 in the unit of ``x``: ``max x <= soft_max <= max x + T · ln(count)``; the gradient is
        the softmax weights, so values within a few ``T`` of the maximum share it.
    axis : int or tuple
        Axis reduced.

    Examples
    --------
    >>> import jax.numpy as jnp, trackopt
    >>> from trackopt.aggregates import soft_max
    >>> soft_max(jnp.array([1.0, 2.0, 3.0]), 1.0)
    Array(3.40760596, dtype=float64)
    """
    return temperature * jax.nn.logsumexp(jnp.asarray(x) / temperature, axis=axis)


def soft_min(x, temperature, axis=-1):
    """Smooth minimum ``−T · log Σ exp(−x_i / T)``: ``min x − T · ln(count) <= soft_min <= min x``.

    Invariant under re-ordering of ``x``, so it is safe on modes that swap order during optimisation.
    See :func:`soft_max` for ``temperature``.

    Examples
    --------
    >>> import jax.numpy as jnp, trackopt
    >>> from trackopt.aggregates import soft_min
    >>> soft_min(jnp.array([1.0, 2.0, 3.0]), 1.0)
    Array(0.59239404, dtype=float64)
    """
    return -soft_max(-jnp.asarray(x), temperature, axis=axis)


def _widened_log_edges(bands, margin):
    bands = jnp.asarray(bands, float).reshape(-1, 2)
    return jnp.log(bands[:, 0] * (1.0 - margin)), jnp.log(bands[:, 1] * (1.0 + margin))


def _log_omega(omega):
    omega = jnp.asarray(omega, float)
    return jnp.log(jnp.maximum(omega, jnp.finfo(omega.dtype).tiny))[..., None]


def band_distance(omega, bands, margin=0.0):
    """Signed relative distance of each frequency to the nearest edge of a set of bands.

    Bands ``[lo, hi]`` are widened to ``[lo (1 − margin), hi (1 + margin)]``. The distance to one band
    is ``max(ln(lo_w/ω), ln(ω/hi_w))``: positive outside (≈ relative gap ``(lo_w − ω)/ω`` for small
    gaps), negative inside (minus the log-distance to the nearer edge). The result is the minimum over
    bands (so it is negative when ω lies inside any band).

    Parameters
    ----------
    omega : array (...,)
        Frequencies (any consistent unit, e.g. rad/s); 0 (rigid) is far below every band.
    bands : (m, 2) array
        Band edges ``[lo, hi]`` in the unit of ``omega``, ``0 < lo < hi``.
    margin : float
        Relative widening, e.g. 0.1 for ±10 %.

    Returns
    -------
    array, shape of ``omega``

    Examples
    --------
    >>> import jax.numpy as jnp, trackopt
    >>> from trackopt.aggregates import band_distance
    >>> band_distance(jnp.array([5.0, 10.0]), jnp.array([[8.0, 20.0]]))
    Array([ 0.47000363, -0.22314355], dtype=float64)
    """
    log_lo, log_hi = _widened_log_edges(bands, margin)
    x = _log_omega(omega)
    return jnp.min(jnp.maximum(log_lo - x, x - log_hi), axis=-1)


def band_violation(omega, bands, margin=0.0):
    """Smooth measure of how deep a set of frequencies lies inside forbidden bands.

    For each frequency and widened band ``[lo_w, hi_w]`` (see :func:`band_distance`) with
    ``u = ln(ω/lo_w)``, ``v = ln(hi_w/ω)`` and ``W = u + v = ln(hi_w/lo_w)``, the penetration
    ``p = u v / W`` is positive only inside the band (≈ the log-distance to the nearer edge close to
    an edge, ``W/4`` at the log-centre) and smooth across the band. The violation is
    ``Σ max(p, 0)²`` over frequencies and bands: exactly 0 when every frequency is outside every
    widened band, continuously differentiable, and invariant under re-ordering of ``omega``.

    Parameters
    ----------
    omega : array (...,)
        Frequencies (e.g. rad/s).
    bands : (m, 2) array
        ``[lo, hi]`` edges, same unit, ``0 < lo < hi``.
    margin : float
        Relative widening of each band.

    Returns
    -------
    scalar array
        Dimensionless.

    Examples
    --------
    >>> import jax.numpy as jnp, trackopt
    >>> from trackopt.aggregates import band_violation
    >>> band_violation(jnp.array([10.0, 30.0]), jnp.array([[8.0, 20.0]]))
    Array(0.02849397, dtype=float64)
    """
    log_lo, log_hi = _widened_log_edges(bands, margin)
    x = _log_omega(omega)
    u, v = x - log_lo, log_hi - x
    p = u * v / (log_hi - log_lo)
    inside = (u > 0) & (v > 0)
    return jnp.sum(jnp.where(inside, p, 0.0) ** 2)
