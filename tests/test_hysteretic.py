"""The causal time-domain model of a constant loss factor (trackopt.superstructure.hysteretic).

References: Kjartansson's constant-Q law k (ω/ω_ref)^(2γ) (1 + iη), tan(πγ) = η, the causal law with the
same loss factor at every frequency (evaluated here in numpy, not through the module); the frequency
domain's hysteretic spring k (1 + iη) at the reference frequency; and the state-space realisation of the
network the elements build (what the time domain integrates), evaluated as C (iωI − A)⁻¹ B + D with numpy.
"""

import math

import numpy as np
import pytest

import trackopt  # noqa: F401  (float64)
from trackopt.assembly import assemble
from trackopt.expr import param
from trackopt.network import Body, Network, TrackInput, at, track
from trackopt.state_space import dof_rows, state_space_input
from trackopt.superstructure import complex_stiffness
from trackopt.superstructure.hysteretic import maxwell_elements, maxwell_fit, maxwell_stiffness


def _constant_q(eta, f_hz, f_ref_hz=100.0):
    gamma = math.atan(eta) / math.pi
    return (f_hz / f_ref_hz) ** (2 * gamma) * (1 + 1j * eta)


@pytest.mark.parametrize("eta, band, tol", [(0.25, (20.0, 2000.0), 2e-3), (1.0, (10.0, 500.0), 2.5e-2)])
def test_chain_holds_the_loss_factor_over_its_band_and_the_hysteretic_stiffness_at_the_reference(eta, band, tol):
    """Rail pad (η 0.25) and ballast (η 1) values: the chain's stiffness within ``tol`` of the constant-Q
    law over the band, its loss factor Im K / Re K within ``tol``·(1 + η²) of η, every weight ≥ 0 (passive),
    a static stiffness a0 k > 0, and at 100 Hz the frequency domain's hysteretic spring k (1 + iη)."""
    chain = maxwell_fit(eta, band)
    assert chain.a0 > 0 and np.all(chain.a >= 0)
    f = np.geomspace(*band, 500)
    K = np.asarray(maxwell_stiffness(chain, 1.0, 2 * np.pi * f))
    ref = _constant_q(eta, f)
    assert np.max(np.abs(K - ref) / np.abs(ref)) <= tol
    assert np.max(np.abs(K.imag / K.real - eta)) <= tol * (1 + eta**2)
    assert chain.max_error <= tol
    k = 200e6
    at_ref = complex(maxwell_stiffness(chain, k, 2 * np.pi * 100.0))
    hysteretic = complex(complex_stiffness(k, 0.0, eta, 2 * np.pi * 100.0))
    assert abs(at_ref - hysteretic) / abs(hysteretic) <= tol
    # below the band the chain tends to its static stiffness; the storage stiffness rises with frequency
    assert float(maxwell_stiffness(chain, 1.0, 1e-6).real) == pytest.approx(chain.a0, rel=1e-6)
    assert np.all(np.diff(K.real) > 0)


def test_network_of_the_chain_is_the_closed_form_in_its_time_domain_realisation():
    """A 60 kg mass on a pad chain (η 0.25, k 200 MN/m) on a moving base: the state-space model of the
    assembled network (the matrices the time domain integrates, one massless node per branch) gives the
    displacement transmissibility K(ω)/(K(ω) − mω²) of the chain's closed form at 5 Hz–2 kHz (1e-9), and
    at 100 Hz that of the hysteretic spring within the fit's error."""
    chain = maxwell_fit(0.25, (20.0, 2000.0))
    net = Network(bodies=(Body("mass", ("z",), param("m")),), inputs=(TrackInput("base"),),
                  elements=tuple(maxwell_elements("pad", at("mass"), track("base"), "k", chain)))
    params = {"m": 60.0, "k": 200e6}
    assert net.n_massless == int(np.sum(chain.a > 0))
    ss = state_space_input(*assemble(net)(params), n_massless=net.n_massless)
    A, B, C, D = (np.asarray(x) for x in (ss.A, ss.B, ss.C, ss.D))
    row = dof_rows(net.n_dof, net.n_massless)[0]
    f = np.append(np.geomspace(5.0, 2000.0, 40), 100.0)
    w = 2 * np.pi * f
    H = np.array([(C[row] @ np.linalg.solve(1j * wk * np.eye(A.shape[0]) - A, B) + D[row])[0] for wk in w])
    K = np.asarray(maxwell_stiffness(chain, params["k"], w))
    np.testing.assert_allclose(H, K / (K - params["m"] * w**2), rtol=1e-9)
    w100 = 2 * np.pi * 100.0
    K_h = params["k"] * (1 + 0.25j)
    assert abs(H[-1]) == pytest.approx(abs(K_h / (K_h - params["m"] * w100**2)), rel=2e-2)


def test_fit_refuses_a_bad_band():
    with pytest.raises(ValueError, match="band"):
        maxwell_fit(0.25, (100.0, 10.0))
