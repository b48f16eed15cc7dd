"""The air spring (trackopt.airspring, network.air_spring, pitch_plane ``secondary: air``).

References: the linearised gas laws written out by hand here (δp = n p δV / V for bag and reservoir, a
pipe of resistance R and inertance I between them; F = A_e δp_b + p_g dA_e/dz z), whose dynamic
stiffness is k_a + k_b (k_r + iωc − ω²m)/(k_b + k_r + iωc − ω²m) with k_b = n p A²/V_b, k_r = n p A²/V_r,
c = R A², m = I A², k_a = p_g dA/dz; its limits (bag plus reservoir, bag alone); the loss angle's maximum
found by a dense numerical search; central finite differences for the gradients.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import trackopt  # noqa: F401  (float64)
from trackopt import airspring, modal
from trackopt.config import from_dict
from trackopt.errors import ConfigError

# one air spring of the pitch_plane defaults (a plane element is two of them: twice the area and volumes,
# half the resistance and inertance of two pipes in parallel): Ø 0.56 m effective, 117 kN static load,
# 60 l bag and reservoir, 50 mm x 1 m pipe
PHYS = dict(area=0.25, area_slope=0.05, bag_volume=0.06, reservoir_volume=0.06, resistance=5.6e5,
            inertance=3.4e3, polytropic=1.3, load=117e3)
P_ATM = 101325.0


def _by_hand(area, area_slope, bag_volume, reservoir_volume, resistance, inertance, polytropic, load):
    p_g = load / area
    npa2 = polytropic * (P_ATM + p_g) * area**2
    return p_g * area_slope, npa2 / bag_volume, npa2 / reservoir_volume, resistance * area**2, inertance * area**2


def _closed_form(w, ka, kb, kr, c, m):
    zr = kr + 1j * w * c - w**2 * m
    return ka + kb * zr / (kb + zr)


def _one_mass(**phys):
    """A 24 t mass on the air spring to the ground (hand-written network)."""
    spring = {"type": "air_spring", "from": "m", "to": "ground", **{k: float(v) for k, v in phys.items()}}
    return from_dict({"vehicle": {"bodies": {"m": {"dofs": ["z"], "mass": "24 t"}},
                                  "elements": {"air": spring}}})


def _network_dynamic_stiffness(model, w):
    """Force per displacement of the body from the network's matrices, the internal node condensed."""
    mats = model.matrices(model.params)
    M, C, K = (np.asarray(a) for a in (mats.M, mats.C, mats.K))
    M = M.copy()
    M[0, 0] = 0.0  # the body's own inertia is not part of the spring
    out = []
    for wi in w:
        Z = K + 1j * wi * C - wi**2 * M
        out.append(Z[0, 0] - Z[0, 1:] @ np.linalg.solve(Z[1:, 1:], Z[1:, 0]))
    return np.array(out)


def test_network_air_spring_has_the_dynamic_stiffness_of_the_gas_laws():
    model = _one_mass(**PHYS)
    assert model.dof_names == ("m.z", "air.node") and model.n_massless == 0  # the pipe gas has mass
    w = np.geomspace(0.1, 2000.0, 60)
    expect = _closed_form(w, *_by_hand(**PHYS))
    np.testing.assert_allclose(_network_dynamic_stiffness(model, w), expect, rtol=1e-10)
    co = airspring.air_spring_coefficients(**PHYS)
    np.testing.assert_allclose(np.asarray(airspring.dynamic_stiffness(co, w)), expect, rtol=1e-12)


def test_limits_are_bag_plus_reservoir_and_bag_alone():
    phys = dict(PHYS, inertance=0.0)
    ka, kb, kr, c, m = _by_hand(**phys)
    n, p, A = phys["polytropic"], P_ATM + phys["load"] / phys["area"], phys["area"]
    k0 = ka + n * p * A**2 / (phys["bag_volume"] + phys["reservoir_volume"])
    kinf = ka + n * p * A**2 / phys["bag_volume"]
    K = _closed_form(np.array([1e-5, 1e8]), ka, kb, kr, c, m)
    np.testing.assert_allclose(K.real, [k0, kinf], rtol=1e-8)
    got = airspring.stiffness_limits(airspring.air_spring_coefficients(**phys))
    np.testing.assert_allclose([float(x) for x in got], [k0, kinf], rtol=1e-14)
    # without inertance the node is massless: condensed out like a series spring-damper's
    model = _one_mass(**{k: v for k, v in phys.items() if k != "inertance"})
    assert model.n_massless == 1
    np.testing.assert_allclose(_network_dynamic_stiffness(model, np.array([1e-5, 1e8])).real, [k0, kinf], rtol=1e-7)


def test_loss_angle_peaks_at_the_orifice_corner():
    phys = dict(PHYS, inertance=0.0)
    coef = _by_hand(**phys)
    w = np.geomspace(1.0, 1000.0, 400001)
    K = _closed_form(w, *coef)
    tan_phi = K.imag / K.real
    i = int(np.argmax(tan_phi))
    w_star, t_star = (float(x) for x in airspring.loss_angle_peak(airspring.air_spring_coefficients(**phys)))
    assert w_star == pytest.approx(w[i], rel=2e-5)  # the grid step is 1.7e-5 relative
    assert t_star == pytest.approx(tan_phi[i], rel=1e-8)
    assert 2 * math.pi * 3 < w_star < 2 * math.pi * 8  # the default's corner: 3–8 Hz, inside the ride band


