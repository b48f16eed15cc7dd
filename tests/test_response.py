"""One response pipeline: analysis, studies and design objectives give the same number for the same quantity,
and every integral obeys the band rule of trackopt.random_response.

References: the pipeline's own three callers against each other (to 1e-12: they must share the code path,
not merely agree), a numpy trapezoid integral of |H|² S over the input band written out here, and the
bound |Wb| <= 1.06 of the ISO 2631-4 weighting (so an unweighted RMS can never fall below Wb/1.06 over one
band).
"""

from __future__ import annotations

import numpy as np
import pytest

import trackopt
from conftest import config_path
from trackopt import comfort
from trackopt.analysis import analyze
from trackopt.design import problem
from trackopt.response import reported_response, response_summary
from trackopt.study import evaluate_fn
from trackopt.track import psd_temporal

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


@pytest.mark.parametrize("config", ["paper_wagon.yaml", "ice.yaml"])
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
    model = trackopt.load(config_path("ice.yaml"))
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


@pytest.mark.parametrize("config", ["paper_wagon.yaml", "ice.yaml", "bogie_comfort.yaml"])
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
    model = trackopt.load(config_path("ice.yaml"))
    text = analyze(model, f_hz=F_HZ).table()
    assert "wavelengths 0.5–150 m (extrapolated beyond its stated 80 m)" in text
    assert "input band 0.556–166.7 Hz at 300 km/h" in text
