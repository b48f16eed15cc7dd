"""Air spring: a linear model of the Nishimura / Berg type (bag, reservoir, pipe and orifice).

A bag of effective area ``A_e`` (m²), whose effective area grows by ``dA_e/dz`` (m) per metre of
compression, with the bag volume ``V_b`` and a reservoir ``V_r`` (m³) joined by a pipe: a linearised
orifice resistance ``R`` (Pa·s/m³) and the pipe's gas inertance ``I = ρ L_p / A_p`` (kg/m⁴). The gas is
polytropic with index ``n`` (1 isothermal … 1.4 adiabatic; ≈ 1.3 at ride frequencies). The static load
``W`` (N) the spring carries sets its gauge pressure ``p_g = W / A_e``; with levelling the height, and so
the volumes, stay the same in every load case, and only the pressure follows the load.

Linearisation about the static state (z: compression of the bag; x: the gas volume that has flowed into
the reservoir, divided by A_e; absolute pressure p = p_atm + p_g):

    δp_b = n p / V_b · A_e (z − x),   δp_r = n p / V_r · A_e x,   δp_b − δp_r = A_e (R ẋ + I ẍ),
    F = A_e δp_b + p_g (dA_e/dz) z,

that is, a network of springs and a damper: ``F = k_a z + k_b (z − x)`` with
``k_b (z − x) = k_r x + c ẋ + m ẍ``, where

    k_a = p_g dA_e/dz  (effective-area stiffness),   k_b = n p A_e² / V_b  (bag),
    k_r = n p A_e² / V_r  (reservoir),   c = R A_e²  (orifice),   m = I A_e²  (pipe gas).

The dynamic stiffness is ``K(ω) = k_a + k_b (k_r + iωc − ω²m) / (k_b + k_r + iωc − ω²m)``: at low
frequency the gas flows freely, ``K(0) = k_a + n p A_e² / (V_b + V_r)`` (bag plus reservoir); at high
frequency the orifice closes, ``K(∞) = k_a + k_b`` (the bag alone). Without pipe inertance the loss
angle peaks at ``ω* = (k_b + k_r)/c · √(K(0)/K(∞))`` with ``tan φ* = k_b² / (2 (k_b + k_r) √(K(0) K(∞)))``.

Everything here is a pure JAX function of its arguments (jit-, vmap- and grad-able).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

__all__ = ["P_ATM", "AirSpringCoefficients", "air_spring_coefficients", "dynamic_stiffness",
           "stiffness_limits", "loss_angle_peak"]

#: Atmospheric pressure, Pa (ISO 2533 standard atmosphere at sea level).
P_ATM = 101_325.0


class AirSpringCoefficients(NamedTuple):
    """The network values of a linearised air spring (N/m, N·s/m, kg) and its gauge pressure (Pa)."""

    k_area: object
    k_bag: object
    k_reservoir: object
    c_orifice: object
    m_pipe: object
    p_gauge: object


def air_spring_coefficients(area, area_slope, bag_volume, reservoir_volume, resistance, inertance, polytropic,
                            load, p_atm=P_ATM) -> AirSpringCoefficients:
    """The linear model's coefficients (module docstring) from the physical parameters (SI).

    Examples
    --------
    >>> c = air_spring_coefficients(0.25, 0.0, 0.06, 0.06, 1e6, 0.0, 1.3, 117e3)
    >>> round(float(c.p_gauge) / 1e5, 2), round(float(c.k_bag) / 1e3, 1)     # bar, kN/m
    (4.68, 771.0)
    """
    a = jnp.asarray(area, dtype=float)
    p_g = jnp.asarray(load, dtype=float) / a
    p = p_atm + p_g
    npa2 = polytropic * p * a**2
    return AirSpringCoefficients(p_g * area_slope, npa2 / bag_volume, npa2 / reservoir_volume,
                                 resistance * a**2, inertance * a**2, p_g)


def dynamic_stiffness(coefficients: AirSpringCoefficients, w_rad_s):
    """Complex dynamic stiffness ``K(ω)`` (N/m) of the linear model at angular frequencies ``w`` (rad/s)."""
    k_a, k_b, k_r, c, m, _ = coefficients
    w = jnp.asarray(w_rad_s, dtype=float)
    z_r = k_r + 1j * w * c - w**2 * m
    return k_a + k_b * z_r / (k_b + z_r)


def stiffness_limits(coefficients: AirSpringCoefficients):
    """``(K(0), K(∞))``, N/m: bag plus reservoir, and the bag alone (each with the effective-area term)."""
    k_a, k_b, k_r, _, _, _ = coefficients
    return k_a + k_b * k_r / (k_b + k_r), k_a + k_b


def loss_angle_peak(coefficients: AirSpringCoefficients):
    """``(ω*, tan φ*)`` of the loss angle's peak without pipe inertance (module docstring), rad/s and −."""
    _, k_b, k_r, c, _, _ = coefficients
    k0, kinf = stiffness_limits(coefficients)
    return (k_b + k_r) / c * jnp.sqrt(k0 / kinf), k_b**2 / (2.0 * (k_b + k_r) * jnp.sqrt(k0 * kinf))
