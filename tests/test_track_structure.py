"""Specification of the track under the vehicle in networks: an irregularity between two moving bodies,
the lumped ballasted track (``pitch_plane`` with ``track: ballasted``) and the dipped-joint P2 force.

Independent references: the element kinematics δ = z_wheel − (z_rail + r) written out by hand; Hetényi's
static Winkler-beam stiffness 8EIβ³ (docs/references.md (the track)); central finite differences; the Jenkins et al. (1974)
P2 formula (docs/references.md (the track)), whose derivation (a velocity change 2αV shared by M_u and M_t by momentum, then a
damped quarter period of M_u + M_t on K_t) is the reference for the track force it predicts.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

import trackopt
from trackopt import modal
from trackopt.errors import ConfigError
from trackopt.frequency import track_frf
from trackopt.outputs import outputs
from trackopt.assembly import assemble
from trackopt.expr import param
from trackopt.network import Body, GROUND, Network, TrackInput, at, spring_damper
from trackopt.profiles import JointDips
from trackopt.simulation import simulator, static_wheel_loads
from trackopt.superstructure.continuous import winkler_beta
from trackopt.superstructure.lumped import lumped_track
from trackopt.superstructure.rail import track_parameters

from conftest import CONFIGS

TWO_MASS = """
name: wheel on a lumped track (P2)
vehicle:
  parameters: {M_u: 900 kg, M_t: 245 kg, K_t: 150 MN/m, C_t: 55.4 kN*s/m, k_H: 1.4 GN/m}
  bodies:
    wheel: {dofs: [z], mass: M_u}
    trackmass: {dofs: [z], mass: M_t}
  inputs:
    joint: {x: 0 m}
  elements:
    contact: {from: wheel, to: {body: trackmass, input: joint}, k: k_H}
    track: {from: trackmass, to: ground, k: K_t, c: C_t}
scenario:
  speed: {nominal: 40 m/s}
