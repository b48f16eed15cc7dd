"""Specification of trackopt.frequency: receptance, base and track FRFs, speed sweeps, random-track response.

Independent references: python-control's frequency_response on the state space of
trackopt.state_space.state_space_input; the paper's 1-DOF closed forms (eqs 2–5) and the 2-DOF bogie–car
equations (eqs 15–16) solved by Cramer's rule by hand; numpy solves of hand-built matrices; Newton's
second law for the whole vehicle; scipy.integrate.quad; central finite differences.
"""

import contextlib
import math

import control
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate

from trackopt import frequency as fr
from trackopt.outputs import Output, outputs
from trackopt import sdof
from trackopt import random_response as rr
from trackopt.track import track_spectrum
from trackopt.config import from_dict
from trackopt.state_space import dof_rows, state_space_input
from trackopt.assembly import assemble
from trackopt.expr import param
from trackopt.network import Body, Network, TrackInput, at, series_spring_damper, spring_damper, track
from trackopt.track import psd_temporal, track_spectrum

# The paper's wagon with its secondary damper on rubber mounts (a spring k_m in series with D_w): one
# massless internal node.
SERIES_NET = Network(
    bodies=(Body("car", ("z",), param("M_w")), Body("bogie", ("z",), param("M_b"))),
    inputs=(TrackInput("track"),),
    elements=(
        spring_damper("secondary", at("car"), at("bogie"), k="K_w"),
        series_spring_damper("damper", at("car"), at("bogie"), k="k_m", c="D_w"),
        spring_damper("primary", at("bogie"), track("track"), k="K_b", c="D_b"),
    ),
)
SERIES_PARAMS = {"M_w": 40e3, "M_b": 10e3, "K_w": 1.5e6, "K_b": 2.5e6, "D_w": 50e3, "D_b": 10e3, "k_m": 4e6}

# The frequency grid of each case: the shipped wagon and ICE configs (session fixtures) and SERIES_NET.
CASES = {
    "wagon": np.linspace(0.1, 100.0, 400),
    "ice": np.linspace(0.5, 2 * np.pi * 150.0, 600),
    "series": np.linspace(0.1, 200.0, 400),
}


@pytest.fixture
def case(request):
    """(network, params, ω) of the case named by the (indirect) parameter."""
    name = request.param
    if name == "series":
        return SERIES_NET, SERIES_PARAMS, CASES[name]
    model = request.getfixturevalue(name)
    return model.network, model.params, CASES[name]


def control_frf(net, params, w):
    """(nw, n, m) DOF response per unit input from python-control on state_space.state_space_input."""
    mats = assemble(net)(params)
    n_massless = net.n_massless
    ss = state_space_input(*mats, n_massless=n_massless)
    rows = dof_rows(net.n_dof, n_massless)
    sys = control.ss(np.asarray(ss.A), np.asarray(ss.B), np.asarray(ss.C)[rows], np.asarray(ss.D)[rows])
    return np.moveaxis(np.asarray(control.frequency_response(sys, w).frdata), -1, 0)


def assert_normwise_close(h, ref, rtol):
    """‖H(ω) − H_ref(ω)‖_F <= rtol ‖H_ref(ω)‖_F at every frequency: the normwise relative error of a
    linear solve. Entries that vanish in exact arithmetic (front-bogie pitch under rear-wheel input)
    are round-off noise ~1e-24 in both routes, so an entrywise relative error would compare noise."""
    err = np.linalg.norm(np.asarray(h) - ref, axis=(1, 2))
    scale = np.linalg.norm(ref, axis=(1, 2))
    assert np.all(err <= rtol * scale), float(np.max(err / scale))


def dof_outputs(net):
    """Displacement outputs of every body DOF, in q order."""
    specs = []
    for name in net.dof_names:
        body, _, dof = name.rpartition(".")
        if dof != "node":
            specs.append(Output("displacement", body, direction=dof))
    return outputs(net, specs)


# ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case", list(CASES), indirect=True)
@pytest.mark.slow
def test_base_response_matches_python_control(case):
    """Dense pivoted solve vs python-control on the same state space, 1e-9 normwise relative."""
    net, params, w = case
    mats = assemble(net)(params)
    h = fr.base_response(mats.M, mats.C, mats.K, mats.C_u, mats.K_u, w, M_u=mats.M_u)
    assert_normwise_close(h, control_frf(net, params, w), 1e-9)


@pytest.mark.parametrize("case", list(CASES), indirect=True)
@pytest.mark.slow
def test_model_frf_matches_python_control(case):
    """The structured (sparse) solve behind output_frf vs python-control, body DOFs, 1e-9 normwise."""
    net, params, w = case
    h = fr.output_frf(net, dof_outputs(net), params, w)
    n_body = net.n_dof - net.n_massless
    assert_normwise_close(h, control_frf(net, params, w)[:, :n_body], 1e-9)


def test_receptance_inverts_dynamic_stiffness_with_massless_node():
    """receptance = numpy.linalg.inv(K − ω²M + iωC) for the series model (M has a zero row)."""
    mats = assemble(SERIES_NET)(SERIES_PARAMS)
    w = np.linspace(0.0, 50.0, 101)
    M, C, K = (np.asarray(a) for a in (mats.M, mats.C, mats.K))
    ref = np.linalg.inv(K[None] - w[:, None, None] ** 2 * M + 1j * w[:, None, None] * C)
    np.testing.assert_allclose(np.asarray(fr.receptance(mats.M, mats.C, mats.K, w)), ref, rtol=1e-12, atol=0)


# ----------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def one_dof():
    return from_dict({"vehicle": {"template": "one_dof", "parameters": {"M": 2.0, "K": 800.0, "C": 8.0}}})


def test_sdof_transmissibility_eq5_matches_core(one_dof):
    """Paper eq. 5 and the phase of (Ds + K)/(Ms² + Ds + K) vs base_response of the one_dof model."""
    p = one_dof.params
    wn = float(sdof.sdof_natural_frequency(p["M"], p["K"]))
    zeta = float(sdof.sdof_damping_ratio(p["M"], p["C"], p["K"]))
    assert wn == pytest.approx(20.0, rel=1e-15) and zeta == pytest.approx(0.1, rel=1e-15)
    r = np.linspace(0.0, 4.0, 201)
    mats = one_dof.matrices()
    h = np.asarray(fr.base_response(mats.M, mats.C, mats.K, mats.C_u, mats.K_u, r * wn))[:, 0, 0]
    np.testing.assert_allclose(np.abs(h), sdof.sdof_transmissibility(r, zeta), rtol=1e-13)
    np.testing.assert_allclose(np.angle(h), np.angle(sdof.sdof_base_excitation(r, zeta)), rtol=1e-12, atol=1e-14)


def test_sdof_force_excitation_matches_receptance_and_peaks_at_eq4(one_dof):
    """K·receptance = 1/(1 − r² + 2iDr); d|X/F|/dω = 0 at ω_r = ω_n√(1 − 2D²) (paper eq. 4)."""
    p = one_dof.params
    wn, zeta = 20.0, 0.1
    mats = one_dof.matrices()
    r = np.linspace(0.0, 4.0, 201)
    h = np.asarray(fr.receptance(mats.M, mats.C, mats.K, r * wn))[:, 0, 0]
    np.testing.assert_allclose(p["K"] * h, sdof.sdof_force_excitation(r, zeta), rtol=1e-13)
    slope = jax.grad(lambda w: jnp.abs(fr.receptance(mats.M, mats.C, mats.K, w[None])[0, 0, 0]))
    w_r = sdof.sdof_resonance_frequency(wn, zeta)
    assert abs(float(slope(w_r))) < 1e-12 * float(jnp.abs(fr.receptance(mats.M, mats.C, mats.K, w_r[None])[0, 0, 0]))


