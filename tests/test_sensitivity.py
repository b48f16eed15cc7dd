"""Elasticities ∂ ln y / ∂ ln p by autodiff.

References: the closed form of a single-DOF oscillator (ω = √(k/m), ζ = c / 2√(km)); Euler's theorem for
homogeneous functions (scaling laws of the 2-DOF wagon's eigenvalues); central finite differences of
scipy.linalg.eigh / scipy.linalg.eig on the wagon's matrices.
"""

from __future__ import annotations

import os

import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

from trackopt import study as st
from trackopt.study import elasticities

PARAMS = ("M_w", "M_b", "K_w", "K_b", "D_w", "D_b")


@pytest.fixture(scope="module")
def wagon_el(wagon):
    ev = st.evaluate_fn(wagon, PARAMS, ["frequencies", "damping_ratios"])
    return elasticities(ev.of_params, {n: wagon.value(n) for n in PARAMS}, ev.columns)


def _row(el, name):
    return dict(zip(el.parameters, el.values[el.outputs.index(name)]))


def test_sdof_elasticities_are_the_closed_form_exponents():
    def fn(p):  # ω = √(k/m), ζ = c / (2√(km))
        return jnp.stack([jnp.sqrt(p["k"] / p["m"]), p["c"] / (2 * jnp.sqrt(p["k"] * p["m"]))])

    el = elasticities(fn, {"k": 2.0e6, "m": 1.0e4, "c": 3.0e4}, ["omega", "zeta"])
    np.testing.assert_allclose(el.values, [[0.5, -0.5, 0.0], [-0.5, -0.5, 1.0]], atol=1e-14)
    # y is evaluated at exp(ln p): a few ulp from p itself
    np.testing.assert_allclose(el.y, [np.sqrt(200.0), 3.0e4 / (2 * np.sqrt(2.0e10))], rtol=4e-15)


@pytest.mark.slow
def test_wagon_frequencies_obey_the_scaling_laws_of_k_over_m(wagon_el):
    # ω(αK, M) = √α ω and ω(K, αM) = ω/√α, with no dependence on damping: by Euler's theorem the
    # elasticities to the stiffnesses sum to +1/2, to the masses to −1/2, to the dampers to 0.
    for name in ("f_1 [Hz]", "f_2 [Hz]"):
        e = _row(wagon_el, name)
        assert e["K_w"] + e["K_b"] == pytest.approx(0.5, abs=1e-12)
        assert e["M_w"] + e["M_b"] == pytest.approx(-0.5, abs=1e-12)
        assert e["D_w"] == 0.0 and e["D_b"] == 0.0


def test_wagon_damping_ratios_obey_the_time_and_mass_scaling_laws(wagon_el):
    # λ(αM, αC, αK) = λ and λ(M, αC, α²K) = αλ, so ζ = −Re λ/|λ| is invariant under both:
    # Σ E_M + Σ E_C + Σ E_K = 0 and Σ E_C + 2 Σ E_K = 0.
    for name in ("zeta_1 [-]", "zeta_2 [-]"):
        e = _row(wagon_el, name)
        em, ec, ek = e["M_w"] + e["M_b"], e["D_w"] + e["D_b"], e["K_w"] + e["K_b"]
        assert em + ec + ek == pytest.approx(0.0, abs=1e-10)
        assert ec + 2 * ek == pytest.approx(0.0, abs=1e-10)


@pytest.mark.slow
def test_wagon_elasticities_match_central_differences_of_scipy_eig(wagon, wagon_el):
    def reference(p):
        M = np.diag([p["M_w"], p["M_b"]])
        K = np.array([[p["K_w"], -p["K_w"]], [-p["K_w"], p["K_w"] + p["K_b"]]])
        C = np.array([[p["D_w"], -p["D_w"]], [-p["D_w"], p["D_w"] + p["D_b"]]])
        f = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)) / (2 * np.pi)
        A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
        lam = scipy.linalg.eig(A, right=False)
        lam = lam[lam.imag > 0]
        lam = lam[np.argsort(np.abs(lam))]
        return np.log(np.concatenate([f, -lam.real / np.abs(lam)]))

    p0 = {n: wagon.value(n) for n in PARAMS}
    h = 1e-5
    for j, n in enumerate(PARAMS):
        up, dn = dict(p0), dict(p0)
        up[n], dn[n] = p0[n] * np.exp(h), p0[n] * np.exp(-h)
        fd = (reference(up) - reference(dn)) / (2 * h)
        np.testing.assert_allclose(wagon_el.values[:, j], fd, rtol=1e-6, atol=1e-8, err_msg=n)


def test_non_positive_parameter_is_refused():
    with pytest.raises(ValueError, match="positive parameter values; b = 0.0"):
        elasticities(lambda p: p["a"] * p["b"], {"a": 1.0, "b": 0.0})


def test_save_writes_a_table_a_csv_of_the_values_a_heatmap_and_the_json_last(wagon_el, tmp_path):
    paths = wagon_el.save(str(tmp_path))
    assert [os.path.basename(p) for p in paths] == ["elasticities.csv", "elasticities.md", "elasticities.png",
                                                    "elasticities.json"]
    import json

    data = json.loads(open(paths[3]).read())
    assert data["parameters"] == list(wagon_el.parameters) and data["files"][-1] == "elasticities.json"
    csv = np.genfromtxt(paths[0], delimiter=",", skip_header=1, usecols=range(2, 2 + len(PARAMS)))
    np.testing.assert_array_equal(csv, wagon_el.values)  # repr floats round-trip
    assert open(paths[2], "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    assert "| f_1 [Hz] |" in open(paths[1]).read()
