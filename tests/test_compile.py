"""How trackopt compiles (trackopt._compile): the XLA:CPU flags set before JAX starts, the per-program
compiler options, and the traced-program cache.

References: XLA's own flag semantics (a flag in ``XLA_FLAGS`` is read once, when the backend starts; a
user's explicit setting must win), numpy for the value of a program compiled under the flags, and
``jax.jit`` of the same function for every program the cache keeps (bit for bit).
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import trackopt
from trackopt._compile import cache as tcache
from trackopt._compile import flags
from trackopt.design import problem

from conftest import ROOT

# Runs in a fresh interpreter that starts no JAX backend until the end, so configure_xla_cpu can be called
# for several XLA_FLAGS settings in turn; prints JSON.
_PROBE = r"""
import json, os
os.environ.pop("XLA_FLAGS", None)
os.environ.pop("TRACKOPT_XLA_WORKAROUND", None)
import trackopt
from trackopt._compile import flags
from importlib.metadata import version
v = tuple(int(x) for x in version("jaxlib").split(".")[:3])
# the documented ranges: the hang workaround for 0.10.2-0.11.x, the emitters for 0.10.x from 0.10.2
out = {"at_import": os.environ.get("XLA_FLAGS", ""), "hang_range": (0, 10, 2) <= v < (0, 12, 0),
       "fast_range": (0, 10, 2) <= v < (0, 11, 0)}
os.environ["XLA_FLAGS"] = ""
out["fast"] = trackopt.configure_xla_cpu(fast_compile=True)
os.environ["XLA_FLAGS"] = "--xla_cpu_use_fusion_emitters=true"
out["user_added"] = trackopt.configure_xla_cpu(fast_compile=True)
out["user_flags"] = os.environ["XLA_FLAGS"]
os.environ["XLA_FLAGS"] = ""
os.environ["TRACKOPT_XLA_WORKAROUND"] = "0"
out["opt_out"] = trackopt.configure_xla_cpu(fast_compile=True)
out["opt_out_options"] = [flags.program_options(), flags.once_program_options()]
os.environ.pop("TRACKOPT_XLA_WORKAROUND")
out["again"] = trackopt.configure_xla_cpu()
out["program"] = flags.program_options()
out["once"] = flags.once_program_options()
flags_now = os.environ["XLA_FLAGS"]
os.environ["XLA_FLAGS"] = flags_now + " --xla_backend_optimization_level=2"
out["once_user_level"] = flags.once_program_options()
os.environ["XLA_FLAGS"] = flags_now
import jax, jax.numpy as jnp, numpy as np
a = np.linspace(0.5, 2.0, 7)
f = lambda x: jnp.sin(x) * jnp.exp(-x) / x
ref = np.sin(a) * np.exp(-a) / a
for key in ("program", "once"):
    out[key + "_value_error"] = float(np.max(np.abs(np.asarray(jax.jit(f, compiler_options=out[key])(a)) - ref)))