def test_sdof_transmitted_force_is_mass_times_acceleration(one_dof):
    """|M ω² X|/(K a_0) = r² × eq. 5: the force on the mass of the one_dof model per unit K a_0."""
    outs = outputs(one_dof, [("acceleration", "mass")])
    r = np.linspace(0.1, 4.0, 40)
    a = np.abs(np.asarray(fr.track_frf(one_dof, outs, one_dof.params, 10.0, 20.0 * r))[:, 0])
    np.testing.assert_allclose(2.0 * a / 800.0, sdof.sdof_transmitted_force(r, 0.1), rtol=1e-13)


def test_wagon_transmissibility_matches_cramer_closed_form(wagon):
    """Paper eqs 15–16 by Cramer's rule: Y_w/Y = (K_w + D_w s)(K_b + D_b s) / Δ,
    Δ = (M_w s² + D_w s + K_w)(M_b s² + (D_b + D_w)s + K_b + K_w) − (K_w + D_w s)²."""
    Mw, Mb, Kw, Kb, Dw, Db = 40e3, 10e3, 1.5e6, 2.5e6, 50e3, 10e3
    w = np.linspace(0.0, 60.0, 601)
    s = 1j * w
    det = (Mw * s**2 + Dw * s + Kw) * (Mb * s**2 + (Db + Dw) * s + Kb + Kw) - (Kw + Dw * s) ** 2
    ref = (Kw + Dw * s) * (Kb + Db * s) / det
    outs = outputs(wagon, [("displacement", "car")])
    h = np.asarray(fr.track_frf(wagon, outs, wagon.params, 33.3, w))[:, 0]
    np.testing.assert_allclose(h, ref, rtol=1e-12)


# ----------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rigid():
    return from_dict({"vehicle": {"template": "pitch_plane", "options": {"track": "rigid"}, "parameters": {
        "m_c": 40e3, "I_c": 2e6, "m_b": 3e3, "I_b": 2e3, "l_c": 9.0, "l_b": 1.25,
        "k_p": 2.4e6, "c_p": 2e4, "k_s": 0.7e6, "c_s": 4e4}}})


@pytest.mark.slow
def test_track_frf_is_sum_of_wheel_frfs_with_delays(rigid):
    """Pitch-plane car on rigid track (6 DOF): H = Σ_i H_i(ω) exp(iω x_i/V), with H_i from numpy solves
    and the outputs built by hand: car bounce, pitch and the floor above the front bogie z − l_c θ."""
    p, V = rigid.params, 50.0
    w = np.linspace(0.2, 120.0, 300)
    mats = {k: np.asarray(v) for k, v in rigid.matrices()._asdict().items()}
    Z = mats["K"][None] - w[:, None, None] ** 2 * mats["M"] + 1j * w[:, None, None] * mats["C"]
    per_wheel = np.linalg.solve(Z, mats["K_u"][None] + 1j * w[:, None, None] * mats["C_u"])  # (nw, 6, 4)
    x = np.array([10.25, 7.75, -7.75, -10.25])  # l_c + l_b, l_c − l_b, ...
    q = np.einsum("wni,wi->wn", per_wheel, np.exp(1j * w[:, None] * x[None] / V))
    ref = np.stack([q[:, 0], q[:, 1], q[:, 0] - 9.0 * q[:, 1]], axis=1)
    outs = outputs(rigid, [("displacement", "car"), Output("displacement", "car", direction="pitch"),
                              ("displacement", "car", 9.0)])
    np.testing.assert_allclose(np.asarray(fr.track_frf(rigid, outs, p, V, w)), ref, rtol=1e-11)


RIGID_BODY_2 = Network(
    bodies=(Body("car", ("z", "pitch"), param("m"), (("pitch", param("I")),)),),
    inputs=(TrackInput("front", x=param("a")), TrackInput("rear", x=-param("a"))),
    elements=(spring_damper("s_front", at("car", "a"), track("front"), k="k", c="c"),
              spring_damper("s_rear", at("car", -param("a")), track("rear"), k="k", c="c")),
)