"""


def _load_text(tmp_path, text, name="model.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return trackopt.load(path)


def _ballasted_ice(tmp_path):
    text = (CONFIGS / "ice_source.yaml").read_text().replace("options: {track: elastic}", "options: {track: ballasted}")
    return _load_text(tmp_path, text, "ice_ballasted.yaml")


# ---------------------------------------------------------------------------------------- kinematics
def test_roughness_between_wheel_and_moving_rail_enters_both_bodies():
    # δ = z_w − (z_r + r): K = k[[1, −1], [−1, 1]], K_u = k[1, −1]ᵀ (by hand)
    net = Network(bodies=(Body("w", ("z",), param("m")), Body("r", ("z",), param("m"))),
                  inputs=(TrackInput("u"),),
                  elements=(spring_damper("contact", at("w"), at("r", input="u"), k="k", c="c"),
                            spring_damper("pad", at("r"), GROUND, k="kp")))
    mats = assemble(net)({"m": 1.0, "k": 5.0, "c": 0.5, "kp": 2.0})
    np.testing.assert_array_equal(np.asarray(mats.K), [[5.0, -5.0], [-5.0, 7.0]])
    np.testing.assert_array_equal(np.asarray(mats.K_u), [[5.0], [-5.0]])
    np.testing.assert_array_equal(np.asarray(mats.C_u), [[0.5], [-0.5]])


def test_config_end_on_a_body_carrying_an_input(tmp_path):
    model = _load_text(tmp_path, TWO_MASS)
    mats = model.matrices(model.params)
    np.testing.assert_allclose(np.asarray(mats.K_u)[:, 0], [1.4e9, -1.4e9])
    # the wheel force on the joint input is the contact force; statically it carries the wheel's weight
    np.testing.assert_allclose(np.asarray(static_wheel_loads(model, model.params)), [900 * 9.80665], rtol=1e-12)


@pytest.mark.parametrize("end, message", [
    ("{body: trackmass, input: nowhere}", "to.input: unknown track input 'nowhere'"),
    ("{body: trackmass, inputs: joint}", "unknown key"),
])
def test_config_refuses_a_bad_carried_input(tmp_path, end, message):
    text = TWO_MASS.replace("{body: trackmass, input: joint}", end)
    with pytest.raises(ConfigError, match=message):
        _load_text(tmp_path, text)


def test_config_refuses_a_carried_input_along_another_direction(tmp_path):
    text = TWO_MASS.replace("joint: {x: 0 m}", "joint: {x: 0 m, direction: y}")
    with pytest.raises(ConfigError, match="acts along y, the element along z"):
        _load_text(tmp_path, text)


def test_two_mass_frf_is_the_closed_form_of_the_hand_derived_equations(tmp_path):
    # M_u z̈_w = −k_H (z_w − z_t − r);  M_t z̈_t = k_H (z_w − z_t − r) − K_t z_t − C_t ż_t  (by hand)
    model = _load_text(tmp_path, TWO_MASS)
    p = model.params
    w = 2 * np.pi * np.array([5.0, 57.0, 300.0, 900.0])
    h = np.asarray(track_frf(model, outputs(model, [("displacement", "wheel"), ("displacement", "trackmass")]),
                             p, 40.0, jnp.asarray(w)))
    for wi, hi in zip(w, h):
        Z = np.array([[p["k_H"] - p["M_u"] * wi**2, -p["k_H"]],
                      [-p["k_H"], p["k_H"] + p["K_t"] + 1j * wi * p["C_t"] - p["M_t"] * wi**2]])
        np.testing.assert_allclose(hi, np.linalg.solve(Z, [p["k_H"], -p["k_H"]]), rtol=1e-10)


# ---------------------------------------------------------------------------------------- lumped track
def test_lumped_track_static_stiffness_is_hetenyi():
    # Winkler beam: w₀ = Pβ/(2k) (Hetényi 1946), so the track stiffness per wheel is 2k/β = 8EIβ³
    p = track_parameters("60E1", "ballasted")
    k = p["k_pad"] * p["k_b"] / (p["k_pad"] + p["k_b"]) / p["d"]
    beta = (k / (4 * p["EI"])) ** 0.25
    lt = lumped_track(p)
    assert float(winkler_beta(p)) == pytest.approx(beta, rel=1e-14)
    assert float(lt["K_t"]) == pytest.approx(8 * p["EI"] * beta**3, rel=1e-12)
    assert float(lt["K_t"]) == pytest.approx(2 * k / beta, rel=1e-12)
    # 60E1 on concrete sleepers: of the order of the 150 MN/m Jenkins et al. used
    assert 100e6 < float(lt["K_t"]) < 250e6
    two = lumped_track(p, rails=2)
    assert float(two["m_rail"]) == pytest.approx(2 * float(lt["m_rail"]))


def test_ballasted_pitch_plane_has_an_unsprung_mode_in_the_p2_range(tmp_path):
    model = _ballasted_ice(tmp_path)
    assert model.network.n_dof == 18
    assert {"rail_1", "sleeper_4"} <= set(model.network.body_names)
    mats = model.matrices(model.params)
    lam = np.asarray(modal.complex_eigenvalues(mats.M, mats.C, mats.K))
    lam = lam[lam.imag > 0]
    f = np.abs(lam) / (2 * np.pi)
    zeta = -lam.real / np.abs(lam)
    p2 = (f > 30) & (f < 100)
    assert p2.sum() == 4  # one per wheelset: the wheelset and track mass on the track stiffness
    # reference: one wheelset on its lumped track, assembled by hand (wheelset on the primary to a fixed
    # bogie, contact k_H to the rail, pad to the sleeper, ballast to the ground), eigenvalues by scipy;
    # the bogies and the car body hardly move at 58 Hz
    p = model.params
    kp, ch, kh = p["primary_1.k"], p["primary_1.c"], p["contact_1.k"]
    kpad, cpad, kb, cb = p["pad_1.k"], p["pad_1.c"], p["ballast_1.k"], p["ballast_1.c"]
    M = np.diag([p["m_w"], p["m_rail"], p["m_sleeper"]])
    K = np.array([[kp + kh, -kh, 0], [-kh, kh + kpad, -kpad], [0, -kpad, kpad + kb]])
    C = np.array([[ch, 0, 0], [0, cpad, -cpad], [0, -cpad, cpad + cb]])
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    ref = scipy.linalg.eigvals(A)
    ref = ref[(ref.imag > 0)][np.argmin(np.abs(ref[ref.imag > 0]))]  # the lowest: the P2 mode
    # (the moving bogie splits each bogie's pair into in- and anti-phase modes 0.4 % apart: 1 % tolerance)
    np.testing.assert_allclose(f[p2], abs(ref) / (2 * np.pi), rtol=1e-2)
    np.testing.assert_allclose(zeta[p2], -ref.real / abs(ref), rtol=1e-2)
    # ballast loss factor 1 at 100 Hz (Thompson 2009), Rayleigh-lumped: a P2 resonance about 16 % damped
    assert np.all((zeta[p2] > 0.1) & (zeta[p2] < 0.3))


@pytest.mark.slow
def test_ballasted_wheel_force_is_a_fraction_of_the_static_load(tmp_path):
    # on low-disturbance track at 300 km/h a few tenths of Q₀ at most; the rigid-track contact model gave 0.86
    from trackopt.response import reported_response, response_summary

    model = _ballasted_ice(tmp_path)
    s = response_summary(model, model.params, 300 / 3.6, np.geomspace(0.1, 200, 400))
    rep = reported_response(model)
    rms = np.asarray(s.rms)
    q0 = np.asarray(static_wheel_loads(model, model.params))
    ratio = rms[2 + len(rep.travel): 2 + len(rep.travel) + 4] / q0
    assert np.all((ratio > 0.05) & (ratio < 0.3)), ratio
    # and the ballast forces are reported after the wheel forces
    assert rep.ground == ("ballast_1", "ballast_2", "ballast_3", "ballast_4")
    assert np.all(np.isfinite(rms[-4:])) and np.all(rms[-4:] > 0)


@pytest.mark.slow
def test_p2_mode_frequency_gradient_matches_finite_differences(tmp_path):
    # the undamped P2-type frequencies (modes 7–10 of 18, one per wheelset) against the ballast stiffness
    model = _ballasted_ice(tmp_path)

    def p2_frequency(kb):
        p = dict(model.params)
        for j in range(1, 5):
            p[f"ballast_{j}.k"] = kb
        mats = model.matrices(p)
        return modal.natural_frequencies(mats.M, mats.K)[6]

    kb = model.params["ballast_1.k"]
    assert 30 < float(p2_frequency(kb)) / (2 * np.pi) < 100
    h = 1e-4 * kb
    fd = (p2_frequency(kb + h) - p2_frequency(kb - h)) / (2 * h)
    assert float(jax.grad(p2_frequency)(kb)) == pytest.approx(float(fd), rel=1e-5)


# ---------------------------------------------------------------------------------------- P2 force
def _jenkins_p2_increment(two_alpha, V, M_u, M_t, K_t, C_t):
    """P2 − P₀ (docs/references.md (the track), Jenkins et al. 1974)."""
    return (two_alpha * V * math.sqrt(M_u / (M_u + M_t)) * (1 - math.pi * C_t / (4 * math.sqrt(K_t * (M_u + M_t))))
            * math.sqrt(K_t * M_u))


@pytest.mark.slow
def test_dipped_joint_p2_force_in_the_time_domain_matches_jenkins(tmp_path):
    model = _load_text(tmp_path, TWO_MASS)
    p = model.params
    V, two_alpha, ramp = 40.0, 0.01, 8.0  # m/s, rad, m: a V-shaped dip, long ramps so the entry transient decays
    dip = JointDips(1000.0, two_alpha / 4 * 2 * ramp, 2 * ramp, first_m=1.0, angular=1.0)  # slope change 4d/ℓ
    t_bottom = (1.0 + ramp) / V
    t = jnp.linspace(0.0, t_bottom + 0.03, 60001)
    run = simulator(model, [("travel", "track")], rtol=1e-10, atol=1e-14, max_steps=1_000_000)
    travel = np.asarray(run(p, dip, V, t).y[:, 0])
    after = np.asarray(t) > t_bottom
    spring_force = -p["K_t"] * travel[after]  # compression of the track spring, N (the force into the track)
    expected = _jenkins_p2_increment(two_alpha, V, p["M_u"], p["M_t"], p["K_t"], p["C_t"])
    assert spring_force.max() == pytest.approx(expected, rel=0.10)
    # the library's formula is the same
    from trackopt.superstructure import p2_force

    assert float(p2_force(two_alpha, V, p["M_u"], p["M_t"], p["K_t"], p["C_t"])) == pytest.approx(expected, rel=1e-14)


# ---------------------------------------------------------------------------------------- receptance coupling
ONE_WHEEL = """
name: one wheel on a contact spring
vehicle:
  parameters: {m_w: 600 kg, k_H: 1.2 GN/m}
  bodies:
    wheel: {dofs: [z], mass: m_w}
  inputs:
    rail: {x: 0 m}
  elements:
    contact: {from: wheel, to: rail, k: k_H}