out["value_error"] = float(np.max(np.abs(np.asarray(jax.jit(f)(a)) - ref)))
print(json.dumps(out))
"""


def _library_env() -> dict:
    """This process's environment without XLA_FLAGS or the opt-out: a child gets the library's own flags."""
    return {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "TRACKOPT_XLA_WORKAROUND")}


def _run_json(code: str, env: dict) -> dict:
    """Run ``code`` in a fresh interpreter with ``env``; its last line of output, as JSON."""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env,
                          check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _probe() -> dict:
    return _run_json(_PROBE, _library_env())


@pytest.mark.slow
def test_import_sets_only_the_hang_workaround_and_each_flag_in_its_jaxlib_range():
    out = _probe()
    fusion = "--xla_cpu_use_fusion_emitters=false"
    hang = ["--xla_cpu_experimental_ynn_fusion_type=", "--xla_cpu_multi_thread_eigen=false",
            "--xla_cpu_enable_concurrency_optimized_scheduler=false"]
    # import trackopt sets the hang workaround, inside its version range, and nothing else: a user's own
    # programs compile as JAX compiles them (XLA aborts on a flag it does not know)
    assert out["at_import"].split() == (hang if out["hang_range"] else [])
    # the CLIs and the suite add the faster-compiling emitters process-wide, inside their range
    assert (fusion in out["fast"]) == out["fast_range"]
    # the user's explicit choice of emitters is kept, and no second setting of it is appended
    assert out["user_flags"].count("xla_cpu_use_fusion_emitters") == 1
    assert "--xla_cpu_use_fusion_emitters=true" in out["user_flags"] and fusion not in out["user_added"]
    # TRACKOPT_XLA_WORKAROUND=0 turns every flag and option off; without it the workaround comes back
    assert out["opt_out"] == [] and out["opt_out_options"] == [None, None]
    assert out["again"] == [f for f in out["at_import"].split() if f]
    # trackopt's own programs, the optimiser's value and gradient included, use the LLVM emitters (faster to
    # compile)
    assert out["program"] == ({"xla_cpu_use_fusion_emitters": False} if out["fast_range"] else None)
    # a large program compiled to run once (a baseline evaluation, a report) is also compiled with LLVM's
    # optimisation off, unless the user's XLA_FLAGS chose an optimisation level
    assert out["once"] == ({"xla_backend_optimization_level": 0, "xla_cpu_use_fusion_emitters": False}
                           if out["fast_range"] else None)
    assert out["once_user_level"] == out["program"]
    # programs compiled any of these ways compute what numpy does
    for key in ("value_error", "program_value_error", "once_value_error"):
        assert out[key] < 1e-15, key


def test_cpu_devices_run_one_after_another_only_where_two_cpu_devices_hang(monkeypatch):
    """The devices a study is split over (trackopt.study.devices.Sharded) run one after another exactly for
    several CPU devices on the jaxlib versions with the LAPACK hang; the opt-out turns it off."""
    from importlib.metadata import version
    from types import SimpleNamespace

    v = tuple(int(x) for x in version("jaxlib").split(".")[:3])
    cpu, gpu = SimpleNamespace(platform="cpu"), SimpleNamespace(platform="gpu")
    monkeypatch.delenv("TRACKOPT_XLA_WORKAROUND", raising=False)
    assert flags.cpu_devices_one_at_a_time([cpu, cpu]) == ((0, 10, 2) <= v < (0, 12, 0))
    assert not flags.cpu_devices_one_at_a_time([cpu])
    assert not flags.cpu_devices_one_at_a_time([gpu, gpu])
    monkeypatch.setenv("TRACKOPT_XLA_WORKAROUND", "0")
    assert not flags.cpu_devices_one_at_a_time([cpu, cpu])


# The suite compiles with LLVM's optimisation off (conftest.TEST_OPT_LEVEL); this computes a few core
# results (complex eigenvalues and a track FRF of the wagon and the ICE, the wagon's RMS of a random-track
# response and its gradient in the secondary stiffness) and prints them as JSON. Run once here and once in a fresh interpreter with the library's
# own flags: users get the second.
_CORE = r"""
import json
import jax, jax.numpy as jnp, numpy as np
import trackopt
from trackopt import frequency as fr, modal, random_response as rr
from trackopt.design import problem
from trackopt.outputs import outputs
jax.config.update("jax_enable_x64", True)
out = {}
for name in ("paper_wagon.yaml", "ice_source.yaml"):
    model = trackopt.load("configs/" + name)
    mats = model.matrices(model.params)
    lam = jax.jit(lambda M, C, K: modal.complex_eigenvalues(M, C, K, model.n_massless))(mats.M, mats.C, mats.K)
    body = model.dof_names[0].rpartition(".")[0]
    outs = outputs(model, [("acceleration", body)])
    w = jnp.linspace(0.5, 150.0, 64)
    h = jax.jit(lambda p: fr.track_frf(model, outs, p, 40.0, w))(model.params)
    out[name] = {"lam": [np.asarray(lam).real.tolist(), np.asarray(lam).imag.tolist()],
                 "frf": [np.asarray(h).real.ravel().tolist(), np.asarray(h).imag.ravel().tolist()]}
    if name == "paper_wagon.yaml":  # a gradient through the PSD integral (the ICE's compiles for ~10 s)
        rms = lambda k: rr.response_rms(model, outs, model.parameters(K_w=k), 40.0,
                                        jnp.geomspace(0.2, 40.0, 256), "fra4")[0]
        out[name]["rms"] = [float(x) for x in jax.jit(jax.value_and_grad(rms))(model.params["K_w"])]
        # the design problem's baseline, compiled to run once (once_program_options), against its jitted
        # evaluation compiled as any program is
        pr = problem(model)
        out[name]["terms_once"] = np.asarray(pr.baseline_terms).ravel().tolist()
        out[name]["terms_jit"] = np.asarray(pr.raw_evaluate(pr.baseline_theta)["terms"]).ravel().tolist()
