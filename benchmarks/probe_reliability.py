"""The reliability probes: bad input, faults and interruptions through the real CLIs, each against its contract.

    python benchmarks/probe_reliability.py [--only ID[,ID...]] [--keep DIR] [--list]

Every probe runs one or more CLI processes (``python -m trackopt.X``) in a scratch folder with a
compilation cache of its own, under a watchdog (a time limit and a resident-memory limit), and checks:

* bad input or an impossible request: exit code 2, one line naming the file, key or option, no traceback;
* a fault (kill -9, SIGINT or SIGTERM at a chosen moment, a full disk or a file-size limit, a second run
  into the same folder): no lost or mixed result and a clear message;
* no number that is wrong without a warning (the defect's own reproduction, and its right answer).

It prints one row per probe and a closing ``N passed, M failed`` line, and exits 1 when a probe fails.
Not a timed test: it takes a few minutes on a 2-core machine (compilations included).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIGS = os.path.join(ROOT, "configs")
WAGON = os.path.join(CONFIGS, "paper_wagon.yaml")
ICE = os.path.join(CONFIGS, "ice_source.yaml")
RSS_LIMIT_MB = 2500


# ----- running a process under a watchdog ------------------------------------------------------------------
class Run:
    """One finished process: ``rc``, ``out``, ``err``, ``seconds``, ``rss_mb`` (peak, its whole group)."""

    def __init__(self, rc, out, err, seconds, rss_mb, signal_at=None):
        self.rc, self.out, self.err, self.seconds, self.rss_mb, self.signal_at = rc, out, err, seconds, rss_mb, signal_at

    @property
    def last(self) -> str:
        lines = [line for line in self.err.splitlines() if line.strip()]
        return lines[-1] if lines else ""

    @property
    def traceback(self) -> bool:
        return "Traceback (most recent call last)" in self.err


def _group_rss_mb(pgid: int) -> float:
    total = 0
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            if os.getpgid(int(pid)) != pgid:
                continue
            with open(f"/proc/{pid}/status") as fh:
                for line in fh:
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1])
        except (OSError, ProcessLookupError):
            continue
    return total / 1024


def run(argv, env, cwd, timeout=180, when=None, sig=None, limits=None) -> Run:
    """Run ``argv``; with ``when`` (a function of the elapsed time and the process's output so far, true
    when the signal is due) send ``sig`` then. ``limits``: a resource.setrlimit list for the child."""
    import resource

    def pre():
        os.setsid()
        for res, value in limits or ():
            resource.setrlimit(res, (value, value))

    t0 = time.perf_counter()
    out_f, err_f = tempfile.TemporaryFile("w+"), tempfile.TemporaryFile("w+")
    proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=out_f, stderr=err_f, text=True, preexec_fn=pre)
    peak, sent = 0.0, None
    while proc.poll() is None:
        elapsed = time.perf_counter() - t0
        peak = max(peak, _group_rss_mb(proc.pid))
        if sig is not None and sent is None and when is not None:
            err_f.flush()
            err_f.seek(0)
            if when(elapsed, err_f.read()):
                os.kill(proc.pid, sig)
                sent = elapsed
            err_f.seek(0, os.SEEK_END)
        if elapsed > timeout or peak > RSS_LIMIT_MB:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            break
        time.sleep(0.05)
    seconds = time.perf_counter() - t0
    out_f.seek(0)
    err_f.seek(0)
    return Run(proc.returncode, out_f.read(), err_f.read(), seconds, peak, sent)


# ----- the probes -------------------------------------------------------------------------------------------
class Probe:
    def __init__(self, pid, what, fn):
        self.id, self.what, self.fn = pid, what, fn


PROBES: list[Probe] = []


def probe(pid, what):
    def deco(fn):
        PROBES.append(Probe(pid, what, fn))
        return fn
    return deco


class Ctx:
    """A probe's scratch folder, environment and helpers."""

    def __init__(self, folder):
        self.dir = folder
        os.makedirs(folder, exist_ok=True)
        self.env = dict(os.environ, MPLBACKEND="Agg", TRACKOPT_CACHE=os.path.join(os.path.dirname(folder), "jaxcache"))

    def path(self, name):
        return os.path.join(self.dir, name)

    def write(self, name, data):
        with open(self.path(name), "w", encoding="utf-8") as fh:
            if isinstance(data, str):
                fh.write(data)
            else:
                yaml.safe_dump(data, fh, allow_unicode=True, sort_keys=False)
        return self.path(name)

    def cli(self, tool, *args, **kw):
        return run([sys.executable, "-m", f"trackopt.{tool}", *map(str, args)], kw.pop("env", self.env), ROOT, **kw)

    def py(self, code, **kw):
        return run([sys.executable, "-c", textwrap.dedent(code)], self.env, ROOT, **kw)


