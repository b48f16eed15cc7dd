"""Specification of trackopt.friction: friction-induced self-excitation found with trackopt.stability.

Independent references: closed-form stability boundaries derived below (eigenvalues of K for the
mode-coupling model, the sign of the linearised damping for the falling characteristic), numpy roots
of the characteristic polynomial, analytic derivatives and central finite differences.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import trackopt  # noqa: F401  (float64)
from trackopt import friction
from trackopt.stability import check, critical_value

MC = friction.MODE_COUPLING
FF = friction.FALLING_FRICTION


def structural(p):
    """k_xx, k_yy + k_c, k_xy of the mode-coupling model, from the spring angles (by hand)."""
    k11 = p["k1"] * math.cos(p["alpha1"]) ** 2 + p["k2"] * math.cos(p["alpha2"]) ** 2
    k22 = p["k1"] * math.sin(p["alpha1"]) ** 2 + p["k2"] * math.sin(p["alpha2"]) ** 2 + p["k_c"]
    kxy = 0.5 * (p["k1"] * math.sin(2 * p["alpha1"]) + p["k2"] * math.sin(2 * p["alpha2"]))
    return k11, k22, kxy


def mu_star_closed_form(p):
    """Critical friction coefficient of the mode-coupling model with M = mI, C = cI.

    K = [[k11, k_xy + μk_c], [k_xy, k22]]; every root solves λ² + (c/m)λ + κ = 0 with κ an eigenvalue of
    K/m: κ = σ ± iτ, σ = (k11+k22)/(2m), τ² = −D/m², D = ((k11−k22)/2)² + k_xy(k_xy + μk_c). λ = iω is a
    root iff ω² = σ and (c/m)ω = ±τ, i.e. τ² = (c/m)²σ:
        ((k11−k22)/2)² + k_xy² + μ k_xy k_c + c²(k11+k22)/(2m) = 0,
    so μ* = −[((k11−k22)/2)² + k_xy² + c²(k11+k22)/(2m)] / (k_xy k_c)  (k_xy < 0: unstable above μ*).
    For c = 0 it is the undamped coalescence D = 0.
    """
    k11, k22, kxy = structural(p)
    return -(((k11 - k22) / 2) ** 2 + kxy**2 + p["c"] ** 2 * (k11 + k22) / (2 * p["m"])) / (kxy * p["k_c"])


def belt_speed_closed_form(p):
    """Critical belt speed of the Stribeck oscillator: c + N μ'(v) = 0 with μ' = −(μs−μk)/v_S e^(−v/v_S)
    gives v* = v_S ln(N (μs − μk)/(c v_S)); steady sliding is unstable below v*, stable above."""
    return p["v_s"] * math.log(p["N"] * (p["mu_s"] - p["mu_k"]) / (p["c"] * p["v_s"]))


def max_real_numpy_roots(M, C, K):
    M, C, K = (np.asarray(a, float) for a in (M, C, K))
    P = [[np.poly1d([M[i, j], C[i, j], K[i, j]]) for j in range(2)] for i in range(2)]
    det = P[0][0] * P[1][1] - P[0][1] * P[1][0]
    return np.max(np.roots(det.coeffs).real)


# ---------------------------------------------------------------------------------------------------
# Mode coupling
# ---------------------------------------------------------------------------------------------------


def test_example_model_has_negative_coupling_stiffness():
    """The example's geometry must give k_xy < 0, the sign for which friction in +x destabilises."""
    assert structural(MC)[2] < 0
    np.testing.assert_allclose(np.asarray(friction.mode_coupling_stiffness(MC)),
                               [[structural(MC)[0], structural(MC)[2]], [structural(MC)[2], structural(MC)[1]]],
                               rtol=1e-12)