print(json.dumps(out))
"""


@pytest.mark.slow
def test_the_suites_machine_code_gives_the_numbers_users_get():
    """conftest compiles every program of the suite with ``--xla_backend_optimization_level=0``; the
    same programs compiled with the library's own flags (a fresh interpreter without the test flag) give
    the same numbers to 1e-12 relative: eigenvalues, FRFs, and an RMS with its gradient (measured: 2e-16).
    With the library's flags, the paper's wagon's design objective terms at the baseline, from the program
    compiled to run once (``once_program_options``), equal those of its jitted evaluation."""
    suite_flags = os.environ.get("XLA_FLAGS", "")
    if os.environ.get("TRACKOPT_TEST_OPT_LEVEL") != "default":
        assert "--xla_backend_optimization_level=" in suite_flags
    library = _library_env()
    here, users = _run_json(_CORE, dict(os.environ)), _run_json(_CORE, library)
    assert "xla_backend_optimization_level" not in json.dumps(library)
    for name in here:
        for field in here[name]:
            a = np.asarray(here[name][field], dtype=float)
            b = np.asarray(users[name][field], dtype=float)
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.max(np.abs(b)),
                                       err_msg=f"{name} {field} ({suite_flags!r})")
    # users' run-once programs (LLVM optimisation off) give the numbers of their ordinary ones
    wagon = users["paper_wagon.yaml"]
    np.testing.assert_allclose(wagon["terms_once"], wagon["terms_jit"], rtol=1e-12)


# ----- the traced-program cache ----------------------------------------------------------------------------
def _scaled(c):
    """x ↦ Σ c·x² + 1, with c a constant inside a nested jitted function (where jaxpr text does not show it)."""
    import jax
    import jax.numpy as jnp

    inner = jax.jit(lambda x: jnp.sum(jnp.asarray(c) * x**2))
    return lambda x: inner(x) + 1.0


def test_cached_program_is_traced_once_per_machine_and_gives_jit_values_bit_for_bit(tmp_path, monkeypatch):
    # Reference: jax.jit of the same function. The second cached_program (as a later process would build it)
    # loads the kept program instead of tracing the function: the Python body does not run again.
    import jax
    import numpy as np

    monkeypatch.setattr(tcache, "program_cache_dir", lambda: str(tmp_path))
    f = _scaled(np.array([1.0, 2.0, 3.0]))
    traces = []

    def value_and_grad(x):
        traces.append(1)
        return jax.value_and_grad(f)(x)

    x = np.array([0.5, -1.0, 2.0])
    identity = jax.make_jaxpr(f)(x)
    first = tcache.cached_program(value_and_grad, (x,), identity)(x)
    assert len(traces) == 1 and len(list(tmp_path.glob("*.jax"))) == 1
    second = tcache.cached_program(value_and_grad, (x,), identity)(x)
    assert len(traces) == 1  # loaded, not traced
    expected = jax.jit(jax.value_and_grad(f))(x)
    for a, b in ((first, expected), (second, expected)):
        np.testing.assert_array_equal(np.asarray(a[0]), np.asarray(b[0]))
        np.testing.assert_array_equal(np.asarray(a[1]), np.asarray(b[1]))
    assert float(expected[0]) == 0.25 + 2.0 + 12.0 + 1.0  # Σ c x² + 1 by hand


@pytest.mark.slow
def test_cached_program_keys_on_the_constants_of_nested_jaxprs_and_the_shapes(tmp_path, monkeypatch):
    # Same jaxpr text, other constant (or other argument shape): another program, never the kept one.
    import jax
    import numpy as np

    monkeypatch.setattr(tcache, "program_cache_dir", lambda: str(tmp_path))
    x = np.array([0.5, -1.0, 2.0])
    f1, f2 = _scaled(np.array([1.0, 2.0, 3.0])), _scaled(np.array([1.0, 2.0, 4.0]))
    j1, j2 = jax.make_jaxpr(f1)(x), jax.make_jaxpr(f2)(x)
    assert str(j1) == str(j2)
    assert float(tcache.cached_program(f1, (x,), j1)(x)) == 15.25
    assert float(tcache.cached_program(f2, (x,), j2)(x)) == 0.25 + 2.0 + 16.0 + 1.0
    def h(x):
        return (x**2).sum()

    assert float(tcache.cached_program(h, (np.ones(2),), "same identity")(np.ones(2))) == 2.0
    assert float(tcache.cached_program(h, (np.ones(3),), "same identity")(np.ones(3))) == 3.0
    assert len(list(tmp_path.glob("*.jax"))) == 4


def test_cached_program_without_a_compilation_cache_is_plain_jit(monkeypatch):
    import jax
    import numpy as np

    monkeypatch.setattr(tcache, "program_cache_dir", lambda: None)
    x = np.array([1.0, 2.0])
    f = _scaled(np.array([1.0, 1.0]))
    assert float(tcache.cached_program(f, (x,), jax.make_jaxpr(f)(x))(x)) == 6.0


@pytest.mark.slow
def test_minimize_with_its_program_kept_gives_the_plain_run_bit_for_bit(tmp_path, monkeypatch):
    # Reference: the same minimisation without the cache (jax.jit of the same evaluation), and the closed
    # form of the problem: min (t − 2)² subject to t <= 1.5 is t = 1.5.
    import jax.numpy as jnp
    import numpy as np

    from trackopt.design.optimizer import Box, minimize

    monkeypatch.setattr(tcache, "program_cache_dir", lambda: str(tmp_path))
    box = Box(np.array([0.1, 0.1]), np.array([10.0, 10.0]), np.array([True, False]))

    def fun(t):
        return (t[0] - 2.0) ** 2 + (t[1] - 3.0) ** 2, jnp.array([t[0] - 1.5, t[1] - 2.5])

    starts = np.array([[5.0, 1.0], [0.5, 8.0]])
    plain = minimize(fun, box, starts)
    first = minimize(fun, box, starts, program_cache=True)  # traces, keeps the program
    assert len(list(tmp_path.glob("*.jax"))) == 1
    second = minimize(fun, box, starts, program_cache=True)  # loads it
    for r in (first, second):
        np.testing.assert_array_equal(r.thetas, plain.thetas)
        assert r.evaluations == plain.evaluations
    np.testing.assert_allclose(plain.theta, [1.5, 2.5], rtol=1e-6)
    # named by the caller (a problem's identity): fun is not traced at all when its program is kept
    named = minimize(fun, box, starts, program_cache=True, identity=("test two-variable problem", 2))
    traced = []

    def fun_untraced(t):
        traced.append(1)
        return fun(t)

    again = minimize(fun_untraced, box, starts, program_cache=True, identity=("test two-variable problem", 2))
    assert traced == [] and len(list(tmp_path.glob("*.jax"))) == 2
    for r in (named, again):
        np.testing.assert_array_equal(r.thetas, plain.thetas)
    # another box is another program: the identity names fun, the box is in the key
    wider = Box(np.array([0.1, 0.1]), np.array([20.0, 10.0]), np.array([True, False]))
    minimize(fun, wider, starts, program_cache=True, identity=("test two-variable problem", 2))
    assert len(list(tmp_path.glob("*.jax"))) == 3


class _Local:  # a class of this test module: not trackopt's, so no fingerprint may name it
    pass


def test_value_fingerprint_tells_values_apart_and_refuses_what_it_cannot_describe():
    # Reference: what the fingerprint must separate, by construction (one bit of an array, the order of a
    # dict, the type of a number, a dataclass field), and what it cannot vouch for (code outside trackopt,
    # a traced value, a cycle).
    import jax
    import numpy as np

    from trackopt.expr import Expr

    a = np.array([1.0, 2.0, 3.0])
    base = {"a": a, "b": (1, "x", None), "e": Expr(2.0, (("k", 1.5),))}
    fp = tcache.value_fingerprint(base)
    assert fp is not None and fp == tcache.value_fingerprint({"a": a.copy(), "b": (1, "x", None),
                                                          "e": Expr(2.0, (("k", 1.5),))})
    b = a.copy()
    b[2] = np.nextafter(3.0, 4.0)
    others = [{**base, "a": b}, {"b": base["b"], "a": a, "e": base["e"]}, {**base, "b": (1.0, "x", None)},
              {**base, "b": (True, "x", None)}, {**base, "a": a.astype(np.float32)}, {**base, "e": Expr(2.0, (("k", 1.25),))}]
    fps = [tcache.value_fingerprint(o) for o in others]
    assert None not in fps and len({fp, *fps}) == 1 + len(others)
    cycle: list = []
    cycle.append(cycle)
    assert tcache.value_fingerprint(_Local()) is None
    assert tcache.value_fingerprint({"f": lambda x: x}) is None  # a function of this module
    assert tcache.value_fingerprint(cycle) is None
    seen = []
    jax.jit(lambda x: seen.append(tcache.value_fingerprint(x)) or x)(a)
    assert seen == [None]  # a tracer has no value
    assert tcache.value_fingerprint(np.add, trackopt.io.write_text) is not None  # NumPy's and trackopt's code, by name


def test_a_program_returning_complex_modes_is_kept_and_loaded_bit_for_bit(tmp_path, monkeypatch):
    # Reference: jax.jit of the same function. ComplexModes (a NamedTuple) is registered for jax.export, so
    # the program is kept (one file) rather than silently falling back to tracing in every process.
    import jax
    import numpy as np

    from trackopt import modal

    monkeypatch.setattr(tcache, "program_cache_dir", lambda: str(tmp_path))
    M, C, K = np.diag([2.0, 1.0]), np.array([[0.3, -0.1], [-0.1, 0.1]]), np.array([[3.0, -1.0], [-1.0, 1.0]])
    traces = []

    def modes(M, C, K):
        traces.append(1)
        return modal.complex_modes(M, C, K)

    first = tcache.identified_program(modes, "test two-DOF modes")(M, C, K)
    second = tcache.identified_program(modes, "test two-DOF modes")(M, C, K)  # as a later process: loaded
    assert len(traces) == 1 and len(list(tmp_path.glob("*.jax"))) == 1
    expected = jax.jit(modal.complex_modes)(M, C, K)
    for got in (first, second):
        assert isinstance(got, modal.ComplexModes)
        for x, y in zip(got, expected):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_a_program_file_that_is_not_its_keys_is_not_used(tmp_path, monkeypatch):
    # Two kept programs with their files swapped (a copied cache, a hand edit): each file names the key it
    # was written under, so neither is run for the other's key; both are traced again and give their values.
    import numpy as np

    monkeypatch.setattr(tcache, "program_cache_dir", lambda: str(tmp_path))
    x = np.array([0.5, -1.0, 2.0])
    f1, f2 = _scaled(np.array([1.0, 2.0, 3.0])), _scaled(np.array([1.0, 2.0, 4.0]))
    assert float(tcache.cached_program(f1, (x,), "program one")(x)) == 15.25
    assert float(tcache.cached_program(f2, (x,), "program two")(x)) == 19.25
    (a, b) = sorted(tmp_path.glob("*.jax"))
    da, db = a.read_bytes(), b.read_bytes()
    a.write_bytes(db)
    b.write_bytes(da)
    assert float(tcache.cached_program(f1, (x,), "program one")(x)) == 15.25  # by hand: Σ c x² + 1
    assert float(tcache.cached_program(f2, (x,), "program two")(x)) == 19.25


# ----- a design problem's identity: its programs are kept under it ---------------------------------------
def _design(objective, constraints=()):
    return {"variables": {"K_w": {"min": "750 kN/m", "max": "3000 kN/m"}}, "objective": objective,
            "constraints": list(constraints), "frequencies": {"min": "0.1 Hz", "max": "30 Hz", "points": 256}}


def test_a_problem_identity_names_its_model_and_design(wagon):
    # Reference: by construction, the programs of a problem depend on the model's values and the design
    # section; two problems built alike share an identity, a changed parameter or bound gives another.
    design = _design([{"type": "rms"}], [{"type": "static_deflection", "element": "secondary", "max": "0.2 m"}])
    pr = problem(wagon, design)
    assert pr.identity is not None and pr.identity == problem(wagon, design).identity
    assert pr.program_identity == (tcache.program_identity(pr.identity, "objective_and_constraints"), 1)
    heavier = dataclasses.replace(wagon, params={**wagon.params, "M_w": wagon.params["M_w"] * (1 + 1e-12)})
    wider = {**design, "variables": {"K_w": {"min": "750 kN/m", "max": "3100 kN/m"}}}
    assert len({pr.identity, problem(heavier, design).identity, problem(wagon, wider).identity}) == 3


def test_a_kept_problem_program_is_loaded_untraced_and_gives_the_traced_values(wagon, tmp_path, monkeypatch):
    # Reference: the same evaluation compiled from its trace (no program cache); a second problem built
    # alike (as a later process would) loads the kept program instead of tracing its load cases.
    design = _design([{"type": "rms"}], [{"type": "static_deflection", "element": "secondary", "max": "0.2 m"}])
    theta = np.array([1.2e6])
    monkeypatch.setattr(tcache, "program_cache_dir", lambda: None)
    expected = problem(wagon, design)._raw_now(theta)
    monkeypatch.setattr(tcache, "program_cache_dir", lambda: str(tmp_path))
    first = problem(wagon, design)._raw_now(theta)
    assert len(list(tmp_path.glob("*.jax"))) == 1
    later = problem(wagon, design)
    assert later.identity is not None
    later._case_values = lambda p: pytest.fail("traced")  # after the identity: only a trace would call it
    second = later._raw_now(theta)
    for got in (first, second):
        assert got.keys() == expected.keys()
        for k in expected:
            np.testing.assert_array_equal(got[k], expected[k])


def test_the_optimiser_and_the_report_thread_run_their_programs_under_one_lock(monkeypatch):
    """jaxlib 0.10.2 can deadlock two programs that run LAPACK's solvers at once (seen: the optimiser's
    value and gradient beside a report thread's baseline evaluation, every thread parked). Every run of the
    optimiser's program, and every step of the report thread, holds trackopt._compile.EXECUTION_LOCK."""
    import threading

    import jax.numpy as jnp

    from conftest import config_path
    from trackopt import design
    from trackopt._compile import EXECUTION_LOCK
    from trackopt.design import Box, minimize, optimizer, report

    held = []

    class Recording:
        def __enter__(self):
            EXECUTION_LOCK.acquire()
            held.append(threading.current_thread().name)

        def __exit__(self, *exc):
            EXECUTION_LOCK.release()

    monkeypatch.setattr(optimizer, "EXECUTION_LOCK", Recording())
    monkeypatch.setattr(report, "EXECUTION_LOCK", Recording())
    box = Box(np.array([0.1]), np.array([10.0]), np.array([True]))
    r = minimize(lambda t: ((t[0] - 2.0) ** 2, jnp.array([t[0] - 1.5])), box, np.array([[5.0]]))
    assert r.theta[0] == pytest.approx(1.5, rel=1e-6)
    assert held.count("MainThread") == r.program_calls > 0  # every run of the compiled program
    held.clear()
    pr = design.problem(trackopt.load(config_path("paper_wagon.yaml")))
    pr.check_baseline()
    prepared = report.PreparedReport(pr, 1e-6)
    prepared.start()
    prepared.join()
    assert not prepared.failed and held == ["trackopt-report"] * 4  # tables, report, trade-offs, curves


