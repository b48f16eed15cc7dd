"""Config loading: units, dimension checks and one-line errors naming the file and the path in it."""

import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import yaml

from trackopt.cli import main_wrapper
from trackopt.config import from_dict, load
from trackopt.errors import ConfigError
from trackopt.units import parse_quantity

from conftest import config_path, two_dof as _two_dof

ICE_PARAMS = """
    m_c: 47800 kg
    I_c: 1957888 kg*m^2
    m_b: 3500 kg
    I_b: 1715 kg*m^2
    m_w: 1800 kg
    l_c: 8.6875 m
    l_b: 1.25 m
    k_p: 2.4 MN/m
    c_p: 20 kN*s/m
    c_s: 40 kN*s/m
    k_H: 2 GN/m
"""


def ice_with(extra: str, drop: str = "") -> str:
    params = "\n".join(line for line in ICE_PARAMS.strip("\n").splitlines() if not (drop and line.strip().startswith(drop + ":")))
    return f"vehicle:\n  template: pitch_plane\n  parameters:\n{textwrap.indent(textwrap.dedent(params), '    ')}\n{extra}"


def write(tmp_path, text, name="ice_source.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "text, message",
    [
        # wrong dimension (a mass given for a stiffness)
        (ice_with("    k_s: 40 t\n"), "ice_source.yaml: vehicle.parameters.k_s: expected a stiffness (N/m), got '40 t'"),
        # misspelt key, nearest suggested
        (ice_with("    k_ss: 0.7 MN/m\n"), "ice_source.yaml: vehicle.parameters.k_ss: unknown key 'k_ss' (did you mean 'k_s'?)"),
        # missing required key
        (ice_with("    k_s: 0.7 MN/m\n", drop="m_c"), "ice_source.yaml: vehicle.parameters.m_c: missing required key"),
        # non-numeric value
        (ice_with("    k_s: soft\n"), "ice_source.yaml: vehicle.parameters.k_s: expected a stiffness (N/m), got 'soft'"),
        (ice_with("    k_s: [1, 2]\n"), "ice_source.yaml: vehicle.parameters.k_s: expected a stiffness (N/m), got [1, 2]"),
        # non-positive mass, negative stiffness
        (ice_with("    k_s: 0.7 MN/m\n").replace("m_c: 47800 kg", "m_c: 0 kg"),
         "ice_source.yaml: vehicle.parameters.m_c: expected a positive mass, got 0"),
        (ice_with("    k_s: -0.7 MN/m\n"), "ice_source.yaml: vehicle.parameters.k_s: expected a non-negative stiffness, got -700000"),
        # misspelt top-level and template names
        ("vehicel: {template: one_dof}\n", "ice_source.yaml: vehicel: unknown key 'vehicel' (did you mean 'vehicle'?)"),
        ("vehicle: {template: pitch_plain}\n", "ice_source.yaml: vehicle.template: unknown template 'pitch_plain' (did you mean 'pitch_plane'?)"),
        ("vehicle: {templat: one_dof}\n", "ice_source.yaml: vehicle.templat: unknown key 'templat' (did you mean 'template'?)"),
        ("vehicle: {template: one_dof, parameters: {M: 1 kg, K: 1 N/m}}\nscenario: {speed: {nominal: 120 km/h, mx: 1}}\n",
         "ice_source.yaml: scenario.speed.mx: unknown key 'mx' (did you mean 'max'?)"),
        ("vehicle: {template: one_dof, parameters: {M: 1 kg, K: 1 N/m}}\nscenario: {speed: 30 kg}\n",
         "ice_source.yaml: scenario.speed.nominal: expected a speed (m/s), got '30 kg'"),
        # an element naming an unknown body
        ("""vehicle:
  bodies: {car: {dofs: [z], mass: 40 t}}
  inputs: {track: {}}
  elements: {s: {from: cars, to: track, k: 1 MN/m}}
""", "ice_source.yaml: vehicle.elements.s.from: unknown body, point or input 'cars' (did you mean 'car'?)"),
        # an unknown parameter in an element
        ("""vehicle:
  parameters: {k_sec: 1 MN/m}
  bodies: {car: {dofs: [z], mass: 40 t}}
  inputs: {track: {}}
  elements: {s: {from: car, to: track, k: k_sek}}
""", "ice_source.yaml: vehicle.elements.s.k: unknown parameter 'k_sek' (did you mean 'k_sec'?)"),
        # a body left unsupported (K singular)
        ("""vehicle:
  bodies: {car: {dofs: [z], mass: 40 t}, loose: {dofs: [z], mass: 1 t}}
  inputs: {track: {}}
  elements: {s: {from: car, to: track, k: 1 MN/m}, d: {from: loose, to: ground, type: damper, c: 1 kN*s/m}}
""", "ice_source.yaml: vehicle: body 'loose' is not supported: K is singular (free motion in loose.z)"),
        # invalid YAML
        ("vehicle: [unclosed\n", "ice_source.yaml: line"),
    ],
)
def test_bad_input_gives_one_line_error_and_exit_code_2(tmp_path, capsys, text, message):
    from trackopt import analyze

    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load(path)
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)
    assert main_wrapper(analyze.main, [str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


@pytest.mark.slow
def test_cli_bad_input_exits_2_without_traceback(tmp_path):
    path = write(tmp_path, ice_with("    k_s: 40 t\n"))
    proc = subprocess.run([sys.executable, "-m", "trackopt.analyze", str(path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "error: ice_source.yaml: vehicle.parameters.k_s: expected a stiffness (N/m), got '40 t'"
    assert "Traceback" not in proc.stderr


def test_missing_file_exits_2(tmp_path, capsys):
    from trackopt import analyze

    assert main_wrapper(analyze.main, [str(tmp_path / "nope.yaml")]) == 2
    assert "nope.yaml: cannot read config" in capsys.readouterr().err


@pytest.mark.parametrize("text, kind, si", [
    ("40 t", "mass", 40e3), ("1500 kN/m", "stiffness", 1.5e6), ("50 kN*s/m", "damping", 5e4),
    ("120 km/h", "speed", 120 / 3.6), ("1.957e6 kg*m^2", "inertia", 1.957e6), (2.5, "length", 2.5),
    ("2 MN*m/rad", "rotational_stiffness", 2e6), ("20 m", "length", 20.0),
])
def test_quantities_convert_to_si(text, kind, si):
    assert parse_quantity(text, kind) == pytest.approx(si, rel=1e-15)


def test_scenario_bands(wagon):
    """Paper wagon: 20 m rail joints, 40–120 km/h: harmonic k sweeps [2πk V_min/L, 2πk V_max/L]."""
    model = wagon
    bands = model.scenario.bands()
    assert [b.harmonic for b in bands] == [1, 2, 3]
    import math
    assert bands[0].lo_rad_s == pytest.approx(2 * math.pi * (40 / 3.6) / 20)
    assert bands[2].hi_rad_s == pytest.approx(2 * math.pi * 3 * (120 / 3.6) / 20)
    assert model.scenario.speed_nominal_m_s == pytest.approx(120 / 3.6)


def test_literal_values_become_designable_parameters(tmp_path):
    path = write(tmp_path, """vehicle:
  bodies: {car: {dofs: [z], mass: 40 t}}
  inputs: {track: {x: 2 m}}
  elements: {s: {from: car, to: track, k: 1 MN/m, c: 5 kN*s/m}}
""", "net.yaml")
    model = load(path)
    assert model.params == {"car.mass": 40e3, "s.k": 1e6, "s.c": 5e3}
    assert model.specs["s.k"].kind == "stiffness"
    assert float(model.wheel_positions()[0]) == 2.0


# ----- Hz and rad/s keep their 2π -------------------------------------------------------------------------
@pytest.mark.parametrize("text, kind, expected", [
    ("1 Hz", "angular_frequency", 2 * math.pi),
    ("1 kHz", "angular_frequency", 2000 * math.pi),
    ("2 rad/s", "angular_frequency", 2.0),
    ("60 rpm", "angular_frequency", 2 * math.pi),
    ("180 deg/s", "angular_frequency", math.pi),
    ("6.283185307179586 rad/s", "frequency", 1.0),
    ("60 rpm", "frequency", 1.0),
    ("2 turn/s", "frequency", 2.0),
    ("5 Hz", "frequency", 5.0),
    ("5 /s", "frequency", 5.0),
])
def test_frequencies_convert_with_their_two_pi(text, kind, expected):
    from trackopt.units import parse_quantity

    assert parse_quantity(text, kind) == pytest.approx(expected, rel=1e-14)


def test_a_bare_per_second_is_refused_as_an_angular_frequency():
    from trackopt.units import parse_quantity

    with pytest.raises(ConfigError, match="omega: expected an angular frequency \\(rad/s\\): give rad/s"):
        parse_quantity("3 /s", "angular_frequency", "omega")


def test_a_series_spring_damper_with_zero_damping_is_refused():
    """c = 0 leaves the series node without an equation (all roots read 0)."""
    from trackopt.config import from_dict

    cfg = {"vehicle": {"bodies": {"m": {"dofs": ["z"], "mass": 100.0}},
                       "elements": {"a": {"type": "spring", "from": "m", "to": "ground", "k": 1.0e4},
                                    "b": {"type": "series", "from": "m", "to": "ground", "k": 3.0e4, "c": "0 kN*s/m"}}}}
    with pytest.raises(ConfigError, match="vehicle.elements.b.c: a series spring-damper needs c > 0"):
        from_dict(cfg)
    cfg["vehicle"]["elements"]["b"]["c"] = 500.0
    assert from_dict(cfg).n_massless == 1


def test_a_key_given_twice_is_refused_with_its_line(tmp_path):
    """A key given twice is refused: plain YAML keeps the last silently (K_w 1500 → 15 kN/m)."""
    path = tmp_path / "dup.yaml"
    path.write_text("vehicle:\n  template: bogie_car_2dof\n  parameters:\n    M_w: 40 t\n    K_w: 1500 kN/m\n"
                    "    K_w: 15 kN/m\n")
    with pytest.raises(ConfigError, match="dup.yaml: line 6: invalid YAML: duplicate key 'K_w' \\(first given on line 5\\)"):
        load(str(path))


def test_duplicate_load_case_names_are_refused(wagon):
    from trackopt.design import problem

    design = dict(wagon.design, load_cases=[{"name": "laden", "parameters": {"M_w": "40 t"}},
                                            {"name": "laden", "parameters": {"M_w": "20 t"}}])
    with pytest.raises(ConfigError, match="design.load_cases.1.name: duplicate load case name 'laden'"):
        problem(wagon, design)


def test_the_ambiguous_ton_is_refused_and_the_tonne_accepted():
    """'ton' is refused as ambiguous: pint's 'ton' is the US short ton (40 ton = 36.29 t)."""
    assert parse_quantity("40 t", "mass") == 40000.0 and parse_quantity("40 tonne", "mass") == 40000.0
    assert parse_quantity("1 short_ton", "mass") == pytest.approx(907.18474, rel=1e-12)
    with pytest.raises(ConfigError, match="M_w: 'ton' is ambiguous"):
        parse_quantity("40 ton", "mass", "M_w")


def test_a_config_that_is_not_utf8_is_a_one_line_error(tmp_path):
    """A file that is not UTF-8 is a one-line error, not a UnicodeDecodeError traceback."""
    path = tmp_path / "latin1.yaml"
    path.write_bytes("name: Waggon f\xfcr G\xfcter\n".encode("latin-1"))
    with pytest.raises(ConfigError, match="latin1.yaml: cannot read config: not UTF-8 text"):
        load(str(path))


# ----- runaway and hostile input -------------------------------------------------------------------------------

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
    data = yaml.safe_load(open(config_path("ice_source.yaml"), encoding="utf-8"))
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


# ----- count limits --------------------------------------------------------------------------------------------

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


# ----- every frequency-like input keeps its 2π, table-driven over the places that take one ---------------------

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
    from trackopt.inputs import from_spec as parse_input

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


def test_a_nominal_speed_outside_the_operating_band_is_refused():
    with pytest.raises(ConfigError, match=r"scenario.speed.nominal: expected a speed inside the operating band "
                                          r"100-300 km/h, got 400 km/h"):
        from_dict({"vehicle": {"template": "one_dof", "parameters": {"M": 1.0, "K": 1.0}},
                   "scenario": {"speed": {"nominal": "400 km/h", "min": "100 km/h", "max": "300 km/h"}}})


def test_the_repr_of_a_model_and_of_an_analysis_is_one_line(ice):
    from trackopt.analysis import analyze

    text = repr(ice)
    assert "\n" not in text and len(text) < 200 and "10 DOF" in text
    text = repr(analyze(ice))
    assert "\n" not in text and len(text) < 200 and "response at 300 km/h" in text
