"""The optimiser and ``python -m trackopt.optimize``.

References: Warburton's closed-form H2 optimum of a dynamic vibration absorber on an undamped primary
under white-noise force (Earthquake Eng. Struct. Dyn. 10, 1982): tuning f = √(1 + μ/2)/(1 + μ),
damping ζ = √(μ(1 + 3μ/4) / (4(1 + μ)(1 + μ/2))); scipy.optimize (SLSQP) on the same function for a
constrained variant; the paper's eq. 17 band edges for the wagon.
"""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.optimize
import yaml

from trackopt import design
from trackopt.cli import main_wrapper
from trackopt.config import from_dict
from trackopt.design import Box, Settings, check_gradients, gradient_summary, minimize, sample_starts
from trackopt.optimize import main as optimize_main

from conftest import config_path

MU = 0.1


def dva_h2(theta):
    """Mean-square primary displacement per unit white force PSD, exact (Lyapunov equation).

    Primary m1 = 1, k1 = 1 (ω1 = 1 rad/s); absorber m2 = μ tuned to f·ω1 with damping ratio ζ.
    """
    f, zeta = theta[0], theta[1]
    k2, c2 = MU * f**2, 2 * zeta * MU * f
    Minv = jnp.diag(jnp.array([1.0, 1.0 / MU]))
    K = jnp.array([[1.0 + k2, -k2], [-k2, k2]])
    C = jnp.array([[c2, -c2], [-c2, c2]])
    A = jnp.block([[jnp.zeros((2, 2)), jnp.eye(2)], [-Minv @ K, -Minv @ C]])
    B = jnp.array([0.0, 0.0, 1.0, 0.0])
    n = 4
    # A P + P Aᵀ + B Bᵀ = 0 as (I ⊗ A + A ⊗ I) vec P = −vec(B Bᵀ)
    L = jnp.kron(jnp.eye(n), A) + jnp.kron(A, jnp.eye(n))
    P = jnp.linalg.solve(L, -jnp.outer(B, B).ravel()).reshape(n, n)
    return P[0, 0]


def warburton():
    f = np.sqrt(1 + MU / 2) / (1 + MU)
    z = np.sqrt(MU * (1 + 3 * MU / 4) / (4 * (1 + MU) * (1 + MU / 2)))
    return np.array([f, z])


BOX = Box(np.array([0.5, 0.01]), np.array([1.5, 0.5]), np.array([True, True]))


@pytest.mark.slow
def test_dva_h2_optimum_matches_warburton_closed_form():
    ref = warburton()
    f_ref = float(dva_h2(jnp.asarray(ref)))
    starts = sample_starts(BOX, 4, seed=0)
    r = minimize(lambda t: (dva_h2(t) / f_ref, jnp.zeros(0)), BOX, starts)
    assert r.feasible
    assert r.objective == pytest.approx(1.0, rel=1e-4)  # the optimum value, 1e-4 relative
    np.testing.assert_allclose(r.theta, ref, rtol=1e-4)


@pytest.mark.slow
def test_constrained_dva_optimum_matches_scipy_slsqp():
    # With ζ <= 0.08 (below Warburton's 0.1525) the damping bound is active; the best tuning for it
    # comes from SLSQP on the same function (independent optimiser).
    f_ref = float(dva_h2(jnp.asarray(warburton())))
    fun = lambda t: (dva_h2(t) / f_ref, jnp.array([t[1] / 0.08 - 1.0]))  # noqa: E731
    r = minimize(fun, BOX, sample_starts(BOX, 4, seed=1))
    h = lambda x: float(dva_h2(jnp.asarray(x))) / f_ref  # noqa: E731
    ref = scipy.optimize.minimize(h, [0.9, 0.05], method="SLSQP", bounds=[(0.5, 1.5), (0.01, 0.5)],
                                  constraints=[{"type": "ineq", "fun": lambda x: 0.08 - x[1]}],
                                  options={"ftol": 1e-14, "maxiter": 500})
    assert r.feasible and r.constraints[0] <= 1e-6
    assert r.theta[1] == pytest.approx(0.08, rel=1e-5)
    assert r.objective == pytest.approx(ref.fun, rel=1e-6)


