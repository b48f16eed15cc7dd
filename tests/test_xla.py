"""The XLA:CPU flags trackopt sets before JAX starts (trackopt.configure_xla_cpu).

References: XLA's own flag semantics (a flag in ``XLA_FLAGS`` is read once, when the backend starts; a
user's explicit setting must win), and numpy for the value of a program compiled under the flags.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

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
import jax, jax.numpy as jnp, numpy as np
a = np.linspace(0.5, 2.0, 7)
f = lambda x: jnp.sin(x) * jnp.exp(-x) / x
ref = np.sin(a) * np.exp(-a) / a
out["value_error"] = float(np.max(np.abs(np.asarray(jax.jit(f)(a)) - ref)))
out["hot_value_error"] = float(np.max(np.abs(np.asarray(jax.jit(f, compiler_options=out["hot"])(a)) - ref)))
print(json.dumps(out))
"""


def _probe() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "TRACKOPT_XLA_WORKAROUND")}
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, cwd=ROOT, env=env,
                          check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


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
    # programs compiled either way compute what numpy does
    assert out["value_error"] < 1e-15 and out["hot_value_error"] < 1e-15