scenario:
  speed: {nominal: 30 m/s}
"""


@pytest.mark.slow
def test_single_wheel_on_a_rail_is_the_classical_receptance_sum(tmp_path):
    # ΔQ = r/(α_W + α_C + α_R): wheel −1/(mω²), contact 1/k_H, rail α(0, ω) (Thompson 2009, ch. 5)
    from trackopt.superstructure.continuous import receptance
    from trackopt.superstructure.coupling import coupled_track_frf

    model = _load_text(tmp_path, ONE_WHEEL)
    p = model.params
    track = track_parameters("60E1", "ballasted")
    w = 2 * np.pi * np.array([20.0, 80.0, 250.0, 900.0])
    res = coupled_track_frf(model, outputs(model, [("displacement", "wheel")]), p, track, 30.0, jnp.asarray(w),
                            rails=1)
    alpha = np.asarray(receptance(track, jnp.asarray(w)))
    dq = 1.0 / (-1.0 / (p["m_w"] * w**2) + 1.0 / p["k_H"] + alpha)
    np.testing.assert_allclose(np.asarray(res.wheel_force)[:, 0], dq, rtol=1e-10)
    np.testing.assert_allclose(np.asarray(res.rail_displacement)[:, 0], -alpha * dq, rtol=1e-10)
    # the wheel moves with the profile plus the rail, less the contact's compression
    np.testing.assert_allclose(np.asarray(res.y)[:, 0], 1.0 - alpha * dq - dq / p["k_H"], rtol=1e-9)


@pytest.mark.slow
def test_coupled_ice_wheel_loads_match_the_hand_assembled_system_and_stiff_track_limit(tmp_path):
    from trackopt.frequency import output_frf
    from trackopt.superstructure.continuous import receptance
    from trackopt.superstructure.coupling import coupled_track_frf, wheel_load_outputs

    model = trackopt.load(CONFIGS / "ice_source.yaml")
    p, V = model.params, 300 / 3.6
    track = track_parameters("60E1", "ballasted")
    w = jnp.asarray(2 * np.pi * np.array([1.0, 8.0, 60.0, 150.0]))
    wo = wheel_load_outputs(model)
    res = coupled_track_frf(model, wo, p, track, V, w)
    # by hand: u = (I + A H_Q)⁻¹ r, A_ij = α(|x_i − x_j|)/2, ΔQ = H_Q u
    x = np.asarray(model.wheel_positions())
    hq = np.asarray(output_frf(model, wo, p, w))
    for k, wk in enumerate(np.asarray(w)):
        A = np.asarray(receptance(track, wk, jnp.asarray(np.abs(x[:, None] - x[None, :])))) / 2
        u = np.linalg.solve(np.eye(4) + A @ hq[k], np.exp(1j * wk * x / V))
        np.testing.assert_allclose(np.asarray(res.wheel_force)[k], hq[k] @ u, rtol=1e-10)
        np.testing.assert_allclose(np.asarray(res.y)[k], hq[k] @ u, rtol=1e-10)
    # a very stiff track gives the vehicle's own FRF on rigid inputs
    stiff = dict(track, k_pad=1e15, k_b=1e15, EI=1e12)
    rigid = np.asarray(track_frf(model, wo, p, V, w))
    np.testing.assert_allclose(np.asarray(coupled_track_frf(model, wo, p, stiff, V, w).y), rigid, rtol=1e-4)


@pytest.mark.slow
def test_coupled_wheel_load_gradient_matches_finite_differences(tmp_path):
    from trackopt.superstructure.coupling import coupled_track_frf

    model = _load_text(tmp_path, ONE_WHEEL)
    outs = outputs(model, [("displacement", "wheel")])
    w = jnp.asarray(2 * np.pi * np.array([60.0, 120.0]))

    def load(k_pad):
        track = track_parameters("60E1", "ballasted", k_pad=k_pad)
        return jnp.sum(jnp.abs(coupled_track_frf(model, outs, model.params, track, 30.0, w, rails=1).wheel_force))

    k0, h = 200e6, 1e3
    fd = (load(k0 + h) - load(k0 - h)) / (2 * h)
    assert float(jax.grad(load)(k0)) == pytest.approx(float(fd), rel=1e-6)


def test_coupling_refuses_a_model_already_on_a_modelled_track(tmp_path):
    from trackopt.superstructure.coupling import wheel_load_outputs

    with pytest.raises(ValueError, match="already stands on a modelled track"):
        wheel_load_outputs(_load_text(tmp_path, TWO_MASS))


# ---------------------------------------------------------------------------------------- track design
def _track_design_model(tmp_path, design):
    text = (CONFIGS / "track_pads.yaml").read_text()
    return _load_text(tmp_path, text[: text.index("design:")] + design, "track_design.yaml")


def test_a_scaled_parameter_keeps_its_ratio_to_the_variable(tmp_path):
    from trackopt.design import problem

    model = _track_design_model(tmp_path, """design:
  variables:
    k_ballast: {min: 120 MN/m, max: 600 MN/m, scales: c_ballast}
  objective:
    - {type: rms, output: {force: ballast_1}, speed: nominal, band: [4 Hz, 80 Hz]}