def test_a_program_compiled_ahead_gives_the_same_run():
    """optimizer.Precompiled (traced and lowered at once, compiled in a background thread) serves minimize
    the program it would have built itself: the constrained DVA run is the same to the last bit."""
    from trackopt.design.optimizer import Precompiled

    f_ref = float(dva_h2(jnp.asarray(warburton())))
    fun = lambda t: (dva_h2(t) / f_ref, jnp.array([t[1] / 0.08 - 1.0]))  # noqa: E731
    starts = sample_starts(BOX, 3, seed=1)
    plain = minimize(fun, BOX, starts)
    ahead = minimize(fun, BOX, starts, precompiled=Precompiled(fun, BOX, starts))
    np.testing.assert_array_equal(ahead.thetas, plain.thetas)
    assert (ahead.objective, ahead.evaluations, ahead.program_calls) == (plain.objective, plain.evaluations,
                                                                          plain.program_calls)
    assert ahead.feasible and ahead.theta[1] == pytest.approx(0.08, rel=1e-5)


@pytest.mark.slow
def test_infeasible_problem_is_reported_infeasible():
    box = Box(np.array([0.1]), np.array([1.0]), np.array([True]))
    r = minimize(lambda t: (t[0], jnp.array([5.0 - t[0]])), box, sample_starts(box, 3, seed=0),
                 Settings(outer_iterations=4))
    assert not r.feasible and not r.converged
    assert r.theta[0] == pytest.approx(1.0, rel=1e-6)  # least infeasible: pressed to the bound


@pytest.mark.slow
def test_result_stays_inside_the_bounds():
    # The unconstrained optimum (θ = 3) lies outside the box [0.1, 2]: the answer sits on the bound.
    box = Box(np.array([0.1]), np.array([2.0]), np.array([False]))
    r = minimize(lambda t: ((t[0] - 3.0) ** 2, jnp.zeros(0)), box, np.array([[0.5], [1.5]]))
    assert np.all(r.thetas >= box.lo) and np.all(r.thetas <= box.hi)
    assert r.theta[0] == pytest.approx(2.0, rel=1e-6)


@pytest.mark.slow
def test_starts_are_deterministic_for_a_seed_and_differ_between_seeds():
    a = sample_starts(BOX, 5, seed=3, first=[1.0, 0.1])
    b = sample_starts(BOX, 5, seed=3, first=[1.0, 0.1])
    c = sample_starts(BOX, 5, seed=4, first=[1.0, 0.1])
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a[1:], c[1:])
    np.testing.assert_array_equal(a[0], [1.0, 0.1])
    assert np.all((a >= BOX.lo) & (a <= BOX.hi))


def rosenbrock(t):
    return (1.0 - t[0]) ** 2 + 100.0 * (t[1] - t[0] ** 2) ** 2


@pytest.mark.slow
def test_starts_run_together_follow_the_paths_they_follow_alone():
    # Reference: each start minimised on its own. L-BFGS runs the starts together without lockstep (a
    # start in a long line search does not hold the others back), so every start must reach the point,
    # with the evaluations, that it reaches alone; the batched program runs as often as the start that
    # needs the most evaluations (one outer iteration), not once per line-search step of the slowest
    # start in every iteration.
    box = Box(np.array([-2.0, -1.0]), np.array([2.0, 3.0]), np.array([False, False]))
    fun = lambda t: (rosenbrock(t), jnp.zeros(0))  # noqa: E731
    starts = np.array([[-1.5, 2.5], [-0.2, 2.9], [1.2, 1.3]])  # alone: 54, 65 and 20 runs (78 in lockstep)
    settings = Settings(outer_iterations=1)
    together = minimize(fun, box, starts, settings)
    alone = [minimize(fun, box, s[None], settings) for s in starts]
    np.testing.assert_allclose(together.thetas, np.concatenate([a.thetas for a in alone]), rtol=1e-12)
    np.testing.assert_allclose(together.objectives, [a.objective for a in alone], rtol=1e-12, atol=1e-300)
    assert together.evaluations == sum(a.evaluations for a in alone)
    assert together.program_calls == max(a.program_calls for a in alone)
    # the starts need different numbers of evaluations (with the lockstep loop this test fails)
    assert len({a.program_calls for a in alone}) > 1
    np.testing.assert_allclose(together.theta, [1.0, 1.0], rtol=1e-6)  # Rosenbrock's minimum


