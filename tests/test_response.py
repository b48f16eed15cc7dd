"""One response pipeline: analysis, studies and design objectives give the same number for the same quantity,
and every integral obeys the band rule of trackopt.random_response.

References: the pipeline's own three callers against each other (to 1e-12: they must share the code path,
not merely agree), a numpy trapezoid integral of |H|² S over the input band written out here, and the
bound |Wb| <= 1.06 of the ISO 2631-4 weighting (so an unweighted RMS can never fall below Wb/1.06 over one
band).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.optimize

import trackopt
from trackopt import comfort
from trackopt.analysis import analyze
from trackopt.design import problem
from trackopt.response import reported_response, response_notes, response_summary
from trackopt.study import evaluate_fn
from trackopt.track import psd_temporal

from conftest import config_path, two_dof as _two_dof

GRID = {"min": "0.1 Hz", "max": "80 Hz", "points": 384}
F_HZ = np.geomspace(0.1, 80.0, 384)


def _three_ways(model):
    """(analysis response dict, study row by column name, design raw term values) at the defaults."""
    rep = reported_response(model)
    travel = rep.travel[0]
    an = analyze(model, f_hz=F_HZ).response
    names = [next(n for n in model.specs if model.specs[n].kind == "stiffness")]
    ev = evaluate_fn(model, names, ["peak_transmissibility", "rms", "sperling", "wb"], f_hz=F_HZ)
    row = dict(zip(ev.columns, np.asarray(ev.fn(np.array([model.value(names[0])])))))
    design = {"variables": {names[0]: {"min": model.value(names[0]) / 2, "max": model.value(names[0]) * 2}},
              "objective": [{"type": "rms", "output": {"travel": travel}},
                            {"type": "rms", "output": {"acceleration": rep.body}},
                            {"type": "wb_rms", "output": {"acceleration": rep.body}},
                            {"type": "sperling", "output": {"acceleration": rep.body}}],
              "frequencies": GRID}
    terms = problem(model, design).baseline_terms[0]
    return rep, travel, an, row, terms


@pytest.mark.parametrize("config", ["paper_wagon.yaml", "ice_source.yaml"])
@pytest.mark.slow
def test_analysis_study_and_design_agree_to_1e_12(config):
    model = trackopt.load(config_path(config))
    rep, travel, an, row, terms = _three_ways(model)
    body = rep.body
    pairs = [
        (an["rms_travel_m"][travel], row[f"rms travel {travel} [m]"], terms[0]),
        (an["rms_body_acceleration_m_s2"], row[f"rms acceleration {body} [m/s^2]"], terms[1]),
        (an["wb_rms_m_s2"], row[f"wb_rms {body} [m/s^2]"], terms[2]),
        (an["sperling_wz"], row[f"sperling_wz {body} [-]"], terms[3]),
        (an["peak_transmissibility"], row[f"peak_transmissibility {body} [-]"], None),
    ]
    for a, s, d in pairs:
        assert s == pytest.approx(a, rel=1e-12, abs=0)
        if d is not None:
            assert d == pytest.approx(a, rel=1e-12, abs=0)


@pytest.mark.slow
def test_rms_integrates_the_input_band_of_the_configured_wavelength_range():
    """ICE at 300 km/h on german_low extended to 150 m: the travel RMS is ∫|H|² S over V/150 m … the grid top,
    written out with numpy; the car-body modes (0.75–1.1 Hz) lie inside that band."""
    model = trackopt.load(config_path("ice_source.yaml"))
    spec = model.scenario.spectrum()
    assert (spec.wavelength_min_m, spec.wavelength_max_m) == (0.5, 150.0)
    v = model.scenario.speed_nominal_m_s
    f = np.geomspace(0.05, 80.0, 20001)
    s = response_summary(model, model.params, v, f)
    lo = v / 150.0
    assert 0.55 < lo < 0.56 and lo < 0.75
    keep = (f >= lo)
    h = np.asarray(s.h)
    S = np.asarray(psd_temporal(spec, f, v, unit="Hz", sided="one"))
    travel = np.sqrt(np.trapezoid(np.abs(h[keep, 2]) ** 2 * S[keep], f[keep]))
    assert float(s.rms[2]) == pytest.approx(travel, rel=2e-4)  # the first segment is cut at V/λ_max exactly
    np.testing.assert_allclose(np.asarray(s.band_hz), [lo, 80.0], rtol=1e-14)


@pytest.mark.parametrize("config", ["paper_wagon.yaml", "ice_source.yaml", "bogie_comfort.yaml"])
@pytest.mark.slow
def test_unweighted_rms_is_never_below_the_weighted_over_one_band(config):
    model = trackopt.load(config_path(config))
    r = analyze(model).response
    w = r["weighting"]
    bound = float(np.max(np.asarray(comfort.iso_weighting_magnitude(np.geomspace(0.05, 200, 4000), w))))
    assert bound < 1.07
    assert r["rms_body_acceleration_m_s2"] >= r[f"{w.lower()}_rms_m_s2"] / bound


@pytest.mark.slow
def test_reports_state_the_band_and_the_extrapolation():
    model = trackopt.load(config_path("ice_source.yaml"))
    text = analyze(model, f_hz=F_HZ).table()
    assert "wavelengths 0.5–150 m (extrapolated beyond its stated 80 m)" in text
    assert "input band 0.556–166.7 Hz at 300 km/h" in text


# ----- peaks at the resonances, unbounded and undefined responses ----------------------------------------------

@pytest.mark.slow
def test_a_peak_narrower_than_the_grid_is_found_at_its_resonance():
    # ζ = c/(2√(k m)) = 1/(2√(1e4·4e4)) = 2.5e-5: the half-power width (5e-5 relative) is far below the
    # 0.2 % spacing of the analysis grid, which alone would read 3920.
    model = _two_dof("10 kN/m", "1 N*s/m", "1e12 N/m", "10 kN*s/m")
    zeta = 1.0 / (2.0 * math.sqrt(1e4 * 4e4))
    t = lambda r: -math.sqrt(1 + (2 * zeta * r) ** 2) / math.sqrt((1 - r * r) ** 2 + (2 * zeta * r) ** 2)
    ref = -scipy.optimize.minimize_scalar(t, bounds=(0.999, 1.001), method="bounded",
                                          options={"xatol": 1e-12}).fun
    a = analyze(model)
    assert a.response["peak_transmissibility"] == pytest.approx(ref, rel=1e-4)
    assert a.response["peak_frequency_hz"] == pytest.approx(math.sqrt(1e4 / 4e4) / (2 * math.pi), rel=1e-6)
    assert any("narrower than the frequency grid" in n for n in a.response["notes"])


@pytest.mark.slow
def test_an_undamped_model_has_an_unbounded_peak_and_rms_and_says_so():
    model = _two_dof("1500 kN/m", "0 N*s/m", "2500 kN/m", "0 N*s/m")
    a = analyze(model)
    r = a.response
    assert r["undamped"] and r["stable"]
    assert math.isinf(r["peak_transmissibility"]) and math.isinf(r["rms_body_acceleration_m_s2"])
    assert math.isinf(r["wb_rms_m_s2"]) and math.isinf(r["sperling_wz"])
    assert any(n.startswith("UNDAMPED mode(s) at 0.7565, 3.242 Hz") for n in r["notes"])
    assert "peak transmissibility car bounce / track: unbounded" in a.table()
    json.dumps(a.to_json()["response"], allow_nan=True)  # plain numbers; write_json turns inf into null


@pytest.mark.slow
def test_a_damped_model_keeps_its_grid_values_where_the_grid_resolves_the_peak(wagon):
    f = np.geomspace(0.05, 200.0, 4000)
    s = response_summary(wagon, wagon.params, wagon.scenario.speed_nominal_m_s, f)
    grid_peak = float(np.max(np.abs(np.asarray(s.h)[:, 0])))
    # ζ ≈ 0.2–0.3 here: the refinement can only add a few 1e-6 to a peak the grid already holds
    assert float(s.peak_transmissibility) == pytest.approx(grid_peak, rel=1e-5)
    assert bool(s.stable) and not bool(s.undamped) and response_notes(s, f) == []


@pytest.mark.slow
def test_an_unstable_operating_point_has_no_rms_or_comfort(bogie_comfort):
    # above the hunting speed (V* ≈ 464 km/h for this bogie) the lateral model has no steady state
    f = np.geomspace(0.05, 200.0, 400)
    s = response_summary(bogie_comfort, bogie_comfort.params, 1050 / 3.6, f)
    assert not bool(s.stable)
    assert math.isnan(float(s.peak_transmissibility)) and np.all(np.isnan(np.asarray(s.rms)))
    assert math.isnan(float(s.comfort_rms)) and math.isnan(float(s.sperling))
    assert response_notes(s, f)[0].startswith("UNSTABLE at this speed")