""")
    pr = problem(model)
    p = pr.params(jnp.asarray([231e6]))  # half the baseline 462 MN/m: a constant loss factor halves c
    for j in range(1, 5):
        assert float(p[f"ballast_{j}.k"][0]) == pytest.approx(231e6, rel=1e-15)
        assert float(p[f"ballast_{j}.c"][0]) == pytest.approx(554e3 / 2, rel=1e-14)
        assert float(p[f"pad_{j}.c"][0]) == pytest.approx(104e3, rel=1e-15)  # not scaled
    assert pr.params_dict(jnp.asarray([924e6]))["ballast_2.c"] == pytest.approx(2 * 554e3, rel=1e-14)


def test_designed_track_stiffness_relumps_the_rail_and_sleeper_masses(tmp_path):
    """With the pad and ballast springs designed, the lumped masses follow them as the lumping itself does:
    the per-seat stiffnesses behind the designed lumped springs (per_seat), lumped again (lumped_track)
    give the same mass ratios (1/β, here 1.0567 for pads ×0.5 and ballast ×1.3), and the dampers scaled at
    a constant loss factor the lumping's own damper ratios. The reference path never uses the exponent."""
    from trackopt.design import problem
    from trackopt.superstructure import lumped_track, per_seat, track_parameters

    model = _track_design_model(tmp_path, """design:
  variables:
    k_pad: {min: 150 MN/m, max: 2 GN/m, scales: c_pad}
    k_ballast: {min: 120 MN/m, max: 600 MN/m, scales: c_ballast}
  objective:
    - {type: rms, output: {force: ballast_1}, speed: nominal, band: [4 Hz, 80 Hz]}
""")
    pr = problem(model)
    assert pr.relumped == ("m_rail", "m_sleeper")
    tp = track_parameters("60E1", "ballasted")
    theta0 = np.asarray(pr.baseline_theta)
    p0, p1 = pr.params(jnp.asarray(theta0)), pr.params(jnp.asarray(theta0 * [0.5, 1.3]))

    def lumped(p):
        seat = per_seat(p["pad_1.k"][0], p["ballast_1.k"][0], tp, rails=2)
        return lumped_track(dict(tp, k_pad=seat["k_pad"], k_b=seat["k_b"]), rails=2)

    l0, l1 = lumped(p0), lumped(p1)
    for name, lumped_name in (("m_rail", "m_rail"), ("m_sleeper", "m_sleeper"), ("pad_1.c", "c_pad"),
                              ("ballast_1.c", "c_ballast")):
        assert float(p1[name][0] / p0[name][0]) == pytest.approx(float(l1[lumped_name] / l0[lumped_name]), rel=1e-12)
    assert float(p0["m_rail"][0]) == model.params["m_rail"]  # the baseline keeps the config's masses
    assert float(p1["m_rail"][0] / p0["m_rail"][0]) == pytest.approx(1.0567, abs=1e-4)
    assert pr.params_dict(theta0 * [0.5, 1.3])["m_sleeper"] == pytest.approx(float(p1["m_sleeper"][0]), rel=1e-15)
    # a design that sets no track spring leaves the masses alone
    assert problem(_track_design_model(tmp_path, """design:
  variables:
    m_w: {min: 1000 kg, max: 2000 kg}
  objective:
    - {type: rms, output: {force: ballast_1}, speed: nominal, band: [4 Hz, 80 Hz]}
""")).relumped == ()