# ----- the wagon design problem through the config and the CLI --------------------------------------
@pytest.fixture(scope="module")
def quick_wagon(tmp_path_factory):
    data = yaml.safe_load(open(config_path("paper_wagon.yaml")))
    data["design"]["optimizer"] = {"method": "lbfgs", "starts": 3, "seed": 0, "outer_iterations": 8}
    path = tmp_path_factory.mktemp("cfg") / "wagon.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    return path


@pytest.fixture(scope="module")
def wagon_run(quick_wagon, tmp_path_factory):
    """The CLI run of the quick wagon: its result.json, its folder and the OptimizationResult it wrote."""
    out = tmp_path_factory.mktemp("out")
    seen = []
    real = design.optimize

    def recording(*args, **kw):
        seen.append(real(*args, **kw))
        return seen[-1]

    import trackopt.optimize as cli

    with pytest.MonkeyPatch.context() as mp:  # the CLI's own name for design.optimize
        mp.setattr(cli, "optimize", recording)
        code = main_wrapper(optimize_main, [str(quick_wagon), "--out", str(out)])
    assert code == 0 and len(seen) == 1
    return json.loads((out / "result.json").read_text()), out, seen[0]


@pytest.fixture(scope="module")
def wagon_result(wagon_run):
    return wagon_run[:2]


@pytest.mark.slow
def test_wagon_result_json_has_the_documented_schema(wagon_result):
    res, out = wagon_result
    for key in ("baseline", "optimized", "bands_hz", "converged", "iterations", "seed"):
        assert key in res
    for which in ("baseline", "optimized"):
        d = res[which]
        assert {"params", "objective", "natural_frequencies_hz", "constraints"} <= set(d)
        assert set(d["params"]) == {"K_w", "K_b", "D_w", "D_b"}
        for c in d["constraints"]:
            assert {"name", "value", "limit", "satisfied"} <= set(c)
    for name in ("report.md", "transmissibility.png", "frequencies.png", "convergence.png"):
        assert (out / name).stat().st_size > 0


@pytest.mark.slow
def test_wagon_optimum_is_feasible_and_no_ride_index_gets_worse(wagon_result):
    res, out = wagon_result
    assert res["feasible"]
    assert all(c["satisfied"] for c in res["optimized"]["constraints"])
    assert not all(c["satisfied"] for c in res["baseline"]["constraints"])  # the paper's body is 5 % damped
    # The damping floor decides the design: the laden car-body mode ends on ζ = 0.1 (its row is active).
    row = next(c for c in res["optimized"]["constraints"] if c["name"].startswith("damping ratio")
               and "laden" in c["name"])
    assert row["active"] and row["value"] == pytest.approx(0.1, rel=1e-3)
    for c in res["optimized"]["constraints"]:
        if c["name"].startswith(("Sperling", "Wb")):  # the max_ratio caps: value <= 1 x baseline
            assert c["value"] <= c["limit"] * (1 + 1e-6), c
    assert "no figure worse than the baseline by more than 5%" in (out / "report.md").read_text()


@pytest.mark.slow
def test_gradients_agree_with_finite_differences_on_the_wagon(wagon):
    pr = design.problem(wagon)
    rows = check_gradients(pr)
    big = [r for r in rows if max(abs(r["analytic"]), abs(r["fd"])) > 1e-9]
    assert big and max(r["rel_error"] for r in big) < 1e-5


def test_unknown_design_variable_exits_2_with_a_suggestion(tmp_path, capsys):
    data = yaml.safe_load(open(config_path("paper_wagon.yaml")))
    data["design"]["variables"]["K_ww"] = data["design"]["variables"].pop("K_w")
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    assert main_wrapper(optimize_main, [str(path)]) == 2
    err = capsys.readouterr().err
    assert "design.variables.K_ww" in err and "did you mean 'K_w'" in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_report_prepared_beside_the_optimiser_equals_the_one_computed_in_turn(wagon_run):
    """optimize() computes the baseline's half of the report in a thread while the optimiser runs; the
    reference is the same result with nothing prepared, every row, curve and the baseline report computed
    afterwards in the calling thread: identical, bit for bit."""
    import dataclasses

    res = wagon_run[2]
    assert res.prepared is not None and res.prepared.trade_offs is not None and res.prepared.curves is not None
    plain = dataclasses.replace(res, prepared=None)
    assert plain.trade_offs() == res.trade_offs() and plain.response_warnings == res.response_warnings
    a, b = plain.before_after(), res.before_after()
    assert [(n, s) for n, s, _ in a["curves"]] == [(n, s) for n, s, _ in b["curves"]]
    for (_, _, x), (_, _, y) in zip(a["curves"], b["curves"]):
        np.testing.assert_array_equal(x, y)
    pr = res.problem
    baseline = pr.report(pr.baseline_theta)
    for row in baseline["constraints"]:
        row["active"] = False  # as optimize() marks the baseline's rows
    assert json.dumps(baseline, sort_keys=True) == json.dumps(res.baseline, sort_keys=True)


