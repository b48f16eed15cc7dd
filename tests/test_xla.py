"""The XLA:CPU flags trackopt sets before JAX starts (trackopt.configure_xla_cpu).

References: XLA's own flag semantics (a flag in ``XLA_FLAGS`` is read once, when the backend starts; a
user's explicit setting must win), and numpy for the value of a program compiled under the flags.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import trackopt

from conftest import ROOT

# Runs in a fresh interpreter that starts no JAX backend until the end, so configure_xla_cpu can be called
# for several XLA_FLAGS settings in turn; prints JSON.
_PROBE = r"""
import json, os
os.environ.pop("XLA_FLAGS", None)
os.environ.pop("TRACKOPT_XLA_WORKAROUND", None)
import trackopt
from importlib.metadata import version
v = tuple(int(x) for x in version("jaxlib").split(".")[:3])
# the documented ranges (README): the hang workaround for 0.10.2-0.11.x, the emitters for 0.10.x from 0.10.2
out = {"at_import": os.environ.get("XLA_FLAGS", ""), "hang_range": (0, 10, 2) <= v < (0, 12, 0),
       "fast_range": (0, 10, 2) <= v < (0, 11, 0)}
os.environ["XLA_FLAGS"] = "--xla_cpu_use_fusion_emitters=true"
out["user_added"] = trackopt.configure_xla_cpu()
out["user_flags"] = os.environ["XLA_FLAGS"]
os.environ["XLA_FLAGS"] = ""
os.environ["TRACKOPT_XLA_WORKAROUND"] = "0"
out["opt_out"] = trackopt.configure_xla_cpu()
os.environ.pop("TRACKOPT_XLA_WORKAROUND")
out["again"] = trackopt.configure_xla_cpu()
out["hot"] = trackopt.hot_program_options()
out["once"] = trackopt.once_program_options()
flags = os.environ["XLA_FLAGS"]
os.environ["XLA_FLAGS"] = flags + " --xla_backend_optimization_level=2"
out["once_user_level"] = trackopt.once_program_options()
os.environ["XLA_FLAGS"] = flags
import jax, jax.numpy as jnp, numpy as np
a = np.linspace(0.5, 2.0, 7)
f = lambda x: jnp.sin(x) * jnp.exp(-x) / x
ref = np.sin(a) * np.exp(-a) / a
out["value_error"] = float(np.max(np.abs(np.asarray(jax.jit(f)(a)) - ref)))
out["hot_value_error"] = float(np.max(np.abs(np.asarray(jax.jit(f, compiler_options=out["hot"])(a)) - ref)))
out["once_value_error"] = float(np.max(np.abs(np.asarray(jax.jit(f, compiler_options=out["once"])(a)) - ref)))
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
def test_flags_go_in_for_their_jaxlib_ranges_and_a_users_own_setting_wins():
    out = _probe()
    fusion = "--xla_cpu_use_fusion_emitters=false"
    # import trackopt sets each flag exactly inside its version range (XLA aborts on a flag it does not know)
    assert (fusion in out["at_import"]) == out["fast_range"]
    assert ("--xla_cpu_multi_thread_eigen=false" in out["at_import"]) == out["hang_range"]
    # the user's explicit choice of emitters is kept, and no second setting of it is appended
    assert out["user_flags"].count("xla_cpu_use_fusion_emitters") == 1
    assert "--xla_cpu_use_fusion_emitters=true" in out["user_flags"] and fusion not in out["user_added"]
    # TRACKOPT_XLA_WORKAROUND=0 turns every flag off; without it the same flags come back
    assert out["opt_out"] == []
    assert out["again"] == [f for f in out["at_import"].split() if f]
    # a program run many times (the optimiser's evaluation) is compiled with the fusion emitters where the
    # process has them off, and with XLA's defaults elsewhere
    assert out["hot"] == ({"xla_cpu_use_fusion_emitters": True} if out["fast_range"] else None)
    # a large program compiled to run once (a baseline evaluation, a report) is compiled with LLVM's
    # optimisation off, unless the user's XLA_FLAGS chose an optimisation level
    assert out["once"] == ({"xla_backend_optimization_level": 0} if out["fast_range"] else None)
    assert out["once_user_level"] is None
    # programs compiled any of these ways compute what numpy does
    assert out["value_error"] < 1e-15 and out["hot_value_error"] < 1e-15 and out["once_value_error"] < 1e-15


def test_cpu_devices_run_one_after_another_only_where_two_cpu_devices_hang(monkeypatch):
    """The devices a study is split over (trackopt.study.devices.Sharded) run one after another exactly for
    several CPU devices on the jaxlib versions with the LAPACK hang; the opt-out turns it off."""
    from importlib.metadata import version
    from types import SimpleNamespace

    v = tuple(int(x) for x in version("jaxlib").split(".")[:3])
    cpu, gpu = SimpleNamespace(platform="cpu"), SimpleNamespace(platform="gpu")
    monkeypatch.delenv("TRACKOPT_XLA_WORKAROUND", raising=False)
    assert trackopt.cpu_devices_one_at_a_time([cpu, cpu]) == ((0, 10, 2) <= v < (0, 12, 0))
    assert not trackopt.cpu_devices_one_at_a_time([cpu])
    assert not trackopt.cpu_devices_one_at_a_time([gpu, gpu])
    monkeypatch.setenv("TRACKOPT_XLA_WORKAROUND", "0")
    assert not trackopt.cpu_devices_one_at_a_time([cpu, cpu])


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
for name in ("paper_wagon.yaml", "ice.yaml"):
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
    With the library's flags, the seed wagon's design objective terms at the baseline, from the program
    compiled to run once (:func:`trackopt.once_program_options`), equal those of its jitted evaluation."""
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
