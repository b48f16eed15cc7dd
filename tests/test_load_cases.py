"""Load cases of a design problem: what a case may set, and the physical rules its values obey.

References: the static deflection of a spring under a weight, δ = m g / k (hand calculation); the
config's own rules (a stiffness or damping is non-negative, a series element's damping positive, a mass
positive, the vehicle supported), which a load case, a design bound and a config value all obey.
"""

from __future__ import annotations

import math

import pytest
import yaml

from conftest import config_path
from trackopt.config import from_dict
from trackopt.design import problem
from trackopt.errors import ConfigError

G = 9.80665


def _config(name, **changes):
    data = yaml.safe_load(open(config_path(name), encoding="utf-8"))
    for key, value in changes.items():
        data["design"][key] = value
    return data


def _problem(data):
    return problem(from_dict(data, source="case.yaml"))


def test_a_load_case_cannot_fix_a_design_variable():
    # The optimiser sets K_b in every case; an override would be silently replaced by it.
    data = _config("paper_wagon.yaml", load_cases=[{"name": "laden", "parameters": {"M_w": "40 t"}},
                                                   {"name": "stiff primary", "parameters": {"K_b": "5 MN/m"}}])
    with pytest.raises(ConfigError, match=r"design.load_cases.1.parameters.K_b: 'K_b' is set by the design "
                                          r"variable 'K_b' in every load case; a load case can scale it"):
        _problem(data)


def test_a_load_case_cannot_fix_a_member_of_a_designed_group():
    data = _config("ice_source.yaml")
    data["design"]["load_cases"].append({"name": "one spring", "parameters": {"secondary_1.k": "1 MN/m"}})
    with pytest.raises(ConfigError, match="'secondary_1.k' is set by the design variable 'k_s'"):
        _problem(data)


def test_a_load_case_factor_scales_the_designed_value_in_that_case_only():
    # K_b x 2 in the second case: the primary's static deflection M g / K there is half the first case's.
    data = _config("paper_wagon.yaml", load_cases=[{"name": "a", "parameters": {"M_w": "40 t"}},
                                                   {"name": "b", "parameters": {"M_w": "40 t"}, "factors": {"K_b": 2}}],
                   constraints=[{"type": "static_deflection", "element": "primary", "max": "500 mm"}])
    pr = _problem(data)
    rows = {r["name"]: r["value"] for r in pr.report(pr.baseline_theta)["constraints"]}
    k_b = pr.model.value("K_b")
    assert rows["static deflection primary [a]"] == pytest.approx((40e3 + pr.model.value("M_b")) * G / k_b,
                                                                   rel=1e-9)
    assert rows["static deflection primary [b]"] == pytest.approx(rows["static deflection primary [a]"] / 2,
                                                                   rel=1e-12)


def test_a_factor_on_a_group_parameter_scales_every_member():
    # configs/ice_source.yaml's c_s ties both secondary dampers: a failed damper case halves both (the docstring's
    # own example of design/spec.py).
    data = _config("ice_source.yaml")
    data["design"]["load_cases"].append({"name": "one damper failed", "parameters": {"m_c": "54.2 t"},
                                         "factors": {"c_s": 0.5}})
    pr = _problem(data)
    p = pr.params(pr.baseline_theta)
    i = pr.case_names.index("one damper failed")
    for member in pr.model.specs["c_s"].members:
        assert float(p[member][i]) == pytest.approx(0.5 * pr.model.value("c_s"), rel=1e-15)
        assert float(p[member][0]) == pytest.approx(pr.model.value("c_s"), rel=1e-15)


@pytest.mark.parametrize("case, message", [
    ({"parameters": {"k_H": "-2 GN/m"}}, "parameters.k_H: expected a non-negative stiffness, got -2e+09"),
    ({"parameters": {"m_c": "0 t"}}, "parameters.m_c: expected a positive mass"),
    ({"factors": {"k_H": -1}}, "factors.k_H: expected a factor >= 0 and <= 1e+06"),
    ({"factors": {"m_c": 0}}, "factors.m_c: expected a factor > 0"),
    ({"factors": {"k_p": 1e7}}, "factors.k_p: expected a factor >= 0 and <= 1e+06"),
])
def test_load_case_values_obey_the_configs_rules(case, message):
    data = _config("ice_source.yaml")
    data["design"]["load_cases"].append({"name": "bad", **case})
    with pytest.raises(ConfigError, match=message.replace("+", r"\+")):
        _problem(data)