@pytest.mark.parametrize("scales, message", [
    ("c_nowhere", "scales: unknown parameter 'c_nowhere'"),
    ("k_ballast", "parameter 'ballast_1.k' is already set by variable 'k_ballast'"),
])
def test_a_bad_scaled_parameter_is_refused(tmp_path, scales, message):
    from trackopt.design import problem

    model = _track_design_model(tmp_path, f"""design:
  variables:
    k_ballast: {{min: 120 MN/m, max: 600 MN/m, scales: {scales}}}
  objective:
    - {{type: rms, output: {{force: ballast_1}}, speed: nominal}}
""")
    with pytest.raises(ConfigError, match=message):
        problem(model)


@pytest.mark.slow
def test_rail_settlement_constraint_is_the_static_displacement_under_the_coach(tmp_path):
    # by hand: the wheelset load Q0 on the lumped track (pad and ballast in series) settles the rail by
    # Q0 (1/k_pad + 1/k_ballast); Q0 from the static wheel loads of the same model
    from trackopt.design import problem

    model = _track_design_model(tmp_path, """design:
  variables:
    k_pad: {min: 150 MN/m, max: 2 GN/m}
  objective:
    - {type: rms, output: {force: ballast_1}, speed: max}
  constraints:
    - {type: static_deflection, body: rail_1, max: 1.2 mm}
""")
    pr = problem(model)
    theta = jnp.asarray([923e6])
    value = float(np.asarray(pr.evaluate(theta)["value"])[0, 0])
    q0 = float(np.asarray(static_wheel_loads(model, model.params))[0])
    # the rail also carries its own weight, and the sleeper's loads the ballast
    g = 9.80665
    expected = (q0 + model.params["m_rail"] * g) * (1 / 923e6 + 1 / 462e6) + model.params["m_sleeper"] * g / 462e6
    assert value == pytest.approx(expected, rel=1e-9)
    # the speed keyword "max" is the band's top speed
    assert pr.terms[0].speeds == (model.scenario.speed_max_m_s,)