@pytest.mark.parametrize("j", [0, 1, 2])
def test_bounce_vanishes_where_cos_pi_2a_over_L_is_zero(j):
    """docs/references.md (periodic excitation): a rigid body on wheels at ±a gets bounce input ∝ cos(κa), κ = 2π/L; at
    L = 4a/(2j+1) the bounce transmissibility is 0 at every speed while pitch is not."""
    p = {"m": 40e3, "I": 1.5e6, "a": 8.0, "k": 2e6, "c": 5e4}
    L = 4 * p["a"] / (2 * j + 1)
    outs = outputs(RIGID_BODY_2, [("displacement", "car"), Output("displacement", "car", direction="pitch")])
    amp = np.asarray(fr.speed_sweep(RIGID_BODY_2, outs, p, np.linspace(5.0, 100.0, 50), L))
    assert np.all(amp[:, 0] < 1e-13)
    assert np.all(amp[:, 1] * p["a"] > 1e-3)


@pytest.mark.slow
def test_wheel_forces_equal_vehicle_momentum_balance(ice):
    """Newton's second law for the whole ICE vehicle: Σ_i (load on rail i) = Σ_bodies m (−ω²) Q_z."""
    w = np.linspace(0.5, 600.0, 300)
    V = 80.0
    bodies = [("car", 47800.0), ("bogie_1", 3500.0), ("bogie_2", 3500.0)] + [(f"wheelset_{j}", 1800.0) for j in range(1, 5)]
    outs = outputs(ice, [("wheel_force", f"wheel_{j}") for j in range(1, 5)] + [("displacement", b) for b, _ in bodies])
    y = np.asarray(fr.track_frf(ice, outs, ice.params, V, w))
    inertia = sum(m * (-(w**2)) * y[:, 4 + k] for k, (_, m) in enumerate(bodies))
    np.testing.assert_allclose(y[:, :4].sum(axis=1), inertia, rtol=1e-9)


def test_travel_and_force_follow_element_law(wagon):
    """Wagon: secondary travel = Q_car − Q_bogie; secondary force = (K_w + iω D_w) × travel."""
    w = np.linspace(0.1, 60.0, 200)
    outs = outputs(wagon, [("displacement", "car"), ("displacement", "bogie"), ("travel", "secondary"),
                              ("force", "secondary")])
    y = np.asarray(fr.track_frf(wagon, outs, wagon.params, 30.0, w))
    np.testing.assert_allclose(y[:, 2], y[:, 0] - y[:, 1], rtol=1e-12)
    np.testing.assert_allclose(y[:, 3], (1.5e6 + 1j * w * 50e3) * y[:, 2], rtol=1e-12)


def test_series_spring_force_equals_damper_force():
    """Massless node: k_m (q_car − q_node) = iω D_w (q_node − q_bogie), q from numpy.linalg.solve."""
    w = np.linspace(0.1, 80.0, 200)
    mats = {k: np.asarray(v) for k, v in assemble(SERIES_NET)(SERIES_PARAMS)._asdict().items()}
    Z = mats["K"][None] - w[:, None, None] ** 2 * mats["M"] + 1j * w[:, None, None] * mats["C"]
    q = np.linalg.solve(Z, (mats["K_u"][None] + 1j * w[:, None, None] * mats["C_u"]))[:, :, 0]
    outs = outputs(SERIES_NET, [("force", "damper"), ("travel", "damper")])
    y = np.asarray(fr.track_frf(SERIES_NET, outs, SERIES_PARAMS, 30.0, w))
    # q_car − q_node cancels: the reference itself carries round-off ~ε·k_m|q_car|, so that is the scale.
    scale = 4e6 * np.abs(q[:, 0])
    assert np.all(np.abs(y[:, 0] - 4e6 * (q[:, 0] - q[:, 2])) <= 1e-12 * scale)
    assert np.all(np.abs(y[:, 0] - 1j * w * 50e3 * (q[:, 2] - q[:, 1])) <= 1e-12 * scale)
    np.testing.assert_allclose(y[:, 1], q[:, 0] - q[:, 1], rtol=1e-10)


# ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("harmonic", [1, 2])
def test_resonance_speed_matches_closed_form_peak(harmonic, one_dof):
    """1-DOF on a periodic track of wavelength L: |X/X0| peaks at r* = √(√(1 + 8D²) − 1)/(2D) (from
    d/dr of eq. 5 = 0), i.e. V = L ω_n r* / (2πk) (paper eq. 17 with damping)."""
    L, wn, zeta = 20.0, 20.0, 0.1
    r_star = math.sqrt(math.sqrt(1 + 8 * zeta**2) - 1) / (2 * zeta)
    outs = outputs(one_dof, [("displacement", "mass")])
    (v, a), = fr.resonance_speeds(one_dof, outs, one_dof.params, L, harmonic, (10.0, 100.0), 9001)
    assert v.shape == (1,)
    assert v[0] == pytest.approx(L * wn * r_star / (2 * math.pi * harmonic), rel=1e-6)
    assert a[0] == pytest.approx(float(sdof.sdof_transmissibility(r_star, zeta)), rel=1e-8)


def test_speed_band_margin_is_relative_gap():
    """The paper's wagon: resonance at 14.84 m/s against a 20–33.3 m/s band: margin ln(20/14.84) > 0."""
    m = fr.speed_band_margin(jnp.array([14.84, 25.0]), 20.0, 33.3)
    np.testing.assert_allclose(np.asarray(m), [math.log(20.0 / 14.84), -math.log(25.0 / 20.0)], rtol=1e-14)


# ----------------------------------------------------------------------------------------------------
def wagon_accel_frf(w):
    """Car acceleration per m of track, −ω² × the Cramer closed form of paper eqs 15–16."""
    Mw, Mb, Kw, Kb, Dw, Db = 40e3, 10e3, 1.5e6, 2.5e6, 50e3, 10e3
    s = 1j * w
    det = (Mw * s**2 + Dw * s + Kw) * (Mb * s**2 + (Db + Dw) * s + Kb + Kw) - (Kw + Dw * s) ** 2
    return -(w**2) * (Kw + Dw * s) * (Kb + Db * s) / det


@pytest.mark.slow
def test_response_rms_matches_quad_integral(wagon):
    """σ² = ∫ |H|² S_f df over the FRA 4 band at 30 m/s (1.5–300 m → 0.1–20 Hz) by scipy quad vs the
    trapezoid rule on 20 000 log-spaced points (step 2.7e-4 in ln f: O(h²) error ≈ 1e-8)."""
    V = 30.0
    spec = track_spectrum("fra4")
    lo, hi = V / 300.0, V / 1.5

    def integrand(f):
        return abs(wagon_accel_frf(2 * np.pi * f)) ** 2 * float(psd_temporal(spec, f, V))

    ref, _ = integrate.quad(integrand, lo, hi, points=[4.66 / (2 * np.pi), 20.43 / (2 * np.pi)],
                            limit=400, epsabs=0, epsrel=1e-12)
    outs = outputs(wagon, [("acceleration", "car")])
    f = np.geomspace(lo, hi, 20000)
    rms = rr.response_rms(wagon, outs, wagon.params, V, f, "fra4")
    assert float(rms[0]) ** 2 == pytest.approx(ref, rel=1e-7)


def test_response_psd_is_frf_squared_times_temporal_spectrum(wagon):
    """S_y = |H|² S_f, with H from the Cramer closed form and S_f = S_n(f/V)/V (docs/references.md (track spectra))."""
    V, f = 30.0, np.geomspace(0.1, 20.0, 50)
    spec = track_spectrum("fra4")
    s_n = 2 * np.pi * 0.25 * spec.A_v * 0.8245**2 / ((2 * np.pi * f / V) ** 2 * ((2 * np.pi * f / V) ** 2 + 0.8245**2))
    ref = np.abs(wagon_accel_frf(2 * np.pi * f)) ** 2 * s_n / V
    psd = rr.response_psd(wagon, outputs(wagon, [("acceleration", "car")]), wagon.params, V, f, spec)
    np.testing.assert_allclose(np.asarray(psd)[:, 0], ref, rtol=1e-12)


