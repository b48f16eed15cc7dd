"""The constraint and objective types a design review imposes (frequency windows, travel envelopes, caps
relative to the baseline, kinetosis), and the trade-off report.

References: the ISO 2631-1:1997 Wf table (Table 3, weighting factors ×1000 at the one-third-octave
frequencies); the damped frequency ω_n√(1 − ζ²) of a single-DOF oscillator and its derivative in C; the
static sag Δm·g/(2k) of the seed wagon's secondary under the laden payload; the quasi-static lateral
offset m_c·a/k of a car body on its secondary lateral spring; MSDV = a_w,rms·√T for a stationary signal.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import trackopt
from trackopt import comfort
from trackopt.config import from_dict
from trackopt.design import problem
from trackopt.errors import ConfigError

# ISO 2631-1:1997 Table 3, Wf (motion sickness): frequency (Hz) → weighting factor × 1000.
WF_TABLE = {0.02: 24.2, 0.025: 37.7, 0.0315: 59.7, 0.04: 97.1, 0.05: 157, 0.063: 267, 0.08: 461, 0.1: 695,
            0.125: 895, 0.16: 1006, 0.2: 992, 0.25: 854, 0.315: 619, 0.4: 384, 0.5: 224, 0.63: 116,
            0.8: 53.0, 1.0: 23.5, 1.25: 9.98, 1.6: 3.77, 2.0: 1.55, 2.5: 0.64, 3.15: 0.25, 4.0: 0.097}


def test_wf_matches_the_iso_2631_1_table_within_one_percent():
    f = np.array(list(WF_TABLE))
    w = np.asarray(comfort.iso_weighting_magnitude(f, "Wf")) * 1000
    # the table rounds to three significant figures (two below 1e-3): 1 % covers its rounding
    np.testing.assert_allclose(w, np.array(list(WF_TABLE.values())), rtol=0.01)


def test_msdv_of_a_stationary_signal_is_rms_times_root_duration():
    assert float(comfort.msdv(0.05, 7200.0)) == pytest.approx(0.05 * math.sqrt(7200.0), rel=1e-15)


# ----- frequency_window on a single-DOF oscillator ------------------------------------------------------
M, K = 2.0, 800.0  # ω_n = 20 rad/s


def _sdof(c):
    return from_dict({"vehicle": {"template": "one_dof", "parameters": {"M": M, "K": K, "C": c}},
                      "design": {"variables": {"C": {"min": "0.1 N*s/m", "max": "200 N*s/m"}},
                                 "objective": [{"type": "parameter", "parameter": "C"}],
                                 "constraints": [{"type": "frequency_window", "mode": "mass.z", "min": "2.5 Hz",
                                                  "max": "4 Hz"}]}})


def _fd_hz(c):
    return math.sqrt(K / M - (c / (2 * M)) ** 2) / (2 * math.pi)


@pytest.mark.slow
def test_frequency_window_uses_the_damped_frequency_and_its_derivative():
    c = 40.0  # ζ = 0.5
    pr = problem(_sdof(c))
    assert pr.constraint_labels == ["mass bounce f_d >= 2.5 Hz", "mass bounce f_d <= 4 Hz"]
    ev = pr.evaluate(jnp.asarray([c]))
    fd = _fd_hz(c)
    np.testing.assert_allclose(np.asarray(ev["value"])[0], [fd, fd], rtol=1e-12)
    np.testing.assert_allclose(np.asarray(ev["g"])[0], [1 - fd / 2.5, fd / 4 - 1], rtol=1e-12)
    # d f_d / dC = −C / (4 M²) / (2π √(K/M − C²/4M²))
    dfd = -c / (4 * M**2) / (2 * math.pi * math.sqrt(K / M - (c / (2 * M)) ** 2))
    grad = np.asarray(jax.jacfwd(lambda t: pr.evaluate(t)["g"][0])(jnp.asarray([c])))[:, 0]
    np.testing.assert_allclose(grad, [-dfd / 2.5, dfd / 4], rtol=1e-8)


def test_an_overdamped_mode_violates_its_window_instead_of_leaving_it():
    c = 1.5 * 2 * math.sqrt(K * M)  # ζ = 1.5: real roots only
    pr = problem(_sdof(c))
    ev = pr.evaluate(jnp.asarray([c]))
    assert np.asarray(ev["value"])[0, 0] == 0.0
    assert np.asarray(ev["g"])[0, 0] == pytest.approx(1.0)  # the lower limit is violated


def test_frequency_window_names_an_unknown_mode():
    with pytest.raises(ConfigError, match="design.constraints.0.mode: unknown mode 'mas'"):
        m = _sdof(4.0)
        problem(m, dict(m.design, constraints=[{"type": "frequency_window", "mode": "mas", "min": "1 Hz"}]))


@pytest.mark.slow
def test_frequency_window_follows_the_car_body_mode_of_the_ice(ice):
    """The ICE's car-body bounce is identified by its energy, not its index: against numpy's eig."""
    from conftest import energy_mode_hz

    pr = problem(ice, dict(ice.design, constraints=[
        {"type": "frequency_window", "mode": ["car body bounce", "car body pitch"], "min": "0.1 Hz"}]))
    ev = pr.evaluate(jnp.asarray(pr.baseline_theta))
    for c, case in enumerate(pr.case_names):
        p = ice.parameters(**{k: float(v[c]) for k, v in pr.params(jnp.asarray(pr.baseline_theta)).items()
                              if k in ("m_c", "I_c")})
        mats = ice.matrices(p)
        expect = energy_mode_hz(mats.M, mats.C, mats.K, (0, 1))  # car.z, car.pitch
        np.testing.assert_allclose(np.asarray(ev["value"])[c], expect, rtol=1e-9)


# ----- travel envelope ------------------------------------------------------------------------------------
def _wagon_design(constraints):
    return {"variables": {"K_w": {"min": "750 kN/m", "max": "3000 kN/m"}},
            "objective": [{"type": "rms", "output": {"travel": "secondary"}}],
            "constraints": constraints,
            "load_cases": [{"name": "tare", "parameters": {"M_w": "20 t"}}, {"name": "laden", "parameters": {"M_w": "40 t"}}],
            "frequencies": {"min": "0.1 Hz", "max": "30 Hz", "points": 512}}


@pytest.mark.slow
def test_travel_envelope_is_sag_from_the_reference_case_plus_k_sigma(wagon):
    pr = problem(wagon, _wagon_design([
        {"type": "travel_envelope", "element": "secondary", "clearance": "0.2 m", "k": 3},
        {"type": "rms_travel", "element": "secondary", "max": "1 m"}]))
    theta = jnp.asarray(pr.baseline_theta)
    ev = {k: np.asarray(v) for k, v in pr.evaluate(theta).items()}
    sigma = ev["value"][:, 1]
    k_w = wagon.params["K_w"]
    # the wagon's secondary K_w carries the whole car body (seed §5): sag Δm g / K_w, tare → laden
    sag = 20000.0 * 9.80665 / k_w
    np.testing.assert_allclose(ev["value"][:, 0], [3 * sigma[0], sag + 3 * sigma[1]], rtol=1e-12)
    np.testing.assert_allclose(ev["g"][:, 0], ev["value"][:, 0] / 0.2 - 1, rtol=1e-12)
    levelled = problem(wagon, _wagon_design([
        {"type": "travel_envelope", "element": "secondary", "clearance": "0.2 m", "levelled": True}]))
    np.testing.assert_allclose(np.asarray(levelled.evaluate(theta)["value"])[:, 0], 3 * sigma, rtol=1e-12)
    # gradient in K_w against central differences
    fun = lambda t: pr.evaluate(t)["g"][:, 0]  # noqa: E731
    h = 1e-6 * float(theta[0])
    fd = (np.asarray(fun(theta + h)) - np.asarray(fun(theta - h))) / (2 * h)
    np.testing.assert_allclose(np.asarray(jax.jacfwd(fun)(theta))[:, 0], fd, rtol=1e-6)


@pytest.mark.slow
def test_travel_envelope_quasi_static_offset_is_m_a_over_k(bogie_comfort):
    """Cant deficiency as 1 m/s² on every body: the secondary lateral spring carries m_c·a."""
    m = bogie_comfort
    pr = problem(m, dict(m.design, constraints=[
        {"type": "travel_envelope", "element": "secondary_lateral", "clearance": "40 mm", "k": 0,
         "lateral_acceleration": "1 m/s^2"}]))
    v = float(np.asarray(pr.evaluate(jnp.asarray(pr.baseline_theta))["value"])[0, 0])
    p = m.params
    mass = float(next(b.mass(p) for b in m.network.bodies if b.name == "car"))
    assert v == pytest.approx(mass * 1.0 / p["k_sy"], rel=1e-9)


def test_a_levelled_envelope_refuses_a_reference(wagon):
    with pytest.raises(ConfigError, match="reference: a levelled element has no static change"):
        problem(wagon, _wagon_design([{"type": "travel_envelope", "element": "secondary", "clearance": "0.2 m",
                                       "levelled": True, "reference": "tare"}]))


def test_travel_envelope_reference_must_be_a_load_case(wagon):
    with pytest.raises(ConfigError, match="reference 'empty' is not a load case"):
        problem(wagon, _wagon_design([{"type": "travel_envelope", "element": "secondary", "clearance": "0.2 m",
                                       "reference": "empty"}]))


# ----- max_ratio ------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_max_ratio_is_relative_to_the_baseline_of_each_case(wagon):
    term = {"type": "wb_rms", "output": {"acceleration": "car"}}
    pr = problem(wagon, _wagon_design([{"type": "max_ratio", "term": term, "max": 1.05}]))
    ref = problem(wagon, dict(_wagon_design([]), objective=[term]))
    base = ref.baseline_terms[:, 0]
    theta = jnp.asarray(pr.baseline_theta)
    ev = {k: np.asarray(v) for k, v in pr.evaluate(theta).items()}
    np.testing.assert_allclose(ev["value"][:, 0], base, rtol=1e-12)
    np.testing.assert_allclose(ev["limit"][:, 0], 1.05 * base, rtol=1e-12)
    np.testing.assert_allclose(ev["g"][:, 0], 1 / 1.05 - 1, rtol=1e-12)
    assert pr.constraint_labels[0] == "Wb-weighted RMS acceleration car z <= 1.05 x baseline [tare]"
    t2 = theta * 1.5
    np.testing.assert_allclose(np.asarray(pr.evaluate(t2)["g"])[:, 0],
                               np.asarray(ref.evaluate(t2)["terms"])[:, 0] / (1.05 * base) - 1, rtol=1e-12)
    fun = lambda t: pr.evaluate(t)["g"][:, 0]  # noqa: E731
    h = 1e-6 * float(theta[0])
    fd = (np.asarray(fun(theta + h)) - np.asarray(fun(theta - h))) / (2 * h)
    np.testing.assert_allclose(np.asarray(jax.jacfwd(fun)(theta))[:, 0], fd, rtol=1e-5)


@pytest.mark.slow
def test_wf_objective_equals_the_response_summary(wagon):
    from trackopt.response import response_summary

    pr = problem(wagon, dict(_wagon_design([]), objective=[{"type": "wf_rms", "output": {"acceleration": "car"}}]))
    p = wagon.parameters(M_w=20000.0)
    s = response_summary(wagon, p, wagon.scenario.speed_nominal_m_s, pr.f_hz)
    assert float(pr.baseline_terms[0, 0]) == pytest.approx(float(s.wf_rms), rel=1e-12)


# ----- periodic forced response -----------------------------------------------------------------------------
@pytest.mark.slow
def test_periodic_response_matches_the_steady_state_of_a_time_simulation(wagon):
    """Fourier series of 20 m cosine dips through the FRF against diffrax over 30 dips (transients gone)."""
    from trackopt.frequency import fourier_coefficients, periodic_response
    from trackopt.outputs import outputs
    from trackopt.profiles import JointDips
    from trackopt.simulation import simulator

    prof = JointDips(20.0, 0.005, 1.0, 0.0)
    V = 25.0
    period = 20.0 / V
    outs = outputs(wagon, [("acceleration", "car"), ("displacement", "bogie")])
    c = fourier_coefficients(prof, 64)
    fr = periodic_response(wagon, outs, wagon.params, V, 20.0, c, n_time=512)
    t_end = 30 * period
    t = t_end - period + np.arange(512) * period / 512  # the last period, on the series' time grid
    run = simulator(wagon, outs)
    y = np.asarray(run(wagon.params, prof, V, np.concatenate([[0.0], t])).y[1:])
    y = y - y.mean(axis=0)  # the series has no mean
    # the grids coincide: y(t) at t = t_end − period + j·period/512 is the series at sample j
    for j in range(y.shape[1]):
        np.testing.assert_allclose(np.asarray(fr.y)[:, j], y[:, j], rtol=0, atol=2e-3 * np.max(np.abs(y[:, j])))
    np.testing.assert_allclose(np.asarray(fr.peak), np.max(np.abs(y), axis=0), rtol=5e-3)


@pytest.mark.slow
def test_periodic_response_term_gradient_matches_finite_differences(wagon):
    design = _wagon_design([])
    design["objective"] = [{"type": "periodic_response", "output": {"acceleration": "car"},
                            "feature": {"excitation": "rail joints", "depth": "5 mm", "length": "1 m"}}]
    pr = problem(wagon, design)
    assert pr.terms[0].label == "periodic peak acceleration car z (rail joints, cosine dips 5 mm x 1 m)"
    theta = jnp.asarray(pr.baseline_theta)
    fun = lambda t: pr.evaluate(t)["terms"][:, 0]  # noqa: E731
    h = 1e-6 * float(theta[0])
    fd = (np.asarray(fun(theta + h)) - np.asarray(fun(theta - h))) / (2 * h)
    np.testing.assert_allclose(np.asarray(jax.jacfwd(fun)(theta))[:, 0], fd, rtol=1e-5)


# ----- the shipped ICE optimum, checked from its result.json -------------------------------------------------
SHIPPED_ICE = "studies/results/ice/result.json"


def _numpy_car_response(model, p, V, f, x):
    """Car-body displacement and acceleration FRF at ``x`` per m of profile, by numpy (wheel delays)."""
    mats = model.matrices(p)
    M, C, K, C_u, K_u = (np.asarray(a) for a in (mats.M, mats.C, mats.K, mats.C_u, mats.K_u))
    xw = np.asarray(model.wheel_positions(p))
    w = 2 * np.pi * f
    Z = K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None]
    U = (K_u[None] + 1j * w[:, None, None] * C_u[None]) @ np.exp(1j * w[:, None] * xw[None, :] / V)[..., None]
    q = np.linalg.solve(Z, U)[..., 0]
    z = q[:, 0] - x * q[:, 1]  # u_z = z_cm − x·pitch (trackopt.network's sign convention)
    return z, -(w**2) * z


@pytest.mark.slow
def test_shipped_ice_optimum_passes_the_design_review(ice):
    """Recomputes, with numpy and closed forms (not the objective's code path), the acceptance figures of
    the optimum that ``python -m trackopt.optimize configs/ice.yaml`` ships in studies/results/ice."""
    import hashlib
    import json

    from conftest import ROOT, config_path, energy_mode_hz
    from trackopt.track import psd_temporal
    from trackopt.units import parse_quantity

    res = json.loads((ROOT / SHIPPED_ICE).read_text())
    digest = hashlib.sha256(open(config_path("ice.yaml"), "rb").read()).hexdigest()
    assert res["config_sha256"] == digest, "configs/ice.yaml changed: rerun the main job and copy out/ice"
    assert res["feasible"]
    sc = ice.scenario
    V = sc.speed_nominal_m_s
    spec = sc.spectrum()
    f = np.geomspace(V / spec.wavelength_max_m, min(V / spec.wavelength_min_m, 80.0), 20000)
    band = f >= 0.1
    for case in ice.design["load_cases"]:
        over = {k: parse_quantity(v, "mass" if k == "m_c" else "inertia", k) for k, v in case["parameters"].items()}
        figures = {}
        for which in ("baseline", "optimized"):
            p = ice.parameters(dict(res[which]["params"], **over))
            mats = ice.matrices(p)
            f_body = energy_mode_hz(mats.M, mats.C, mats.K, (0, 1))
            # primary static deflection of a symmetric coach: each plane primary carries (m_c/4 + m_b/2)·g
            delta_p = (p["m_c"] / 4 + p["m_b"] / 2) * 9.80665 / p["primary_1.k"]
            z0, a0 = _numpy_car_response(ice, p, V, f, 0.0)
            _, a1 = _numpy_car_response(ice, p, V, f, p["l_c"])
            S = np.asarray(psd_temporal(spec, f, V, unit="Hz", sided="one"))
            wb = [np.sqrt(np.trapezoid((np.abs(np.asarray(comfort.iso_weighting(f, "Wb"))) * np.abs(a)) ** 2 * S * band, f))
                  for a in (a0, a1)]
            wf = np.sqrt(np.trapezoid((np.abs(np.asarray(comfort.iso_weighting(f, "Wf"))) * np.abs(a0)) ** 2 * S * band, f))
            ff = np.geomspace(0.05, 200.0, 40000)
            zt, _ = _numpy_car_response(ice, p, V, ff, 0.0)
            figures[which] = dict(f_body=f_body, delta_p=delta_p, wb=wb, wf=wf, peak=np.max(np.abs(zt)))
        b, o = figures["baseline"], figures["optimized"]
        name = case["name"]
        assert min(o["f_body"]) >= 0.7 * (1 - 1e-6), (name, o["f_body"])
        assert o["delta_p"] <= 0.070, (name, o["delta_p"])
        assert o["peak"] <= 1.1 * b["peak"] * (1 + 1e-3), (name, o["peak"], b["peak"])
        assert o["wf"] <= 1.1 * b["wf"] * (1 + 1e-3), (name, o["wf"], b["wf"])
        assert max(o["wb"][0] / b["wb"][0], o["wb"][1] / b["wb"][1]) <= 0.9, (name, o["wb"], b["wb"])


SHIPPED_WAGON = "studies/results/paper_wagon/result.json"


def test_shipped_wagon_optimum_makes_no_ride_index_worse(wagon):
    """The optimum that ``python -m trackopt.optimize configs/paper_wagon.yaml`` ships in
    studies/results/paper_wagon, rechecked with numpy (2-DOF FRF, FRA class 4 PSD, the Wb and Sperling
    formulas of REFERENCES §4) at 40, 80 and 120 km/h separately in each load case: Wb and Sperling no
    worse than the baseline by more than 5 % (issue 13), the body's peak transmissibility lower, its
    damping ratio >= 0.1 and the static deflections M g / K within the config's limits."""
    import hashlib
    import json

    from conftest import ROOT, config_path
    from trackopt.track import psd_temporal
    from trackopt.units import parse_quantity

    res = json.loads((ROOT / SHIPPED_WAGON).read_text())
    digest = hashlib.sha256(open(config_path("paper_wagon.yaml"), "rb").read()).hexdigest()
    assert res["config_sha256"] == digest, "configs/paper_wagon.yaml changed: rerun its optimisation"
    assert res["feasible"]
    spec = wagon.scenario.spectrum()
    g = 9.80665
    for case in wagon.design["load_cases"]:
        M_w = parse_quantity(case["parameters"]["M_w"], "mass", "M_w")
        fig = {}
        for which in ("baseline", "optimized"):
            q = res[which]["params"]
            M = np.diag([M_w, wagon.params["M_b"]])
            K = np.array([[q["K_w"], -q["K_w"]], [-q["K_w"], q["K_w"] + q["K_b"]]])
            C = np.array([[q["D_w"], -q["D_w"]], [-q["D_w"], q["D_w"] + q["D_b"]]])
            rows = []
            for V in (40 / 3.6, 80 / 3.6, 120 / 3.6):
                f = np.geomspace(V / spec.wavelength_max_m, V / spec.wavelength_min_m, 20000)
                w = 2 * np.pi * f
                Z = K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None]
                u = np.stack([np.zeros_like(w), q["K_b"] + 1j * w * q["D_b"]], axis=-1)[..., None]
                a = -(w**2) * np.linalg.solve(Z, u)[:, 0, 0]  # car acceleration per m of track
                S = np.asarray(psd_temporal(spec, f, V, unit="Hz", sided="one"))
                wb = np.sqrt(np.trapezoid(np.abs(np.asarray(comfort.iso_weighting(f, "Wb"))) ** 2 * np.abs(a) ** 2 * S, f))
                fb = f  # Sperling: B(f) of REFERENCES §4 on cm/s^2, from 0.5 Hz (the band rule)
                B2 = 0.588**2 * (1.911 * fb**2 + (0.25 * fb**2) ** 2) / (
                    (1 - 0.277 * fb**2) ** 2 + (1.563 * fb - 0.0368 * fb**3) ** 2)
                wz = np.trapezoid(B2 * np.abs(a) ** 2 * S * 1e4 * (f >= 0.5), f) ** (1 / 6.67)
                rows.append((wb, wz))
            A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
            lam = np.linalg.eigvals(A)
            zeta = -lam.real / np.abs(lam)
            ff = np.geomspace(0.05, 30.0, 40000)
            w = 2 * np.pi * ff
            Z = K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None]
            u = np.stack([np.zeros_like(w), q["K_b"] + 1j * w * q["D_b"]], axis=-1)[..., None]
            peak = np.max(np.abs(np.linalg.solve(Z, u)[:, 0, 0]))
            sag = (M_w * g / q["K_w"], (M_w + wagon.params["M_b"]) * g / q["K_b"])
            fig[which] = dict(rows=np.array(rows), zeta=zeta.min(), peak=peak, sag=sag)
        b, o = fig["baseline"], fig["optimized"]
        name = case["name"]
        assert np.all(o["rows"] <= 1.05 * b["rows"]), (name, o["rows"], b["rows"])
        assert o["peak"] < b["peak"], (name, o["peak"], b["peak"])
        assert o["zeta"] >= 0.1 * (1 - 1e-4), (name, o["zeta"])
        assert o["sag"][0] <= 0.270 * (1 + 1e-6) and o["sag"][1] <= 0.200 * (1 + 1e-6), (name, o["sag"])


