"""The main job, cold and warm, against another revision of trackopt side by side.

Runs ``python -m trackopt.optimize CONFIG`` per checkout, each in a fresh process: first with an empty
compilation cache (a user's first run), then ``--warm`` times with the cache that run left (every later
run), the two checkouts in turn. The
other revision (``--ref``, default ``HEAD``) is checked out into a temporary git worktree and imported
from there (``PYTHONPATH``), so both run on this interpreter and its packages.
Printed side by side: the process's wall time, the optimiser's wall time and time to the first outer
iteration (from ``result.json``), evaluations and runs of the compiled evaluation, the objective, and
the ratios.

    python benchmarks/bench_main_job.py [--ref REV] [--warm N] [configs/ice.yaml]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_once(src: str, config: str, cache: str, out: str) -> dict:
    """One ``optimize`` run with the package at ``src``: wall time and the figures of its result.json."""
    env = dict(os.environ, TRACKOPT_CACHE=cache, MPLBACKEND="Agg", PYTHONPATH=src)
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "trackopt.optimize", config, "--out", out], env=env,
                          capture_output=True, text=True, cwd=src)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"optimize failed in {src} (exit {proc.returncode}): {proc.stderr.strip()[-500:]}")
    with open(os.path.join(out, "result.json"), encoding="utf-8") as fh:
        res = json.load(fh)
    return {"wall": wall, "optimiser": res.get("wall_time_s", float("nan")),
            "first": res.get("time_to_first_iteration_s", float("nan")), "evaluations": res["evaluations"],
            "calls": res.get("program_calls", "-"), "objective": res["optimized"]["objective"]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default="configs/ice.yaml")
    ap.add_argument("--ref", default="HEAD", help="the revision to compare with (default HEAD)")
    ap.add_argument("--warm", type=int, default=2, help="warm runs of each tree, in turn (default 2; the best counts)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as work:
        ref_src = os.path.join(work, "ref")
        subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", ref_src, args.ref], check=True,
                       capture_output=True)
        try:
            rows = {}
            trees = (("this tree", ROOT), (f"ref {args.ref}", ref_src))
            # interleaved (both cold runs, then the warm runs in turn), so that the machine's drift in speed
            # hits both trees alike; the best warm run of each counts
            runs = [("cold", t) for t in trees] + [("warm", t) for _ in range(args.warm) for t in trees]
            for i, (kind, (name, src)) in enumerate(runs):
                cache = os.path.join(work, f"cache-{trees.index((name, src))}")
                r = run_once(src, args.config, cache, os.path.join(work, f"out-{i}"))
                if (name, kind) not in rows or r["wall"] < rows[(name, kind)]["wall"]:
                    rows[(name, kind)] = r
                print(f"{name:>14} {kind}: {r['wall']:6.1f} s wall, optimiser {r['optimiser']:6.1f} s, first "
                      f"outer {r['first']:5.1f} s, {r['evaluations']} evaluations in {r['calls']} program runs, objective "
                      f"{r['objective']:.9g}", flush=True)
        finally:
            subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", ref_src], capture_output=True)
    this, ref = "this tree", f"ref {args.ref}"
    print(f"\n{'':>6} {'wall (ref / this)':>20} {'optimiser':>12} {'first outer':>12} {'evaluations':>14} {'program runs':>14}")
    for kind in ("cold", "warm"):
        a, b = rows[(this, kind)], rows[(ref, kind)]
        print(f"{kind:>6} {b['wall'] / a['wall']:19.2f}× {b['optimiser'] / a['optimiser']:11.2f}× "
              f"{b['first'] / a['first']:11.2f}× {b['evaluations']:>6} / {a['evaluations']:<6} {b['calls']:>6} / {a['calls']:<6}")
    rel = abs(rows[(this, 'cold')]['objective'] - rows[(ref, 'cold')]['objective']) / abs(rows[(ref, 'cold')]['objective'])
    print(f"objective: relative difference {rel:.1e} (the bar: 1e-6, the optimiser's own tolerance)")


if __name__ == "__main__":
    main()