@pytest.mark.slow
def test_mode_coupling_critical_mu_matches_closed_form():
    """Undamped (c = 0: coalescence, accurate to ~1e-10 by critical_value's contract) and damped."""
    cs = jnp.asarray([0.0, 10.0, 30.0])
    mu = jax.vmap(lambda c: critical_value(friction.mode_coupling_system, 0.0, 2.0, dict(MC, c=c)))(cs)
    expected = [mu_star_closed_form(dict(MC, c=float(c))) for c in cs]
    np.testing.assert_allclose(np.asarray(mu), expected, rtol=1e-8)


def test_mode_coupling_sides_of_the_boundary_agree_with_numpy_roots():
    mu = mu_star_closed_form(MC)
    for factor, unstable in ((0.99, False), (1.01, True)):
        M, C, K = friction.mode_coupling_system(factor * mu, MC)
        assert (max_real_numpy_roots(M, C, K) > 0) == unstable
        assert bool(check(M, C, K).stable) == (not unstable)


def test_undamped_modes_merge_at_the_flutter_boundary():
    """At c = 0 and μ*, the two frequencies coalesce at ω² = (k11 + k22)/(2m) (double root of D = 0)."""
    p = dict(MC, c=0.0)
    k11, k22, _ = structural(p)
    lam = np.asarray(check(*friction.mode_coupling_system(mu_star_closed_form(p) * (1 - 1e-9), p)).eigenvalues)
    w = np.sort(np.abs(lam.imag[lam.imag > 0]))
    np.testing.assert_allclose(w, math.sqrt((k11 + k22) / (2 * p["m"])), rtol=1e-4)


@pytest.mark.slow
def test_critical_mu_gradient_in_contact_stiffness_and_damping_matches_closed_form():
    p = dict(MC)
    g = jax.grad(lambda q: critical_value(friction.mode_coupling_system, 0.0, 2.0, q))(p)
    for name, h in (("k_c", 1.0), ("c", 1e-4)):
        fd = (mu_star_closed_form(dict(p, **{name: p[name] + h}))
              - mu_star_closed_form(dict(p, **{name: p[name] - h}))) / (2 * h)
        assert float(g[name]) == pytest.approx(fd, rel=1e-6)


# ---------------------------------------------------------------------------------------------------
# Falling friction–velocity characteristic
# ---------------------------------------------------------------------------------------------------


def test_linearised_damping_uses_the_slope_of_the_law():
    """C = c + N μ'(v_b), μ' = −(μs − μk)/v_S exp(−v_b/v_S) by hand."""
    v = 0.3
    _, C, _ = friction.falling_friction_system(v, FF)
    expected = FF["c"] - FF["N"] * (FF["mu_s"] - FF["mu_k"]) / FF["v_s"] * math.exp(-v / FF["v_s"])
    assert float(C[0, 0]) == pytest.approx(expected, rel=1e-12)


@pytest.mark.slow
def test_falling_friction_critical_belt_speed_matches_closed_form():
    v = critical_value(friction.falling_friction_system, 0.01, 5.0, FF)
    assert float(v) == pytest.approx(belt_speed_closed_form(FF), rel=1e-8)
    assert not bool(check(*friction.falling_friction_system(0.9 * float(v), FF)).stable)
    assert bool(check(*friction.falling_friction_system(1.1 * float(v), FF)).stable)


@pytest.mark.slow
def test_critical_belt_speed_gradient_in_damping_matches_closed_form():
    """dv*/dc = −v_S/c from the closed form."""
    g = jax.grad(lambda q: critical_value(friction.falling_friction_system, 0.01, 5.0, q))(dict(FF))
    assert float(g["c"]) == pytest.approx(-FF["v_s"] / FF["c"], rel=1e-7)


def test_linear_falling_law_critical_normal_force_is_c_over_slope():
    """μ(v) = μ0 − α v: steady sliding loses stability when N α > c, at N* = c/α, whatever the speed."""
    alpha = 0.2

    def system(N, p):
        return friction.falling_friction_system(1.0, dict(p, N=N), law=lambda v, q: 0.4 - alpha * v)

    N = critical_value(system, 0.1, 100.0, dict(FF))
    assert float(N) == pytest.approx(FF["c"] / alpha, rel=1e-8)