@pytest.mark.slow
def test_periodic_term_from_the_shared_solve_equals_the_direct_series(wagon):
    """The problem adds the harmonics to its one FRF solve; the value equals the direct series' peak
    (the smooth maximum overestimates the hard one by at most T·ln N, T = PERIODIC_TEMPERATURE)."""
    from trackopt.design.objectives import PERIODIC_TEMPERATURE
    from trackopt.frequency import fourier_coefficients, periodic_response
    from trackopt.outputs import outputs
    from trackopt.profiles import JointDips

    design = _wagon_design([{"type": "rms_travel", "element": "secondary", "max": "1 m"}])
    design["objective"] = [{"type": "periodic_response", "output": {"acceleration": "car"}, "speed_points": 9,
                            "feature": {"excitation": "rail joints", "depth": "5 mm", "length": "1 m"}}]
    pr = problem(wagon, design)
    term = pr.terms[0]
    value = float(pr.baseline_terms[0, 0])
    L, c = term.extra
    p = wagon.parameters(M_w=20000.0)
    outs = outputs(wagon, [("acceleration", "car")])
    hard = max(float(periodic_response(wagon, outs, p, v, L, np.asarray(c), 256).peak[0]) for v in term.speeds)
    assert hard <= value <= hard * math.exp(PERIODIC_TEMPERATURE * math.log(9 * 256))