def test_a_report_step_lets_the_execution_lock_go_while_it_compiles(monkeypatch):
    """Compiling runs no program, so a report step (holding trackopt._compile.EXECUTION_LOCK) lets the lock go
    while it compiles one of its programs, ahead of time (compile_now) or at its first call
    (identified_program), and holds it again to run it; released() inside a thread that does not hold the
    lock changes nothing."""
    import threading

    import jax
    import jax.numpy as jnp

    from trackopt._compile import EXECUTION_LOCK, compile_now, identified_program

    seen = []
    compile_ = jax.stages.Lowered.compile

    def recording(self, *args, **kwargs):
        seen.append(EXECUTION_LOCK.locked())  # a compilation, or a read from the caches
        return compile_(self, *args, **kwargs)

    monkeypatch.setattr(jax.stages.Lowered, "compile", recording)
    fn = lambda x: jnp.sin(x) * 2.0  # noqa: E731
    with EXECUTION_LOCK:
        compiled = compile_now(fn, np.ones(3))
        assert EXECUTION_LOCK.locked()
        np.testing.assert_allclose(compiled(np.ones(3)), 2.0 * np.sin(np.ones(3)), rtol=1e-15)
        program = identified_program(fn, "test_compile: identified_program while the lock is held")
        np.testing.assert_allclose(program(np.ones(4)), 2.0 * np.sin(np.ones(4)), rtol=1e-15)
        np.testing.assert_allclose(program(np.ones(4)), 2.0 * np.sin(np.ones(4)), rtol=1e-15)  # compiled once
        assert EXECUTION_LOCK.locked()
    assert seen == [False, False] and not EXECUTION_LOCK.locked()

    # another thread's released() does not free the lock this thread holds
    inside = []
    with EXECUTION_LOCK:
        def other():
            with EXECUTION_LOCK.released():
                inside.append(EXECUTION_LOCK.locked())

        t = threading.Thread(target=other)
        t.start()
        t.join()
    assert inside == [True]
