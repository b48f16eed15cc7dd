"""Band integrals of sampled integrands: the one quadrature RMS values and comfort indices share."""

from __future__ import annotations

import jax.numpy as jnp

__all__ = ["band_integral"]


def band_integral(f_hz, g, band):
    """∫_{f_lo}^{f_hi} of the piecewise-linear interpolant of samples ``g`` on the ascending grid ``f_hz``.

    The trapezoid rule with the end segments cut at the band edges (exact for the interpolant). ``g`` may
    have leading batch axes; the last axis runs along ``f_hz``. A band beyond the grid is cut to it.

    >>> import jax.numpy as jnp
    >>> float(band_integral(jnp.array([0.0, 1.0, 2.0]), jnp.array([0.0, 1.0, 2.0]), (0.5, 1.5)))
    1.0
    """
    f = jnp.asarray(f_hz, dtype=float)
    g = jnp.asarray(g, dtype=float)
    f_lo, f_hi = band
    f0, f1 = f[..., :-1], f[..., 1:]
    g0, g1 = g[..., :-1], g[..., 1:]
    a = jnp.clip(f0, f_lo, f_hi)
    b = jnp.clip(f1, f_lo, f_hi)
    width = f1 - f0
    width_safe = jnp.where(width > 0, width, 1.0)
    slope = jnp.where(width > 0, (g1 - g0) / width_safe, 0.0)
    ga = g0 + slope * (a - f0)
    gb = g0 + slope * (b - f0)
    return jnp.sum(0.5 * (b - a) * (ga + gb), axis=-1)
