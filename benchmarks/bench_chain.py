"""How a design run's cost grows with model size: an N-body chain.

N bodies of 5 t in a vertical chain (body 0 on the track through a 4 MN/m, 30 kN·s/m primary; each next
body on the one before through k_link, c_link), the link spring and damper as the design variables, the
RMS acceleration of the last body on FRA class 4 at 120 km/h as the objective, resonance avoidance of
the first mode, ζ ≥ 0.02 and stability as constraints, 128 frequencies, 2 starts, 3 × 30 iterations.
Each size runs ``python -m trackopt.optimize`` in a fresh process with an empty compilation cache (what a
user's first run costs), and the table prints wall time, peak memory and the ratios between sizes side
by side. The target: 50 bodies within 2 GB and a few minutes on a 2-core machine (a model of that size
must fit a laptop); the current figures are in benchmarks/README.md.

    python benchmarks/bench_chain.py [N ...]        # default 10 25 50
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time

import yaml


def chain_config(n: int) -> dict:
    """The N-body chain (see the module docstring) as a config mapping."""
    bodies = {f"b{i}": {"dofs": ["z"], "mass": "5 t"} for i in range(n)}
    elements = {"primary": {"from": "b0", "to": "track", "k": "k_prim", "c": "c_prim"}}
    for i in range(1, n):
        elements[f"link{i}"] = {"from": f"b{i}", "to": f"b{i - 1}", "k": "k_link", "c": "c_link"}
    return {
        "name": f"{n}-body chain",
        "vehicle": {"parameters": {"k_prim": "4 MN/m", "c_prim": "30 kN*s/m", "k_link": "2 MN/m",
                                   "c_link": "20 kN*s/m"},
                    "bodies": bodies, "inputs": {"track": {"x": 0}}, "elements": elements},
        "scenario": {"speed": {"nominal": "120 km/h", "min": "40 km/h", "max": "120 km/h"},
                     "excitations": [{"name": "joints", "wavelength": "20 m", "harmonics": [1]}],
                     "track_spectrum": "fra4"},
        "design": {"variables": {"k_link": {"min": "0.5 MN/m", "max": "8 MN/m"},
                                 "c_link": {"min": "5 kN*s/m", "max": "100 kN*s/m"}},
                   "objective": [{"type": "rms", "output": {"acceleration": f"b{n - 1}"}}],
                   "constraints": [{"type": "resonance_avoidance", "modes": [1], "frequency": "undamped"},
                                   {"type": "min_damping_ratio", "min": 0.02}, {"type": "stability"}],
                   "frequencies": {"min": "0.1 Hz", "max": "30 Hz", "points": 128},
                   "optimizer": {"method": "lbfgs", "starts": 2, "seed": 0, "outer_iterations": 3,
                                 "inner_iterations": 30}},
    }


def run(n: int, work: str) -> dict:
    """One cold ``optimize`` run of the n-body chain: wall time (s), peak RSS (GB), exit code."""
    path = os.path.join(work, f"chain{n}.yaml")
    with open(path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(chain_config(n), fh, sort_keys=False)
    env = dict(os.environ, TRACKOPT_CACHE=os.path.join(work, f"cache{n}"), MPLBACKEND="Agg")
    t = time.perf_counter()
    # a child per size, so that getrusage's peak of the children is this run's peak
    code = (f"import resource, subprocess, sys; r = subprocess.run([sys.executable, '-m', 'trackopt.optimize', "
            f"{path!r}, '--out', {os.path.join(work, f'out{n}')!r}]); "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(r.returncode)")
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    rss_kb = int(proc.stdout.strip().splitlines()[-1]) if proc.stdout.strip() else 0
    return {"n": n, "wall_s": wall, "rss_gb": rss_kb / 1e6, "rc": proc.returncode, "stderr": proc.stderr[-300:]}


def main(sizes=(10, 25, 50)):
    with tempfile.TemporaryDirectory() as work:
        rows = []
        for n in sizes:
            r = run(n, work)
            rows.append(r)
            print(f"{n:4d} bodies: {r['wall_s']:7.1f} s wall, {r['rss_gb']:5.2f} GB peak, exit {r['rc']}", flush=True)
            if r["rc"] != 0:
                print(r["stderr"])
    first = rows[0]
    print(f"\n{'bodies':>6} {'wall s':>8} {'peak GB':>8} {'time / ' + str(first['n']):>10} {'bodies / ' + str(first['n']):>10}")
    for r in rows:
        print(f"{r['n']:6d} {r['wall_s']:8.1f} {r['rss_gb']:8.2f} {r['wall_s'] / first['wall_s']:10.2f} "
              f"{r['n'] / first['n']:10.2f}")
    big = [r for r in rows if r["n"] >= 50]
    for r in big:
        print(f"{r['n']} bodies: {'within' if r['rss_gb'] <= 2.0 else 'ABOVE'} the 2 GB target")
    return 0 if all(r["rc"] == 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main(tuple(int(a) for a in sys.argv[1:]) or (10, 25, 50)))