# ----- --check-gradients: a verdict ------------------------------------------------------------------------
@jax.custom_jvp
def _identity_with_doubled_slope(x):
    return x


@_identity_with_doubled_slope.defjvp
def _doubled(primals, tangents):
    return primals[0], 2.0 * tangents[0]  # deliberately wrong: the derivative of x is 1


@pytest.mark.slow
def test_the_before_after_curves_are_the_track_frf_of_each_load_case():
    """The figure's curves (one compiled program per problem, every load case a row) against the public
    ``frequency.track_frf`` evaluated case by case with its default (sparse) solves: |H| of the reported
    body's displacement, and with a modelled track the leading wheel's load and its force into the ground,
    to 1e-10; a design other than the baseline, so the curves follow θ."""
    from trackopt import frequency
    from trackopt.design.report import case_params, frf_curves, frf_grid
    from trackopt.outputs import outputs
    from trackopt.response import reported_response

    import trackopt

    pr = design.problem(trackopt.load(config_path("track_pads.yaml")))
    d = {"theta": list(pr.baseline_theta * 1.2)}
    curves, track_curves = frf_curves(pr, d, "-", "x")
    f, v = frf_grid(pr)
    w = 2 * np.pi * f
    rep = reported_response(pr.model)
    body = outputs(pr.model, [("displacement", rep.body, 0.0, 0.0, 0.0, rep.direction)])
    forces = outputs(pr.model, [("wheel_force", rep.wheels[0]), ("force", rep.ground[0])])
    assert len(curves) == len(track_curves) == pr.n_cases
    for (label, style, h), (_, _, hf), case, p in zip(curves, track_curves, pr.case_names, case_params(pr, d)):
        assert label == "x" + pr.where(case) and style == "-"
        np.testing.assert_allclose(h, np.abs(np.asarray(frequency.track_frf(pr.model, body, p, v, w)[:, 0])),
                                   rtol=1e-10)
        np.testing.assert_allclose(hf, np.abs(np.asarray(frequency.track_frf(pr.model, forces, p, v, w))),
                                   rtol=1e-10)


def test_check_gradients_passes_on_the_wagon_and_fails_on_a_wrong_derivative(tmp_path, capsys):
    # Reference: central (and one-sided) finite differences of the same functions; the wagon's objective
    # is the max over load cases, tied at the baseline, so its terms are checked one by one.
    assert main_wrapper(optimize_main, [config_path("paper_wagon.yaml"), "--check-gradients"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1] == "PASS" and not any(line.endswith("FAIL") for line in out)

    @design.register_objective("test_wrong_gradient", spectrum=True)
    def wrong(term, case):
        return _identity_with_doubled_slope(case.rms(term.outs, term.speeds)[0])

    try:
        data = yaml.safe_load(open(config_path("paper_wagon.yaml"), encoding="utf-8"))
        data["design"]["objective"] = [{"type": "test_wrong_gradient", "output": {"acceleration": "car"}}]
        path = tmp_path / "wrong.yaml"
        path.write_text(yaml.safe_dump(data, allow_unicode=True))
        assert main_wrapper(optimize_main, [str(path), "--check-gradients"]) == 1
        out = capsys.readouterr().out.strip().splitlines()
        assert out[-1] == "FAIL"
        assert any("disagree beyond 0.0001" in line and "objective term test_wrong_gradient" in line for line in out)
    finally:
        design.OBJECTIVES.pop("test_wrong_gradient")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ice_source.yaml", "track_pads.yaml", "bogie.yaml"])
def test_check_gradients_passes_on_the_shipped_design_problems(name, capsys):
    # Reference: finite differences; rows within the round-off of the difference quotient are not compared
    assert main_wrapper(optimize_main, [config_path(name), "--check-gradients"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "PASS"


# ----- the paper's wagon and the gradient check's verdict ---------------------------------------------------------------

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


# ----- an undamped optimum -------------------------------------------------------------------------------------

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