# ----------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def grid():
    return jnp.linspace(0.5, 40.0, 400)


@pytest.fixture(scope="module")
def wagon_outs(wagon):
    return outputs(wagon, [("acceleration", "car"), ("travel", "secondary"), ("wheel_force", "track")])


def wagon_objective(wagon, outs, grid, kind, k, d):
    p = wagon.parameters(K_w=k, D_w=d)
    if kind == "peak":
        return fr.peak_response(wagon, outs, p, 30.0, grid)[0]
    if kind == "soft_peak":
        return fr.peak_response(wagon, outs, p, 30.0, grid, temperature=0.05)[0]
    return rr.response_rms(wagon, outs, p, 30.0, jnp.geomspace(0.1, 20.0, 2000), "fra4")[2]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["peak", "soft_peak", "rms"])
def test_objective_gradient_matches_central_differences(kind, wagon, wagon_outs, grid):
    """d/dK_w and d/dD_w of the car-acceleration peak (exact and soft) and the wheel-force RMS vs
    central differences with relative step 1e-5 (truncation ~1e-10, round-off ~1e-11 relative)."""
    k, d = 1.5e6, 50e3
    g = jax.grad(lambda k, d: wagon_objective(wagon, wagon_outs, grid, kind, k, d), argnums=(0, 1))(k, d)
    f = lambda k, d: float(wagon_objective(wagon, wagon_outs, grid, kind, k, d))  # noqa: E731
    fd_k = (f(k * (1 + 1e-5), d) - f(k * (1 - 1e-5), d)) / (2e-5 * k)
    fd_d = (f(k, d * (1 + 1e-5)) - f(k, d * (1 - 1e-5))) / (2e-5 * d)
    assert float(g[0]) == pytest.approx(fd_k, rel=1e-6)
    assert float(g[1]) == pytest.approx(fd_d, rel=1e-6)


@pytest.mark.slow
def test_jit_batch_map_equals_python_loop(wagon, wagon_outs, grid):
    """batch_map (chunks of 3 over 7 designs, so with a remainder) under jit = one design at a time."""
    ks = jnp.linspace(0.8e6, 2.0e6, 7)
    ds = jnp.linspace(20e3, 80e3, 7)

    def one(k, d):
        p = wagon.parameters(K_w=k, D_w=d)
        return fr.peak_response(wagon, wagon_outs, p, 30.0, grid)

    batched = jax.jit(lambda ks, ds: fr.batch_map(one, ks, ds, chunk_size=3))(ks, ds)
    loop = np.stack([np.asarray(one(k, d)) for k, d in zip(ks, ds)])
    np.testing.assert_allclose(np.asarray(batched), loop, rtol=1e-13)