SERIES = {
    "name": "series", "scenario": yaml.safe_load(open(config_path("paper_wagon.yaml"), encoding="utf-8"))["scenario"],
    "vehicle": {"parameters": {"C_s": "20 kN*s/m", "K_s": "1 MN/m"},
                "bodies": {"car": {"dofs": ["z"], "mass": "40 t"}, "bogie": {"dofs": ["z"], "mass": "10 t"}},
                "inputs": {"track": {"x": "0 m"}},
                "elements": {"sec": {"from": "car", "to": "bogie", "k": "1.5 MN/m", "c": "10 kN*s/m"},
                             "sdamper": {"type": "series", "from": "car", "to": "bogie", "k": "K_s", "c": "C_s"},
                             "primary": {"from": "bogie", "to": "track", "k": "2.5 MN/m", "c": "20 kN*s/m"}}},
    "design": {"variables": {"K_s": {"min": "0.5 MN/m", "max": "2 MN/m"}},
               "objective": {"type": "rms", "output": {"acceleration": "car"}},
               "constraints": [{"type": "stability"}]},
}


def test_a_factor_that_takes_a_series_dampers_c_to_zero_is_refused():
    # c = 0 leaves the series element's internal node without an equation (NaN modes, "infeasible")
    data = yaml.safe_load(yaml.safe_dump(SERIES))
    data["design"]["load_cases"] = [{"name": "nominal"}, {"name": "c0", "factors": {"C_s": 0}}]
    with pytest.raises(ConfigError, match="design.load_cases.1: load case 'c0' makes c of element 'sdamper' 0; "
                                          "expected a positive damping"):
        _problem(data)


def test_design_bounds_obey_the_rules_a_study_axis_obeys():
    data = yaml.safe_load(yaml.safe_dump(SERIES))
    data["design"]["variables"] = {"C_s": {"min": "0 kN*s/m", "max": "100 kN*s/m"}}
    with pytest.raises(ConfigError, match="design.variables.C_s.min: 0 makes c of element 'sdamper' 0"):
        _problem(data)


def test_a_load_case_that_leaves_a_body_unsupported_is_refused_with_its_name():
    data = _config("paper_wagon.yaml")
    data["design"]["load_cases"].append({"name": "no primary", "factors": {"K_b": 0}})
    with pytest.raises(ConfigError, match="load case 'no primary': body 'car' is not supported: K is singular"):
        _problem(data)


def test_a_baseline_with_nan_values_is_refused_before_the_optimiser_starts():
    # A free body (allowed) makes the static deflection under gravity undefined: K q = f has no solution.
    data = yaml.safe_load(yaml.safe_dump(SERIES))
    data["vehicle"]["allow_rigid_modes"] = True
    data["vehicle"]["elements"]["primary"] = {"type": "damper", "from": "bogie", "to": "track", "c": "20 kN*s/m"}
    data["design"]["constraints"] = [{"type": "static_deflection", "element": "sec", "max": "100 mm"}]
    pr = _problem(data)
    with pytest.raises(ConfigError, match="case.yaml: design: the baseline design gives NaN for static deflection"):
        pr.check_baseline()


def test_an_undamped_case_reports_its_response_terms_as_unbounded():
    # Without damping the steady-state response at a natural frequency is unbounded; the grid's finite sums
    # must not be reported as the design's comfort figures.
    data = _config("paper_wagon.yaml")
    data["vehicle"]["parameters"].update({"D_w": "0 kN*s/m", "D_b": "0 kN*s/m"})
    data["design"]["variables"] = {k: v for k, v in data["design"]["variables"].items() if k.startswith("K")}
    pr = _problem(data)
    rep = pr.report(pr.baseline_theta)
    wb = next(t for t in rep["objective_terms"] if t["name"].startswith("Wb"))
    assert all(math.isinf(x) for x in wb["values"].values())
    # the joints' first harmonic sweeps 0.56-1.67 Hz over 40-120 km/h, through the car's undamped bounce
    # (0.757 Hz laden, 1.05 Hz tare): at that speed the periodic peak is unbounded too
    periodic = next(t for t in rep["objective_terms"] if t["name"].startswith("periodic"))
    assert all(math.isinf(x) for x in periodic["values"].values())
    capped = [r for r in rep["constraints"] if r["name"].startswith("Wb-weighted")]
    assert capped and all(math.isinf(r["value"]) and not r["satisfied"] for r in capped)