@pytest.mark.slow
def test_a_constraint_applies_only_in_its_load_cases(wagon):
    pr = problem(wagon, _wagon_design([
        {"type": "static_deflection", "element": "secondary", "max": "0.1 m", "load_cases": ["laden"]}]))
    ev = {k: np.asarray(v) for k, v in pr.evaluate(jnp.asarray(pr.baseline_theta)).items()}
    assert ev["g"][0, 0] == -1.0  # tare: not applied
    assert ev["g"][1, 0] == pytest.approx(40000 * 9.80665 / wagon.params["K_w"] / 0.1 - 1, rel=1e-12)
    rows = pr.report(pr.baseline_theta)["constraints"]
    assert [r["name"] for r in rows] == ["static deflection secondary [laden]"] and rows[0]["index"] == 1
    with pytest.raises(ConfigError, match="load_cases: 'empty' is not a load case"):
        problem(wagon, _wagon_design([{"type": "stability", "load_cases": ["empty"]}]))


def test_a_baseline_outside_the_bounds_is_reported_as_it_is(wagon):
    """Reliability review M7: the config's design is the baseline (normalisation and report), flagged;
    the optimiser starts from its projection into the bounds."""
    design = _wagon_design([])
    design["variables"] = {"K_w": {"min": "5 MN/m", "max": "20 MN/m"}}
    pr = problem(wagon, design)
    assert pr.baseline_outside == ("K_w",)
    assert float(pr.baseline_theta[0]) == wagon.params["K_w"] and float(pr.start_theta[0]) == 5e6
    ref = problem(wagon, _wagon_design([]))  # bounds around the baseline: the same baseline values
    np.testing.assert_allclose(pr.baseline_terms, ref.baseline_terms, rtol=1e-14)