# ---------------------------------------------------------------------------------------- shipped track optimum
SHIPPED_TRACK = "studies/results/track_pads/result.json"


@pytest.mark.slow
def test_shipped_track_pads_optimum_is_feasible_and_lowers_the_ground_force(tmp_path):
    """Recomputes, with numpy (not the objective's code path), the figures of the optimum that
    ``python -m trackopt.optimize configs/track_pads.yaml`` ships in studies/results/track_pads: the RMS
    force into the ballast under the leading wheelset (4–80 Hz), the rail settlement and σ_Q/Q₀ at 320 km/h."""
    import hashlib
    import json

    from conftest import ROOT
    from trackopt.track import psd_temporal

    res = json.loads((ROOT / SHIPPED_TRACK).read_text())
    config = CONFIGS / "track_pads.yaml"
    assert res["config_sha256"] == hashlib.sha256(config.read_bytes()).hexdigest(), \
        "configs/track_pads.yaml changed: rerun it and copy the output to studies/results/track_pads"
    assert res["feasible"]
    model = trackopt.load(config)
    spec = model.scenario.spectrum()
    g = 9.80665
    names = model.network.dof_names
    i_ws, i_rail, i_sl = (names.index(n) for n in ("wheelset_1.z", "rail_1.z", "sleeper_1.z"))

    def figures(params):
        p = model.parameters(params)
        mats = model.matrices(p)
        M, C, K, C_u, K_u = (np.asarray(a) for a in (mats.M, mats.C, mats.K, mats.C_u, mats.K_u))
        q = np.linalg.solve(K, -g * np.diag(M) * np.array([n.endswith(".z") for n in names]))
        out = {"settlement": -q[i_rail]}
        xw = np.asarray(model.wheel_positions(p))
        for V, key, lo, hi in ((model.scenario.speed_nominal_m_s, "ballast", 4.0, 80.0),
                               (model.scenario.speed_max_m_s, "wheel", 0.0, np.inf)):
            f = np.geomspace(max(V / spec.wavelength_max_m, lo), min(V / spec.wavelength_min_m, hi), 6000)
            w = 2 * np.pi * f
            Z = K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None]
            U = (K_u[None] + 1j * w[:, None, None] * C_u[None]) @ np.exp(1j * w[:, None] * xw[None, :] / V)[..., None]
            x = np.linalg.solve(Z, U)[..., 0]
            if key == "ballast":  # the ballast spring and damper under sleeper 1, to the ground
                h = (p["ballast_1.k"] + 1j * w * p["ballast_1.c"]) * x[:, i_sl]
            else:  # the contact spring: k_H (z_rail + r − z_wheelset), r at wheel 1 = exp(iωx₁/V)
                h = p["contact_1.k"] * (x[:, i_rail] + np.exp(1j * w * xw[0] / V) - x[:, i_ws])
            s = np.abs(h) ** 2 * np.asarray(psd_temporal(spec, f, V))
            out[key] = np.sqrt(np.sum(0.5 * (s[1:] + s[:-1]) * np.diff(f)))
        q0 = p["contact_1.k"] * (q[i_rail] - q[i_ws])  # the static wheelset load, by the contact's compression
        out["ratio"] = out["wheel"] / q0
        return out

    base, opt = figures(res["baseline"]["params"]), figures(res["optimized"]["params"])
    assert opt["settlement"] <= 1.2e-3 * (1 + 1e-6)
    assert opt["ratio"] <= 0.2 * (1 + 1e-3)
    assert opt["ballast"] < 0.8 * base["ballast"]
    assert res["optimized"]["objective_terms"][0]["values"]["nominal"] == pytest.approx(opt["ballast"], rel=2e-2)