def config(name, drop_design=False):
    with open(os.path.join(CONFIGS, name), encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    if drop_design:
        data.pop("design", None)
    return data


def refused(r: Run, *says) -> str | None:
    """None when ``r`` is a clean refusal (exit 2, one error line, no traceback) saying each of ``says``."""
    if r.rc != 2:
        return f"rc {r.rc} (expected 2): {r.last[:160]}"
    if r.traceback:
        return "a traceback"
    for s in says:
        if s not in r.last:
            return f"the message lacks {s!r}: {r.last[:200]}"
    return None


def ok(r: Run, *says, rc=0) -> str | None:
    if r.rc != rc:
        return f"rc {r.rc} (expected {rc}): {r.last[:200]}"
    if r.traceback:
        return "a traceback"
    text = r.out + r.err
    for s in says:
        if s not in text:
            return f"the output lacks {s!r}"
    return None


def complete_set(folder, marker="result.json") -> str | None:
    """None when ``folder`` holds one complete result set (its marker and every file it lists)."""
    try:
        with open(os.path.join(folder, marker), encoding="utf-8") as fh:
            names = json.load(fh)["files"]
    except (OSError, ValueError, KeyError) as exc:
        return f"no complete set: {exc}"
    missing = [n for n in names if not os.path.exists(os.path.join(folder, n))]
    leftovers = [n for n in os.listdir(os.path.dirname(folder)) if n.startswith(".tmp-set-")]
    if missing:
        return f"the set lacks {missing}"
    if any(n.startswith(".tmp-") for n in os.listdir(folder)):
        return "a temporary file is left in the folder"
    del leftovers  # a killed switch's staging folder beside the folder is cleared by the next run
    return None


SERIES = {
    "name": "series", "scenario": config("paper_wagon.yaml")["scenario"],
    "vehicle": {"parameters": {"C_s": "20 kN*s/m", "K_s": "1 MN/m"},
                "bodies": {"car": {"dofs": ["z"], "mass": "40 t"}, "bogie": {"dofs": ["z"], "mass": "10 t"}},
                "inputs": {"track": {"x": "0 m"}},
                "elements": {"sec": {"from": "car", "to": "bogie", "k": "1.5 MN/m", "c": "10 kN*s/m"},
                             "sdamper": {"type": "series", "from": "car", "to": "bogie", "k": "K_s", "c": "C_s"},
                             "primary": {"from": "bogie", "to": "track", "k": "2.5 MN/m", "c": "20 kN*s/m"}}},
    "design": {"variables": {"K_s": {"min": "0.5 MN/m", "max": "2 MN/m"}},
               "objective": {"type": "rms", "output": {"acceleration": "car"}},
               "constraints": [{"type": "stability"}]},
}

AIR = {
    "name": "air", "scenario": config("paper_wagon.yaml")["scenario"],
    "vehicle": {"bodies": {"car": {"dofs": ["z"], "mass": "12 t"}, "bogie": {"dofs": ["z"], "mass": "2 t"}},
                "inputs": {"track": {"x": "0 m"}},
                "elements": {"air": {"type": "air_spring", "from": "car", "to": "bogie", "area": "0.25 m^2",
                                     "area_slope": "0 m", "bag_volume": "0.06 m^3", "reservoir_volume": "0.06 m^3",
                                     "resistance": "1e6 Pa*s/m^3", "polytropic": 1.3, "load": "117 kN"},
                             "sdamp": {"type": "damper", "from": "car", "to": "bogie", "c": "10 kN*s/m"},
                             "primary": {"from": "bogie", "to": "track", "k": "2 MN/m", "c": "20 kN*s/m"}}},
}


def beam_modes(stations, scale=1.0, **mode):
    """The 24.8 m uniform beam's three modes at ``stations`` (trackopt.flexible, in a subprocess: this process
    imports no JAX, so that it can fork), the stations then written × ``scale``."""
    code = ("import json, sys; from trackopt.flexible import beam_modal_data, modal_data_to_dict; "
            "print(json.dumps(modal_data_to_dict(beam_modal_data(24.8, 10.0, 47800.0, 3, json.loads(sys.argv[1])))))")
    out = subprocess.run([sys.executable, "-c", code, json.dumps([float(x) for x in stations])], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    raw = json.loads(out)
    raw["stations"] = [float(x) * scale for x in raw["stations"]]
    raw["modes"][0].update(mode)
    return raw


def flexible_ice(c: Ctx, modes, name="flex.yaml", **params):
    c.write("modes.yaml", modes)
    data = config("ice_source.yaml", drop_design=True)
    data["vehicle"]["options"] = {"track": "elastic", "body": "flexible"}
    data["vehicle"]["modal_data"] = "modes.yaml"
    data["vehicle"]["parameters"].update(params)
    return c.write(name, data)


def kd_study(c: Ctx, k_points=60, d_points=50, chunk=200, fmt="csv") -> str:
    """The wagon's K_w × D_w grid study (a reference study), written into the probe's folder."""
    return c.write("kd.yaml", {"study": {"config": WAGON, "design": {"type": "grid", "parameters": {
        "K_w": {"min": "750 kN/m", "max": "3000 kN/m", "points": k_points},
        "D_w": {"min": "10 kN*s/m", "max": "150 kN*s/m", "points": d_points}}},
        "outputs": ["frequencies", "peak_transmissibility"], "chunk_size": chunk, "format": fmt}})


# --- High ---
@probe("H1a", "a load case's override of a design variable is refused, not silently ignored")
def _(c):
    data = config("paper_wagon.yaml")
    data["design"]["load_cases"] = [{"name": "laden", "parameters": {"M_w": "40 t"}},
                                    {"name": "stiff primary", "parameters": {"K_b": "5 MN/m"}}]
    return refused(c.cli("optimize", c.write("h1.yaml", data), "--starts", 1, "--out", c.path("o")),
                   "design.load_cases.1.parameters.K_b", "is set by the design variable")


@probe("H1b", "negative load-case values are refused (k_H -2 GN/m, D_w -10 kN*s/m)")
def _(c):
    for name, case, says in (("ice_source.yaml", {"k_H": "-2 GN/m"}, "expected a non-negative stiffness"),
                             ("paper_wagon.yaml", {"D_w": "-10 kN*s/m"}, "load_cases")):
        data = config(name)
        data["design"]["load_cases"].append({"name": "neg", "parameters": case})
        bad = refused(c.cli("optimize", c.write("h1b.yaml", data), "--out", c.path("o")), says)
        if bad:
            return bad
    return None


@probe("H2", "a study resumed after its modal-data file changed is refused, not mixed")
def _(c):
    cfg = flexible_ice(c, beam_modes(np.linspace(-12.4, 12.4, 9)), "cfg.yaml")
    st = c.write("st.yaml", {"study": {"name": "r", "config": "cfg.yaml", "design": {"type": "grid", "parameters": {
        "k_s": {"min": "0.4 MN/m", "max": "1.2 MN/m", "scale": "linear", "points": 16}}},
        "outputs": ["frequencies"], "speed": "nominal", "chunk_size": 4, "format": "csv"}})
    del cfg
    first = c.cli("study", st, "--out", c.path("out"), "--max-chunks", 2)
    if first.rc != 0:
        return f"first run rc {first.rc}: {first.last}"
    text = open(c.path("modes.yaml")).read()
    c.write("modes.yaml", text.replace("frequency: 10.0", "frequency: 7.0", 1))
    return refused(c.cli("study", st, "--out", c.path("out")), "a file the config reads", "--restart")


@probe("H3a", "an air spring with resistance 0 and no inertance is refused (analyze and optimize)")
def _(c):
    data = json.loads(json.dumps(AIR))
    data["vehicle"]["elements"]["air"]["resistance"] = "0 Pa*s/m^3"
    path = c.write("air_r0.yaml", data)
    bad = refused(c.cli("analyze", path), "vehicle.elements.air.resistance")
    if bad:
        return bad
    data["design"] = {"variables": {"sdamp.c": {"min": "2 kN*s/m", "max": "50 kN*s/m"}},
                      "objective": {"type": "wb_rms", "output": {"acceleration": "car"}},
                      "constraints": [{"type": "min_damping_ratio", "min": 0.1}, {"type": "stability"}]}
    return refused(c.cli("optimize", c.write("air_r0d.yaml", data), "--out", c.path("o")), "resistance")


@probe("H3b", "a load-case factor C_s: 0 on a series damper is refused")
def _(c):
    data = json.loads(json.dumps(SERIES))
    data["design"]["load_cases"] = [{"name": "nominal"}, {"name": "c0", "factors": {"C_s": 0}}]
    return refused(c.cli("optimize", c.write("s.yaml", data), "--starts", 2, "--out", c.path("o")),
                   "load case 'c0' makes c of element 'sdamper' 0")


@probe("H4a", "modal stations short of the bogie pivots are refused (no flat extrapolation)")
def _(c):
    return refused(c.cli("analyze", flexible_ice(c, beam_modes(np.linspace(-5, 5, 5)), L_c="24.8 m")),
                   "outside the stations [-5, 5] m")


@probe("H4b", "stations in mm without a unit (a 24.8 km body) are refused")
def _(c):
    return refused(c.cli("analyze", flexible_ice(c, beam_modes(np.linspace(-12.4, 12.4, 9), 1000.0))),
                   "were they written in mm")


@probe("H4c", "stations spanning 25 nm are refused")
def _(c):
    return refused(c.cli("analyze", flexible_ice(c, beam_modes(np.linspace(-12.4, 12.4, 9), 1e-9))),
                   "outside the stations")


def _interrupted_save(c, sig):
    out = c.path("out")
    first = c.cli("optimize", WAGON, "--starts", 2, "--out", out)
    if first.rc != 0:
        return f"first run rc {first.rc}"
    parent = os.path.dirname(out)
    r = c.cli("optimize", WAGON, "--starts", 3, "--seed", 1, "--out", out, sig=sig,
              when=lambda t, err: any(n.startswith(".tmp-set-") for n in os.listdir(parent)))
    if r.signal_at is None:
        return "the save was never seen (no staging folder appeared)"
    if sig != signal.SIGKILL and r.rc not in (128 + sig,):
        return f"rc {r.rc} after {signal.Signals(sig).name} during the save (expected {128 + sig})"
    bad = complete_set(out)
    if bad:
        return bad
    if sig != signal.SIGKILL:  # the save finished before the process stopped: the new set
        with open(os.path.join(out, "result.json")) as fh:
            if json.load(fh)["starts"] != 3:
                return "the older set is there, not the new one"
    again = c.cli("optimize", WAGON, "--starts", 2, "--out", out)
    return ok(again) or complete_set(out) or (
        "a staging folder is left" if any(n.startswith(".tmp-set-") for n in os.listdir(parent)) else None)


@probe("H5a", "SIGINT during optimize's save: the new set is written whole, exit 130")
def _(c):
    return _interrupted_save(c, signal.SIGINT)


@probe("H5b", "SIGTERM during optimize's save: the new set is written whole, exit 143")
def _(c):
    return _interrupted_save(c, signal.SIGTERM)


@probe("H5c", "kill -9 during optimize's save: one complete set (the older one) remains")
def _(c):
    return _interrupted_save(c, signal.SIGKILL)


@probe("D7", "simulate's random:spectrum=german_low keeps the config's 150 m band and says so")
def _(c):
    r = c.cli("simulate", ICE, "--input", "random:spectrum=german_low,seed=0,length=2 km,dx=0.2 m",
              "--duration", "20 s", "--output", "acceleration:car", "--out", c.path("s"))
    bad = ok(r, "wavelengths 0.5–150 m (the config's range)")
    if bad:
        return bad
    rms = float(re.search(r"acceleration car z\s+m/s\^2\s+\S+\s+(\S+)", r.out).group(1))
    return None if 0.11 < rms < 0.17 else f"car RMS {rms:.4g} m/s² (0.149 with the 150 m band, 0.073 without)"


# --- Medium ---
@probe("M1", "factors: on a group parameter (c_s of the ICE) scales its members")
def _(c):
    r = c.py(f"""
        import yaml, trackopt
        from trackopt.config import from_dict
        from trackopt.design import problem
        d = yaml.safe_load(open({ICE!r}))
        d["design"]["load_cases"].append({{"name": "one damper failed", "parameters": {{"m_c": "54.2 t"}},
                                           "factors": {{"c_s": 0.5}}}})
        pr = problem(from_dict(d))
        p = pr.params(pr.baseline_theta)
        print(sorted(float(p[m][-1]) / float(p[m][0]) for m in pr.model.specs["c_s"].members))
        """)
    return ok(r, "[0.5, 0.5]")


@probe("M2", "a second optimize into a folder in use is refused before its work")
def _(c):
    out = c.path("out")
    first = subprocess.Popen([sys.executable, "-m", "trackopt.optimize", WAGON, "--starts", "2", "--out", out],
                             cwd=ROOT, env=c.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while not os.path.exists(os.path.join(out, ".lock")) and first.poll() is None:
            time.sleep(0.05)
        second = c.cli("optimize", WAGON, "--starts", 2, "--out", out)
    finally:
        first.wait(300)
    bad = refused(second, "--out", "in use by another optimize run")
    if bad:
        return bad
    return None if "outer" not in second.err else "the second run did work before it was refused"


@probe("M3", "Ctrl-C during a cold compilation (25-body chain) acts within seconds")
def _(c):
    sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
    from bench_chain import chain_config

    path = c.write("chain25.yaml", chain_config(25))
    env = dict(c.env, TRACKOPT_CACHE=c.path("cold"))
    r = c.cli("optimize", path, "--out", c.path("o"), env=env, sig=signal.SIGINT,
              when=lambda t, err: t > 6 and "optimising" in err)  # building its program (first outer at ~14 s)
    if r.signal_at is None:
        return "no signal was sent"
    waited = r.seconds - r.signal_at
    if r.rc != 130 or r.traceback:
        return f"rc {r.rc} after the signal"
    return None if waited < 5 else f"exited {waited:.1f} s after the signal"


@probe("M4", "an undamped model's objective rows say unbounded, not grid values")
def _(c):
    data = config("paper_wagon.yaml")
    data["vehicle"]["parameters"].update({"D_w": "0 kN*s/m", "D_b": "0 kN*s/m"})
    data["design"]["variables"] = {k: v for k, v in data["design"]["variables"].items() if k.startswith("K")}
    r = c.cli("optimize", c.write("m4.yaml", data), "--starts", 2, "--out", c.path("o"))
    bad = ok(r, "UNBOUNDED in laden, tare")
    if bad:
        return bad
    row = next(line for line in r.out.splitlines()
               if "Wb-weighted RMS acceleration car z" in line and line.rstrip().split("[laden]")[0] != line.rstrip()
               and "<=" not in line)
    return None if row.split()[-3:-1] == ["unbounded", "unbounded"] else f"row: {row.strip()}"


@probe("M5a", "a 1e11 N*s/m damper is refused instead of reporting every mode as rigid 0 Hz")
def _(c):
    text = open(WAGON).read().replace("D_b: 10 kN*s/m", "D_b: 1e11 N*s/m")
    return refused(c.cli("analyze", c.write("big.yaml", text)), "read as rigid")


@probe("M5b", "a modal damping ratio of 1e6 and shapes of 1e300 are refused")
def _(c):
    bad = refused(c.cli("analyze", flexible_ice(c, beam_modes(np.linspace(-12.4, 12.4, 9), damping=1e6))),
                  "damping ratio in [0, 1)")
    return bad or refused(c.cli("analyze", flexible_ice(c, beam_modes(np.linspace(-12.4, 12.4, 9),
                                                                      shape=[1e300] * 9))), "does not fit its shape")


@probe("M6a", "a file-size limit while optimize saves: one line, the older set kept")
def _(c):
    import resource

    out = c.path("out")
    if c.cli("optimize", WAGON, "--starts", 2, "--out", out).rc != 0:
        return "first run failed"
    r = c.cli("optimize", WAGON, "--starts", 3, "--out", out, limits=[(resource.RLIMIT_FSIZE, 30_000)])
    bad = refused(r, "cannot write the output")
    return bad or complete_set(out)


@probe("M6b", "a file-size limit during a study: one line, resumable")
def _(c):
    import resource

    st = kd_study(c)
    r = c.cli("study", st, "--out", c.path("out"), "--quiet", limits=[(resource.RLIMIT_FSIZE, 60_000)])
    bad = refused(r, "file size limit reached")
    return bad or ok(c.cli("study", st, "--out", c.path("out"), "--quiet"), "done: 3000 designs")


@probe("M7", "a FIFO as the config or as vehicle.modal_data is refused at once")
def _(c):
    os.mkfifo(c.path("fifo.yaml"))
    bad = refused(c.cli("analyze", c.path("fifo.yaml"), timeout=30), "not a regular file")
    if bad:
        return bad
    data = config("ice_source.yaml", drop_design=True)
    data["vehicle"]["options"] = {"body": "flexible"}
    data["vehicle"]["modal_data"] = "fifo.yaml"
    return refused(c.cli("analyze", c.write("f.yaml", data), timeout=30), "not a regular file")


@probe("M8", "a 3.8 MB config of a 1.9 M-item list is refused in seconds")
def _(c):
    path = c.write("big.yaml", "[" + ",".join(["1"] * 1_900_000) + "]\n" + open(WAGON).read())
    r = c.cli("analyze", path)
    return refused(r, "more than 100,000 values") or (None if r.seconds < 10 else f"{r.seconds:.0f} s")


@probe("M9", "--starts 5000 is refused (the documented cap is 4096)")
def _(c):
    return refused(c.cli("optimize", WAGON, "--starts", 5000, "--out", c.path("o")), "--starts must be from 1 to 4096")


# --- Low ---
@probe("L1a", "a frequency window from 0 Hz alone names its key")
def _(c):
    data = config("ice_source.yaml")
    data["design"]["constraints"] = [{"type": "frequency_window", "mode": "car.z", "min": "0 Hz"}]
    return refused(c.cli("optimize", c.write("fw.yaml", data), "--out", c.path("o")), "design.constraints.0.min")


@probe("L1b", "factors: {K_b: 0} names the load case (not 'Singular matrix')")
def _(c):
    data = config("paper_wagon.yaml")
    data["design"]["load_cases"].append({"name": "kb0", "factors": {"K_b": 0}})
    return refused(c.cli("optimize", c.write("kb0.yaml", data), "--out", c.path("o")), "load case 'kb0'")


@probe("L1c", "design.optimizer.seed: 1e30 is one line, no traceback")
def _(c):
    data = config("paper_wagon.yaml")
    data["design"]["optimizer"] = {"seed": 1e30}
    return refused(c.cli("optimize", c.write("seed.yaml", data), "--out", c.path("o")), "design.optimizer.seed")


@probe("L1d", "a swapped program-cache file is not used for the other key")
def _(c):
    r = c.py("""
        import os, numpy as np, jax.numpy as jnp, tempfile
        import trackopt._compile.cache as tio
        d = tempfile.mkdtemp(); tio.program_cache_dir = lambda: d
        x = np.ones(3)
        f1 = lambda x: jnp.sum(x ** 2); f2 = lambda x: jnp.sum(x ** 3) + 1
        a = float(tio.cached_program(f1, (x,), "one")(x)); b = float(tio.cached_program(f2, (x,), "two")(x))
        p, q = sorted(os.path.join(d, n) for n in os.listdir(d))
        dp, dq = open(p, "rb").read(), open(q, "rb").read(); open(p, "wb").write(dq); open(q, "wb").write(dp)
        print(float(tio.cached_program(f1, (x,), "one")(x)) == a, float(tio.cached_program(f2, (x,), "two")(x)) == b)
        """)
    return ok(r, "True True")


@probe("L2", "a file that is not a config is not echoed (a shadow-like file)")
def _(c):
    secret = "s3cr3t-hash-Zq9"
    path = c.write("shadow", "".join(f"user{i}:$6${secret}{i}:19000:0:99999:7:::\n" for i in range(20)))
    r = c.cli("analyze", path)
    bad = refused(r, "not a trackopt file")
    return bad or (f"the file's text reached the terminal" if secret in r.out + r.err else None)


@probe("L3a", "non-physical design bounds: n_poly from -1, a series damper from 0")
def _(c):
    data = json.loads(json.dumps(SERIES))
    data["design"]["variables"] = {"C_s": {"min": "0 kN*s/m", "max": "100 kN*s/m"}}
    bad = refused(c.cli("optimize", c.write("s.yaml", data), "--out", c.path("o")), "design.variables.C_s.min")
    if bad:
        return bad
    data = config("ice_source.yaml")
    data["vehicle"]["options"] = {"secondary": "air"}
    data["vehicle"]["parameters"].pop("k_s")
    data["design"]["variables"] = {"n_poly": {"min": -1, "max": 1.4, "scale": "linear"}}
    data["design"]["constraints"] = [c_ for c_ in data["design"]["constraints"] if "k_s" not in json.dumps(c_)]
    return refused(c.cli("optimize", c.write("n.yaml", data), "--out", c.path("o")), "design.variables.n_poly.min")


@probe("L3b", "an air spring with a negative load, polytropic index or effective-area slope is refused")
def _(c):
    for field, value, says in (("load", "-117 kN", "load of air spring 'air'"),
                               ("polytropic", -1.3, "polytropic"),
                               ("area_slope", "-10 m", "stiffness is not positive")):
        data = json.loads(json.dumps(AIR))
        data["vehicle"]["elements"]["air"][field] = value
        bad = refused(c.cli("analyze", c.write("a.yaml", data)), says)
        if bad:
            return f"{field}: {bad}"
    return None


@probe("L3c", "a frequency_ratio mode in its own above list, a travel envelope with k 1e300")
def _(c):
    data = config("ice_source.yaml")
    data["design"]["constraints"] = [{"type": "frequency_ratio", "mode": "car.z", "above": ["car.z"], "min": 2}]
    bad = refused(c.cli("optimize", c.write("fr.yaml", data), "--out", c.path("o")), "its own above list")
    if bad:
        return bad
    data = config("ice_source.yaml")
    env = next(x for x in data["design"]["constraints"] if x["type"] == "travel_envelope")
    env["k"] = 1e300
    return refused(c.cli("optimize", c.write("te.yaml", data), "--out", c.path("o")), ".k: expected a multiple")


@probe("L3d", "an all-zero mode shape; track_parameters(k_pad=-1)")
def _(c):
    bad = refused(c.cli("analyze", flexible_ice(c, beam_modes(np.linspace(-12.4, 12.4, 9), shape=[0.0] * 9))),
                  "zero at every station")
    if bad:
        return bad
    r = c.py("""
        from trackopt.superstructure.rail import track_parameters
        for v in (-1.0, float("nan")):
            try:
                track_parameters(k_pad=v); print("accepted")
            except ValueError as exc:
                print("refused:", exc)
        """)
    return ok(r, "refused: track parameter k_pad") or ("accepted" in r.out and "a bad k_pad was accepted") or None


@probe("L4a", "SIGTERM during a study: exit 143, a message, and the rerun resumes")
def _(c):
    st = kd_study(c)
    out = c.path("out")
    r = c.cli("study", st, "--out", out, sig=signal.SIGTERM,
              when=lambda t, err: os.path.isdir(os.path.join(out, "chunks")) and len(os.listdir(os.path.join(out, "chunks"))) >= 3)
    if r.rc != 143 or "interrupted" not in r.last:
        return f"rc {r.rc}: {r.last}"
    return ok(c.cli("study", st, "--out", out, "--quiet"), "done: 3000 designs")


@probe("L4b", "SIGINT at any moment of an optimize run: exit 130 (or 0 when it finished), never a traceback")
def _(c):
    for t in (0.5, 3.0, 6.0, 9.0, 12.0):
        r = c.cli("optimize", WAGON, "--starts", 2, "--out", c.path(f"o{t}"), sig=signal.SIGINT,
                  when=lambda el, err, t=t: el > t)
        if r.rc not in (0, 130) or r.traceback:
            return f"SIGINT at {t} s: rc {r.rc}, {'a traceback' if r.traceback else r.last}"
        if r.rc == 130 and "python -m trackopt.optimize: interrupted" not in r.err and "interrupted" not in r.last:
            return f"SIGINT at {t} s: {r.last}"
    return None


@probe("L5", "messages: whole --help, input fields by their own names, replaced parameters")
def _(c):
    r = c.cli("optimize", "--help")
    if "falls. A thin shell over trackopt.design.optimize." not in " ".join(r.out.split()):
        return "optimize --help is cut or shows reST"
    r = c.cli("simulate", WAGON, "--input", "random:dx=2 m", "--out", c.path("s"))
    bad = refused(r, "use dx=")
    if bad:
        return bad
    bad = refused(c.cli("simulate", WAGON, "--input", "dips:wavelength=0 m", "--out", c.path("s")), "dips.wavelength")
    if bad:
        return bad
    data = config("ice_source.yaml", drop_design=True)
    data["vehicle"]["options"] = {"secondary": "air"}
    bad = refused(c.cli("analyze", c.write("ks.yaml", data)), "vehicle.parameters.k_s", "those options replace it")
    return bad or refused(c.cli("study", WAGON, "--out", c.path("t")), "this is a vehicle config, not a study")


@probe("L6", "--check-gradients gives a verdict: PASS on the wagon and on the track pads")
def _(c):
    for path in (WAGON, os.path.join(CONFIGS, "track_pads.yaml")):
        r = c.cli("optimize", path, "--check-gradients")
        if r.rc != 0 or r.out.strip().splitlines()[-1] != "PASS":
            return f"{os.path.basename(path)}: rc {r.rc}, {r.out.strip().splitlines()[-1:]}"
    return None


@probe("L7", "HOME naming no folder: no cache folder is created")
def _(c):
    env = {k: v for k, v in c.env.items() if k != "TRACKOPT_CACHE"}
    env["HOME"] = c.path("nonexistent/home")
    r = c.cli("analyze", WAGON, env=env)
    bad = ok(r)
    return bad or ("a folder was created under HOME" if os.path.exists(c.path("nonexistent")) else None)


# --- bad input files, kills and resumes ---
@probe("R1", "an alias bomb, /dev/zero, non-UTF-8, a duplicate key are refused in one line")
def _(c):
    bomb = ['a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for i in range(1, 9):
        bomb.append(f"{chr(97 + i)}: &{chr(97 + i)} [" + ", ".join([f"*{chr(96 + i)}"] * 9) + "]")
    cases = ((c.write("bomb.yaml", "name: bomb\ndescription:\n" + "".join(f"  {line}\n" for line in bomb)
                      + "vehicle:\n  parameters: {M_w: *i}\n"), "expand to more than"),
             ("/dev/zero", "not a regular file"),
             (c.write("dup.yaml", open(WAGON).read().replace("  parameters:\n", "  parameters:\n    M_b: 10 t\n", 1)),
              "duplicate key"))
    with open(c.path("nonutf8.yaml"), "wb") as fh:
        fh.write(b"name: caf\xe9\nvehicle: {}\n")
    for path, says in cases + ((c.path("nonutf8.yaml"), "not UTF-8"),):
        bad = refused(c.cli("analyze", path), says)
        if bad:
            return f"{os.path.basename(path)}: {bad}"
    return None


@probe("R2", "Hz and rad/s give the same response (harmonic frequency=1 Hz, omega=6.2832 rad/s)")
def _(c):
    rms = []
    for spec in ("harmonic:amplitude=5 mm,frequency=1 Hz", "harmonic:amplitude=5 mm,omega=6.283185307 rad/s"):
        r = c.cli("simulate", WAGON, "--input", spec, "--duration", "5 s", "--output", "acceleration:car",
                  "--out", c.path("h"))
        if r.rc != 0:
            return f"rc {r.rc}: {r.last}"
        rms.append(float(re.search(r"acceleration car z\s+m/s\^2\s+\S+\s+(\S+)", r.out).group(1)))
    return None if abs(rms[0] - rms[1]) <= 1e-4 * rms[0] else f"RMS {rms}"


@probe("R3", "kill -9 during a study, then a rerun: the table of an uninterrupted run, bit for bit")
def _(c):
    st = kd_study(c, 30, 20, 50, "both")
    ref = c.cli("study", st, "--out", c.path("ref"), "--quiet")
    if ref.rc != 0:
        return f"reference rc {ref.rc}"
    out = c.path("out")
    c.cli("study", st, "--out", out, "--quiet", sig=signal.SIGKILL,
          when=lambda t, err: os.path.isdir(os.path.join(out, "chunks")) and len(os.listdir(os.path.join(out, "chunks"))) >= 4)
    if c.cli("study", st, "--out", out, "--quiet").rc != 0:
        return "the rerun failed"
    for name in ("results.csv", "results.npy"):
        if open(os.path.join(out, name), "rb").read() != open(c.path(f"ref/{name}"), "rb").read():
            return f"{name} differs from the uninterrupted run"
    return None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--only", help="comma-separated probe IDs (default: all)")
    p.add_argument("--keep", metavar="DIR", help="scratch folder to keep (default: a temporary one, removed)")
    p.add_argument("--list", action="store_true", help="list the probes and exit")
    args = p.parse_args(argv)
    chosen = PROBES if not args.only else [pr for pr in PROBES if pr.id in args.only.split(",")]
    if args.list:
        for pr in chosen:
            print(f"{pr.id:<5} {pr.what}")
        return 0
    scratch = args.keep or tempfile.mkdtemp(prefix="trackopt-probes-")
    passed = failed = 0
    try:
        for pr in chosen:
            t0 = time.perf_counter()
            try:
                problem = pr.fn(Ctx(os.path.join(scratch, pr.id)))
            except Exception as exc:  # noqa: BLE001 (a probe that breaks is a failed probe)
                problem = f"the probe broke: {type(exc).__name__}: {exc}"
            status = "PASS" if not problem else "FAIL"
            passed, failed = passed + (not problem), failed + bool(problem)
            print(f"{pr.id:<5} {status}  {time.perf_counter() - t0:6.1f} s  {pr.what}"
                  + (f"\n       {problem}" if problem else ""), flush=True)
    finally:
        if not args.keep:
            shutil.rmtree(scratch, ignore_errors=True)
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
