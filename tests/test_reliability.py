"""Silent wrong answers, lost interrupts and runaway input (the reliability review, ../shared/reviews/
reliability.md §8: M1, M6, M8, L8, L9, L10, L12, L16, L17 and the count limits).

References: the peak base-excitation transmissibility of a single-DOF oscillator,
max_r √(1 + (2ζr)²)/√((1 − r²)² + (2ζr)²) (maximised numerically by scipy), for a car on a soft lightly
damped spring above a bogie on a near-rigid primary; an undamped resonance has an unbounded steady-state
response; an operating point with a root in the right half-plane has no steady state.
"""

from __future__ import annotations

import json
import math
import os

import jax.numpy as jnp
import numpy as np
import pytest
import scipy.optimize
import yaml

from conftest import config_path
from trackopt import interrupts
from trackopt.analysis import analyze
from trackopt.config import from_dict, load
from trackopt.design import gradient_summary
from trackopt.design.optimizer import Box, minimize
from trackopt.errors import ConfigError
from trackopt.response import response_notes, response_summary

SCENARIO = yaml.safe_load(open(config_path("paper_wagon.yaml"), encoding="utf-8"))["scenario"]


def _two_dof(k_w, c_w, k_b, c_b):
    """The seed's car (40 t) on a secondary (k_w, c_w) above a bogie (10 t) on a primary (k_b, c_b)."""
    return from_dict({
        "name": "two dof", "scenario": SCENARIO,
        "vehicle": {"bodies": {"car": {"dofs": ["z"], "mass": "40 t"}, "bogie": {"dofs": ["z"], "mass": "10 t"}},
                    "inputs": {"track": {"x": "0 m"}},
                    "elements": {"secondary": {"from": "car", "to": "bogie", "k": k_w, "c": c_w},
                                 "primary": {"from": "bogie", "to": "track", "k": k_b, "c": c_b}}}})


# ----- M8: peaks at the resonances, unbounded and undefined responses ------------------------------------------

@pytest.mark.slow
def test_a_peak_narrower_than_the_grid_is_found_at_its_resonance():
    # ζ = c/(2√(k m)) = 1/(2√(1e4·4e4)) = 2.5e-5: the half-power width (5e-5 relative) is far below the
    # 0.2 % spacing of the analysis grid, which alone read 3920 (the review's M8).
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


# ----- M6, L9: interrupts ---------------------------------------------------------------------------------------

BOX = Box(np.array([0.1]), np.array([10.0]), np.array([True]))


def _fun(t):
    return (t[0] - 2.0) ** 2, jnp.array([t[0] - 1.5])


@pytest.fixture
def clean_interrupts():
    interrupts.reset()
    yield
    interrupts.reset()


def test_an_interrupt_before_the_first_outer_iteration_is_not_a_result(clean_interrupts):
    interrupts.request()  # as if a Ctrl-C had been swallowed during compilation
    with pytest.raises(KeyboardInterrupt):
        minimize(_fun, BOX, np.array([[5.0], [0.2]]))


def test_a_swallowed_interrupt_ends_the_run_as_interrupted_after_the_outer_iteration(clean_interrupts):
    def progress(entry):
        interrupts.request()  # arrives during the first outer iteration and is swallowed

    r = minimize(_fun, BOX, np.array([[5.0], [0.2]]), progress=progress)
    assert r.interrupted and not r.converged
    assert len(r.history) == 1 and r.iterations > 0  # the completed iteration counts
    assert r.objective == pytest.approx(r.history[0]["objective"], rel=1e-12)


@pytest.mark.slow
def test_optimize_cli_reports_an_interrupt_before_the_first_iteration(clean_interrupts, tmp_path, capsys):
    from trackopt import optimize as cli

    interrupts.request()
    rc = cli.main([config_path("paper_wagon.yaml"), "--starts", "1", "--out", str(tmp_path / "o")])
    assert rc == 130
    assert "nothing written" in capsys.readouterr().err
    assert not (tmp_path / "o" / "result.json").exists()


# ----- L16, L8 -----------------------------------------------------------------------------------------------

def test_a_seed_beyond_64_bits_is_a_usage_error(capsys):
    from trackopt import optimize as cli

    with pytest.raises(SystemExit) as exc:
        cli.main([config_path("paper_wagon.yaml"), "--seed", "100000000000000000000000"])
    assert exc.value.code == 2 and "--seed must be a 64-bit integer" in capsys.readouterr().err


def test_gradient_summary_counts_non_finite_and_disagreeing_rows_and_ends_in_a_verdict():
    rows = [{"function": "f", "variable": "k", "analytic": float("nan"), "fd": 1.0, "rel_error": float("nan")},
            {"function": "g", "variable": "k", "analytic": 2.0, "fd": 2.0 + 2e-8, "rel_error": 1e-8}]
    lines, ok = gradient_summary(rows)
    assert not ok and lines[-1] == "FAIL"
    assert lines[0].startswith("1 of 2 rows are not finite (NaN or inf), first: f / k")
    assert "largest relative error of the smooth rows: 1.00e-08" in lines[1]
    lines, ok = gradient_summary(rows[1:])
    assert ok and lines[-1] == "PASS"
    wrong = [{"function": "h", "variable": "c", "analytic": 2.0, "fd": 1.0, "rel_error": 0.5, "verdict": "FAIL"}]
    lines, ok = gradient_summary(rows[1:] + wrong)
    assert not ok and lines[-1] == "FAIL" and lines[0].startswith("1 of 2 compared rows disagree beyond 0.0001")