def test_per_seat_values_invert_the_lumping_and_give_the_winkler_statics():
    """lumped_track then per_seat returns the per-seat pad and ballast stiffnesses (round trip), and the
    report's rail rows are Hetényi's statics: bending moment P/(4β) = winkler_static's at x = 0, most
    loaded seat force k d w₀ = Pβd/2 (w₀ = Pβ/(2k) the rail deflection), β = (k_ser/(4 EI d))^¼."""
    from trackopt.design.report import lumped_track_rows
    from trackopt.superstructure import lumped_track, per_seat, track_parameters, winkler_static

    tp = track_parameters("60E1", "ballasted")
    for k_pad, k_b in ((200e6, 100e6), (327e6, 23e6), (1000e6, 60e6)):
        q = dict(tp, k_pad=k_pad, k_b=k_b)
        lt = lumped_track(q, rails=2)
        ps = per_seat(lt["k_pad"], lt["k_ballast"], tp, rails=2)
        assert float(ps["k_pad"]) == pytest.approx(k_pad, rel=1e-12)
        assert float(ps["k_b"]) == pytest.approx(k_b, rel=1e-12)
        k = k_pad * k_b / (k_pad + k_b) / tp["d"]
        beta = (k / (4 * tp["EI"])) ** 0.25
        assert float(ps["beta"]) == pytest.approx(beta, rel=1e-12)
        wheelset = 120e3  # N on both rails
        rows = {r[0]: r[3] for r in lumped_track_rows({"pad_1.k": lt["k_pad"], "ballast_1.k": lt["k_ballast"],
                                                       "m_rail": lt["m_rail"], "m_sleeper": lt["m_sleeper"]},
                                                      wheelset, "60E1", "ballasted", 2)}
        assert rows["lumped rail mass under a wheelset"] == float(lt["m_rail"])
        assert rows["lumped sleeper mass under a wheelset"] == float(lt["m_sleeper"])
        statics = winkler_static(q, wheelset / 2, 0.0)
        assert rows["static rail bending moment under a wheel"] * 1e3 == pytest.approx(
            float(statics["bending_moment"]), rel=1e-10)
        seat = k * tp["d"] * float(statics["deflection"])  # the seat under the wheel carries k d w0
        assert rows["most loaded rail seat force / wheel load"] == pytest.approx(seat / (wheelset / 2), rel=1e-10)
        assert rows["track stiffness per rail"] == pytest.approx(
            2 * k / beta / 1e6, rel=1e-10)