@pytest.mark.slow
def test_plain_vmap_over_more_designs_than_a_chunk_equals_one_design_at_a_time(wagon, wagon_outs, grid):
    """A plain jax.vmap of peak_response and of track_frf over 2 chunks + a remainder (the FRF maps itself
    in chunks of FRF_CHUNK under vmap) = each design alone; so do the gradients of a vmapped sum (their
    rule is the unchunked kernel's JVP) and a forward-mode Jacobian."""
    n = 2 * fr.FRF_CHUNK + 5
    ks = jnp.linspace(0.8e6, 2.0e6, n)

    def peak(k):
        return fr.peak_response(wagon, wagon_outs, wagon.parameters(K_w=k), 30.0, grid)[0]

    def frf(k):
        return fr.track_frf(wagon, wagon_outs, wagon.parameters(K_w=k), 30.0, grid)[:, 0]

    picks = [0, 1, fr.FRF_CHUNK, n - 1]
    np.testing.assert_allclose(np.asarray(jax.jit(jax.vmap(peak))(ks))[picks],
                               [float(peak(ks[i])) for i in picks], rtol=1e-13)
    np.testing.assert_allclose(np.asarray(jax.jit(jax.vmap(frf))(ks))[picks],
                               np.stack([np.asarray(frf(ks[i])) for i in picks]), rtol=1e-13, atol=1e-15)
    grads = jax.jit(jax.grad(lambda k: jnp.sum(jax.vmap(peak)(k))))(ks)
    np.testing.assert_allclose(np.asarray(grads)[picks], [float(jax.grad(peak)(ks[i])) for i in picks], rtol=1e-10)
    jac = jax.jit(jax.jacfwd(lambda k: jax.vmap(peak)(k)))(ks[:3])
    np.testing.assert_allclose(np.diag(np.asarray(jac)), [float(jax.grad(peak)(k)) for k in ks[:3]], rtol=1e-10)

@pytest.mark.slow
def test_track_frf_is_differentiable_in_speed(rigid):
    """d|H|/dV of the rigid pitch-plane car vs central differences (speed is a traced scalar)."""
    outs = outputs(rigid, [("displacement", "car", 9.0)])
    w = jnp.array([3.0, 7.0, 12.0])
    f = lambda v: jnp.sum(jnp.abs(fr.track_frf(rigid, outs, rigid.params, v, w)))  # noqa: E731
    v = 50.0
    fd = (float(f(v * (1 + 1e-5))) - float(f(v * (1 - 1e-5)))) / (2e-5 * v)
    assert float(jax.jit(jax.grad(f))(v)) == pytest.approx(fd, rel=1e-6)



@pytest.mark.slow
@pytest.mark.parametrize("dense", [False, True], ids=["sparse", "dense"])
def test_track_frf_matches_a_dense_solve_with_its_forward_and_reverse_derivatives(ice, dense):
    """The FRF's fused solve (``linsolve.sparse_solve_rows``: elimination, substitution and output rows in
    one loop), and the dense pivoted LU that programs traced inside ``frequency.dense_solves`` use, against
    numpy: Y = W Z⁻¹ F per frequency by ``np.linalg.solve``, two outputs at once; its JVP in k_s and the
    gradient of Σ|Y|² against central differences of that numpy value."""
    outs = outputs(ice, [("acceleration", "car", 0.0), ("displacement", "car", 8.0)])
    w = jnp.linspace(0.5, 2 * np.pi * 40, 24)
    speed = 50.0
    x = np.asarray(ice.wheel_positions())

    def frf(k_s):
        with fr.dense_solves() if dense else contextlib.nullcontext():
            return fr.track_frf(ice, outs, ice.parameters(k_s=k_s), speed, w)

    def dense(k_s):
        p = ice.parameters(k_s=k_s)
        m, om = ice.matrices(p), outs.matrices(p)
        M, C, K, Cu, Ku = (np.asarray(a) for a in (m.M, m.C, m.K, m.C_u, m.K_u))
        Cq, Cv, Ca, Dq, Dv = (np.asarray(a) for a in (om.Cq, om.Cv, om.Ca, om.Dq, om.Dv))
        wn = np.asarray(w)[:, None, None]
        U = np.exp(1j * x[None, :] * np.asarray(w)[:, None] / speed)  # (nw, m)
        Z = K[None] - wn**2 * M[None] + 1j * wn * C[None]
        Q = np.linalg.solve(Z, (Ku[None] + 1j * wn * Cu[None]) @ U[..., None])[..., 0]  # (nw, n)
        rows = Cq[None] + 1j * wn * Cv[None] - wn**2 * Ca[None]  # (nw, p, n)
        return np.einsum("wpn,wn->wp", rows, Q) + np.einsum("wpm,wm->wp", Dq[None] + 1j * wn * Dv[None], U)

    k0 = float(ice.value("k_s"))
    ref = dense(k0)
    scale = np.abs(ref).max(axis=0)  # per output: an acceleration and a displacement
    np.testing.assert_allclose(np.asarray(frf(k0)) / scale, ref / scale, rtol=1e-10, atol=1e-12)
    h = 1e-4 * k0
    fd = (dense(k0 + h) - dense(k0 - h)) / (2 * h)
    _, tangent = jax.jvp(frf, (k0,), (1.0,))
    fd_scale = np.abs(fd).max(axis=0)
    np.testing.assert_allclose(np.asarray(tangent) / fd_scale, fd / fd_scale, rtol=1e-6, atol=1e-7)
    grad = jax.grad(lambda k: jnp.sum(jnp.abs(frf(k)) ** 2))(k0)
    fd_grad = (np.sum(np.abs(dense(k0 + h)) ** 2) - np.sum(np.abs(dense(k0 - h)) ** 2)) / (2 * h)
    assert float(grad) == pytest.approx(fd_grad, rel=1e-6)