# ----- L10: a saved set is consistent -------------------------------------------------------------------------

@pytest.mark.slow
def test_a_saved_optimum_replaces_the_older_set_and_clears_what_a_killed_run_left(wagon, tmp_path):
    from trackopt.design import optimize
    from trackopt.design.optimizer import Settings

    out = tmp_path / "o"
    out.mkdir()
    (out / ".tmp-abc123.png").write_bytes(b"")  # left by a run killed while saving
    (out / "old_figure.png").write_bytes(b"old")
    (out / "notes.txt").write_text("mine")
    (out / "result.json").write_text(json.dumps({"files": ["old_figure.png", "result.json", "../escape"]}))
    res = optimize(wagon, starts=1, settings=Settings(outer_iterations=1, inner_iterations=3))
    written = res.save(str(out))
    names = sorted(os.listdir(out))
    assert ".tmp-abc123.png" not in names and "old_figure.png" not in names
    assert "notes.txt" in names  # never a user's file
    listed = json.loads((out / "result.json").read_text())["files"]
    assert sorted(listed) == sorted(os.path.basename(p) for p in written)
    assert written[-1].endswith("result.json")  # the commit mark comes last


# ----- M1, L12, L17: runaway and hostile input ----------------------------------------------------------------

def test_an_alias_bomb_is_refused_before_it_expands(tmp_path):
    levels = ['a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for i in range(1, 9):
        p, q = chr(96 + i), chr(97 + i)
        levels.append(f"{q}: &{q} [" + ", ".join([f"*{p}"] * 9) + "]")
    text = "name: bomb\ndescription:\n" + "".join(f"  {l}\n" for l in levels) + "vehicle:\n  parameters: {M_w: *i}\n"
    path = tmp_path / "bomb.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="aliases .* expand to more than 1,000,000 nodes"):
        load(path)


def test_a_config_larger_than_the_limit_or_an_endless_device_is_refused(tmp_path):
    from trackopt.io import MAX_FILE_BYTES

    path = tmp_path / "big.yaml"
    path.write_text("# x\n" * (MAX_FILE_BYTES // 4 + 1))
    with pytest.raises(ConfigError, match="larger than 4 MiB"):
        load(path)
    if os.path.exists("/dev/zero"):
        with pytest.raises(ConfigError, match="not a regular file"):
            load("/dev/zero")


def test_a_fifo_as_config_or_modal_data_is_refused_without_blocking(tmp_path):
    # open() of a FIFO blocks until a writer comes: only regular files are opened
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    with pytest.raises(ConfigError, match="fifo.yaml: cannot read config: not a regular file"):
        load(fifo)
    data = yaml.safe_load(open(config_path("ice.yaml"), encoding="utf-8"))
    data.pop("design")
    data["vehicle"]["options"] = {"track": "elastic", "body": "flexible"}
    data["vehicle"]["modal_data"] = "fifo.yaml"
    with pytest.raises(ConfigError, match="vehicle.modal_data .fifo.yaml.: cannot read modal data: not a regular"):
        from_dict(data, base_dir=str(tmp_path))


def test_a_file_that_is_not_a_config_is_not_echoed(tmp_path):
    path = tmp_path / "passwd"
    path.write_text("".join(f"user{i}:x:{i}:{i}::/home/user{i}:/bin/sh\n" for i in range(100)))
    with pytest.raises(ConfigError) as exc:
        load(path)
    msg = str(exc.value)
    assert "user99" not in msg and len(msg) < 200 and "\n" not in msg


def test_a_name_with_control_characters_is_refused():
    with pytest.raises(ConfigError, match="name: expected one line of printable text"):
        from_dict({"name": "\x1b]0;TITLE\x07\x1b[2J red\n# heading", "vehicle": {}})


def test_messages_are_one_printable_line_of_bounded_length():
    err = ConfigError("a.b", "got '\x1b[31m" + "x" * 1000 + "\n'")
    assert "\x1b" not in str(err) and "\n" not in str(err) and len(str(err)) <= 300


# ----- count limits -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("key, value, match", [
    ("frequencies", {"min": "0.1 Hz", "max": "30 Hz", "points": 10_000_000}, "at most 100000"),
    ("frequencies", {"min": "0.1 Hz", "max": "30 Hz", "points": 1}, "at least 2 points"),
    ("optimizer", {"starts": 1_000_000}, "at most 4096"),
])
def test_design_counts_that_size_arrays_are_capped(key, value, match):
    raw = yaml.safe_load(open(config_path("paper_wagon.yaml"), encoding="utf-8"))
    raw["design"][key] = value
    from trackopt.design import problem

    with pytest.raises(ConfigError, match=match):
        problem(from_dict(raw))


def test_scenario_harmonics_are_capped():
    raw = yaml.safe_load(open(config_path("paper_wagon.yaml"), encoding="utf-8"))
    raw["scenario"]["excitations"][0]["harmonics"] = 100_000
    with pytest.raises(ConfigError, match="at most 1000 harmonics"):
        from_dict(raw)


def test_an_ill_conditioned_support_is_not_called_singular():
    # 1 N/m under the car above a 1e12 N/m primary: K has no zero eigenvalue, but a ratio of 1e-12
    with pytest.raises(ConfigError, match=r"body 'car' is supported 1\.\de\+12 times softer"):
        _two_dof("1 N/m", "1 N*s/m", "1e12 N/m", "10 kN*s/m")


# ----- every frequency-like input keeps its 2π (H2), table-driven over the places that take one ------------

def _design_grid(raw_frequencies):
    from trackopt.design import problem

    raw = yaml.safe_load(open(config_path("paper_wagon.yaml"), encoding="utf-8"))
    raw["design"]["frequencies"] = raw_frequencies
    return problem(from_dict(raw)).f_hz


def _study_grid(raw_frequencies):
    from trackopt.study.definition import study_from_dict

    return study_from_dict({"study": {
        "config": config_path("paper_wagon.yaml"), "outputs": ["frequencies"], "frequencies": raw_frequencies,
        "design": {"type": "grid", "parameters": {"K_w": {"min": "1 MN/m", "max": "2 MN/m", "points": 2}}}}}).f_hz


def _objective_band(band):
    from trackopt.design import problem

    raw = yaml.safe_load(open(config_path("paper_wagon.yaml"), encoding="utf-8"))
    raw["design"]["objective"] = [{"type": "peak_transmissibility", "output": {"displacement": "car"}, "band": band}]
    return np.asarray(problem(from_dict(raw)).terms[0].band_hz)


def _harmonic_wavelength(field):
    from trackopt.simulate import parse_input

    profile, _ = parse_input(f"harmonic:amplitude=1 mm,{field}", load(config_path("paper_wagon.yaml")), 10.0)
    return np.asarray([profile.wavelength_m])


TWO_PI = 2 * math.pi


@pytest.mark.parametrize("where, in_hz, in_rad_s, expected", [
    ("design.frequencies", {"min": "0.1 Hz", "max": "30 Hz", "points": 16},
     {"min": f"{0.1 * TWO_PI!r} rad/s", "max": f"{30 * TWO_PI!r} rad/s", "points": 16}, np.geomspace(0.1, 30, 16)),
    ("study frequencies", {"min": "0.1 Hz", "max": "30 Hz", "points": 16},
     {"min": f"{0.1 * TWO_PI!r} rad/s", "max": f"{30 * TWO_PI!r} rad/s", "points": 16}, np.geomspace(0.1, 30, 16)),
    ("objective band", ["0.5 Hz", "20 Hz"], [f"{0.5 * TWO_PI!r} rad/s", f"{20 * TWO_PI!r} rad/s"], np.array([0.5, 20.0])),
    ("simulate harmonic", "frequency=1 Hz", f"omega={TWO_PI!r} rad/s", np.array([10.0])),  # L = V/f at 10 m/s
    ("simulate harmonic omega in Hz", "omega=1 Hz", "frequency=1 Hz", np.array([10.0])),
])
def test_every_frequency_input_reads_hz_and_rad_s_alike(where, in_hz, in_rad_s, expected):
    read = {"design.frequencies": _design_grid, "study frequencies": _study_grid,
            "objective band": _objective_band}.get(where, _harmonic_wavelength)
    np.testing.assert_allclose(read(in_hz), expected, rtol=1e-12)
    np.testing.assert_allclose(read(in_rad_s), expected, rtol=1e-12)


@pytest.mark.slow
def test_an_optimum_of_an_undamped_model_says_its_response_is_unbounded():
    from trackopt.design import optimize
    from trackopt.design.optimizer import Settings

    raw = yaml.safe_load(open(config_path("paper_wagon.yaml"), encoding="utf-8"))
    raw["vehicle"]["parameters"].update({"D_w": "0 kN*s/m", "D_b": "0 kN*s/m"})
    raw["design"]["variables"] = {k: v for k, v in raw["design"]["variables"].items() if k.startswith("K")}
    res = optimize(from_dict(raw), starts=1, settings=Settings(outer_iterations=1, inner_iterations=3))
    warnings = res.response_warnings
    assert any(w.startswith("baseline [laden]: UNDAMPED mode(s) at 0.7565, 3.242 Hz") for w in warnings)
    assert any(w.startswith("optimized [tare]: UNDAMPED") for w in warnings)
    table = res.table()
    assert "unbounded" in table and "UNDAMPED" in table
    assert res.to_json()["response_warnings"] == warnings