def _ice_air():
    from conftest import config_variant

    raw = config_variant("ice_source.yaml", secondary="air")
    raw["vehicle"]["parameters"].pop("k_s")
    return raw


def _bounce_hz(model, params):
    mats = model.matrices(params)
    lam = np.asarray(modal.complex_eigenvalues(mats.M, mats.C, mats.K, model.n_massless))
    lam = lam[lam.imag > 0]  # the car-body bounce is the slowest oscillating root of the coach (0.7-1 Hz)
    return float(np.min(np.abs(lam.imag))) / (2 * math.pi)


@pytest.mark.slow
def test_levelled_air_springs_keep_the_body_bounce_within_3_percent_tare_to_laden():
    from conftest import config_path

    air = from_dict(_ice_air())
    steel = trackopt.load(config_path("ice_source.yaml"))
    tare, laden = {"m_c": 47.8e3, "I_c": 1957888.0}, {"m_c": 54.2e3, "I_c": 2220033.0}
    f_air = [_bounce_hz(air, air.parameters(c)) for c in (tare, laden)]
    f_steel = [_bounce_hz(steel, steel.parameters(c)) for c in (tare, laden)]
    assert abs(f_air[1] / f_air[0] - 1) < 0.03
    assert f_steel[1] / f_steel[0] < 0.95  # a fixed k_s drops it by ~6 % (√(47.8/54.2) = 0.939)
    assert 0.7 < f_air[0] < 1.0  # a coach's body bounce with the default air springs
    # the air spring's gauge pressure follows the load: 4.7 bar tare under half the 47.8 t body
    el = air.network.element("air_spring_1")
    p_g = float(el.air.coefficients(air.parameters(tare)).p_gauge)
    assert p_g == pytest.approx(47.8e3 * 9.80665 / 2 / 0.5, rel=1e-12)


@pytest.mark.slow
def test_air_spring_parameters_are_design_variables_with_correct_gradients():
    from trackopt.design import problem

    model = from_dict(_ice_air())
    design = {"variables": {"V_res": {"min": "0.02 m^3", "max": "0.5 m^3"},
                            "A_as": {"min": "0.3 m^2", "max": "0.7 m^2"},
                            "R_orifice": {"min": "1e4 Pa*s/m^3", "max": "1e7 Pa*s/m^3"}},
              "objective": [{"type": "wb_rms", "output": {"acceleration": "car"}}],
              "constraints": [{"type": "frequency_window", "mode": "car body bounce", "min": "0.7 Hz"}],
              "frequencies": {"min": "0.3 Hz", "max": "40 Hz", "points": 128}}
    pr = problem(model, design)
    theta = jnp.asarray(pr.baseline_theta)

    def f(t):
        ev = pr.evaluate(t)
        return jnp.concatenate([ev["terms"].ravel(), ev["value"].ravel()])

    jac = np.asarray(jax.jacfwd(f)(theta))
    for j in range(theta.size):
        h = 1e-5 * float(theta[j])
        e = jnp.zeros_like(theta).at[j].set(h)
        fd = (np.asarray(f(theta + e)) - np.asarray(f(theta - e))) / (2 * h)
        np.testing.assert_allclose(jac[:, j], fd, rtol=1e-5, atol=1e-12 * np.abs(fd).max())
    assert np.all(np.abs(jac) > 0)  # every variable moves Wb and the bounce frequency


def test_air_spring_config_errors_name_the_key():
    good = {"type": "air_spring", "from": "m", "to": "ground", **PHYS}
    for bad, msg in [
        ({k: v for k, v in good.items() if k != "bag_volume"}, "vehicle.elements.air.bag_volume: missing required key"),
        (dict(good, k=1.0), "vehicle.elements.air.k: an air spring takes area"),
        (dict(good, area=-0.1), "vehicle.elements.air.area: expected a positive area"),
    ]:
        with pytest.raises(ConfigError, match=msg):
            from_dict({"vehicle": {"bodies": {"m": {"dofs": ["z"], "mass": "24 t"}}, "elements": {"air": bad}}})
    with pytest.raises(ConfigError, match="vehicle.elements.s.area: only a type: air_spring element takes it"):
        from_dict({"vehicle": {"bodies": {"m": {"dofs": ["z"], "mass": "24 t"}},
                               "elements": {"s": {"from": "m", "to": "ground", "k": 1.0, "area": 0.2}}}})


def test_analyze_reports_each_air_spring_pressure_and_stiffness_limits():
    from trackopt.analysis import air_spring_table

    model = from_dict(_ice_air())
    rows = air_spring_table(model, model.params)
    assert [r["name"] for r in rows] == ["air_spring_1", "air_spring_2"]
    p = model.params
    area, v_b, v_r, n = p["A_as"], p["V_bag"], p["V_res"], p["n_poly"]
    p_g = p["m_c"] * 9.80665 / 2 / area
    npa2 = n * (P_ATM + p_g) * area**2
    r = rows[0]
    assert r["p_gauge_bar"] == pytest.approx(p_g / 1e5, rel=1e-12)
    assert r["k_low_n_m"] == pytest.approx(npa2 / (v_b + v_r), rel=1e-12)
    assert r["k_high_n_m"] == pytest.approx(npa2 / v_b, rel=1e-12)
    assert 3.0 < r["loss_peak_hz"] < 8.0 and r["k_low_n_m"] < r["k_at_1hz_n_m"] < r["k_high_n_m"]