@pytest.mark.slow
def test_sparse_solve_derivatives_match_the_dense_lu_and_compile_without_duplication(shipped_ice):
    """The derivative rule of the model FRF's sparse solve (one factorisation for X and dX, its
    substitutions and their transposes) against the pivoted dense LU's (``frequency.dense_solves``,
    differentiated through its own rule), on the 20-DOF main-job ICE (flexible body, air springs, damper
    end bushes: massless nodes): forward tangents in every parameter and the speed together, and the
    reverse gradient of Σ|Y|² in each, to 1e-10. And the compiled gradient holds about as many
    multiplications as its source: XLA duplicates an elimination written as a chain of cheap products
    into every fusion that reads it (the earlier form of this rule compiled to 11× its source's)."""
    model = shipped_ice
    outs = outputs(model, [("acceleration", "car", 0.0), ("travel", "air_spring_1")])
    w = jnp.linspace(0.5, 2 * np.pi * 30.0, 40)
    rng = np.random.default_rng(3)

    def y(p, v, dense=False):
        with fr.dense_solves() if dense else contextlib.nullcontext():
            return fr.track_frf(model, outs, p, v, w)

    p0 = {k: jnp.asarray(v, float) for k, v in model.params.items()}
    tp = {k: jnp.asarray(rng.normal() * v, float) for k, v in p0.items()}  # relative tangents
    args, tangents = (p0, 60.0), (tp, 3.0)
    t_sparse = jax.jit(lambda a, t: jax.jvp(y, a, t)[1])(args, tangents)
    t_dense = jax.jit(lambda a, t: jax.jvp(lambda p, v: y(p, v, dense=True), a, t)[1])(args, tangents)
    scale = np.abs(np.asarray(t_dense)).max(axis=0)
    np.testing.assert_allclose(np.asarray(t_sparse) / scale, np.asarray(t_dense) / scale, rtol=1e-10, atol=1e-10)

    def energy(p, v, dense=False):
        h = y(p, v, dense) / jnp.asarray([1.0, 1e-3])  # both outputs O(1)
        return jnp.sum(jnp.abs(h) ** 2)

    g_sparse = jax.jit(jax.grad(energy, argnums=(0, 1)))(*args)
    g_dense = jax.jit(jax.grad(lambda p, v: energy(p, v, dense=True), argnums=(0, 1)))(*args)
    a, b = (np.asarray(jax.tree.leaves(g), float) for g in (g_sparse, g_dense))
    assert np.all(np.isfinite(b)) and np.abs(b).max() > 0
    np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10 * np.abs(b).max())

    lowered = jax.jit(jax.grad(energy)).lower(*args)
    source = lowered.as_text().count("stablehlo.multiply ")
    compiled = lowered.compile().as_text().count(" multiply(")
    assert source > 100
    assert compiled <= 2 * source, (compiled, source)
