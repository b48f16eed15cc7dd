"""Where the main job's time goes, cold and warm: each phase, and in each phase JAX's tracing, lowering
and XLA's compilation (or reading the compilation cache).

Runs the steps of ``python -m trackopt.optimize CONFIG`` (load the config, build the design problem,
optimise, print the report, save it) in a fresh process twice: first with an empty compilation cache
(a user's first run), then with the cache that run left (every later run). Times come from
``jax.monitoring``'s event spans (``/jax/core/compile/jaxpr_trace_duration``,
``.../jaxpr_to_mlir_module_duration``, ``.../backend_compile_duration``, the last also when the executable
comes from the cache; ``/jax/compilation_cache/cache_retrieval_time_sec`` for the reads), split over the
phases with each instant counted once (nested jits; a program compiled while another is traced counts
as compiling; a cache read is not counted as compiling), so the columns add up. "other" is the rest of a
phase: running the compiled programs, NumPy, matplotlib and Python. The imports are timed from the start
of the process. Also printed: the programs that took longest to compile, and the optimiser's runs of
its batched value and gradient.

    python benchmarks/profile_main_job.py [configs/ice.yaml] [--top 6]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

T_START = time.time()  # before any import of JAX or trackopt (in the child: its imports are a phase)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EVENTS = {"trace": "/jax/core/compile/jaxpr_trace_duration",
          "lower": "/jax/core/compile/jaxpr_to_mlir_module_duration",
          "compile": "/jax/core/compile/backend_compile_duration"}
RETRIEVAL = "/jax/compilation_cache/cache_retrieval_time_sec"


def exclusive(spans: dict, lo: float, hi: float) -> dict:
    """Seconds of [lo, hi] inside each kind of span (``spans``: kind -> [(start, end)]), each instant counted
    once, for the first kind in the order of ``spans`` that covers it (a program compiled while another is
    traced counts as compiling). A sweep over the span ends: a test file's import can hold thousands."""
    kinds = list(spans)
    events = sorted((t, step, r) for r, k in enumerate(kinds) for s, e in spans[k]
                    if min(e, hi) > max(s, lo) for t, step in ((max(s, lo), 1), (min(e, hi), -1)))
    active = [0] * len(kinds)
    out = dict.fromkeys(kinds, 0.0)
    last = None
    for t, step, r in events:
        if last is not None and t > last:
            first = next((i for i, a in enumerate(active) if a), None)
            if first is not None:
                out[kinds[first]] += t - last
        active[r] += step
        last = t
    return out


def child(config: str, out: str) -> None:
    """One run of the main job's steps, with phase marks; prints one JSON line."""
    import jax.monitoring as monitoring

    spans = {k: [] for k in EVENTS}
    reads, compiles, traces = [], [], []
    by_event = {v: k for k, v in EVENTS.items()}

    def on_span(event, start, end, **kw):
        kind = by_event.get(event)
        if kind is not None:
            spans[kind].append((start, end))
            if kind == "compile":
                compiles.append((end - start, kw.get("fun_name", "?")))
            elif kind == "trace":
                traces.append((end - start, kw.get("fun_name", "?")))

    def on_duration(event, duration, **kw):
        if event == RETRIEVAL:
            now = time.time()
            reads.append((now - duration, now))

    monitoring.register_event_time_span_listener(on_span)
    monitoring.register_event_duration_secs_listener(on_duration)

    import trackopt  # the CLI's imports: trackopt, JAX and the XLA flags

    trackopt.configure_xla_cpu(fast_compile=True)  # as the CLI's entry point does (trackopt.cli.run)
    from trackopt.design import optimize, problem
    from trackopt.cli import enable_compilation_cache

    marks = [("imports", T_START)]
    marks.append(("config", time.time()))
    enable_compilation_cache()  # as the CLI does: before the config, whose loading compiles the matrices
    model = trackopt.load(config)
    marks.append(("design problem", time.time()))
    pr = problem(model)
    marks.append(("optimiser: first outer iteration", time.time()))

    def progress(entry):
        if entry["outer"] == 1:
            marks.append(("optimiser: the other outer iterations", time.time()))

    result = optimize(model, progress=progress, problem=pr)
    marks.append(("report table", time.time()))
    result.table()  # what the CLI prints
    marks.append(("saving: report, figures, result.json", time.time()))
    result.save(out, progress=lambda _msg: None)
    marks.append(("end", time.time()))
    phases = []
    for (name, lo), (_, hi) in zip(marks[:-1], marks[1:]):
        row = {"phase": name, "wall": hi - lo}
        # cache reads are part of the compile spans; compiling inside a trace counts as compiling
        row.update(exclusive({"cache reads": reads, "compile": spans["compile"], "lower": spans["lower"],
                               "trace": spans["trace"]}, lo, hi))
        phases.append(row)
    r = result.result
    print(json.dumps({"phases": phases, "compiles": sorted(compiles, reverse=True),
                      "traces": sorted(traces, reverse=True)[:20],
                      "evaluations": r.evaluations, "program_calls": r.program_calls,
                      "objective": r.objective}))


def _run_child(config: str, cache: str, out: str) -> dict:
    env = dict(os.environ, TRACKOPT_CACHE=cache, MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", config, "--out", out],
                          env=env, capture_output=True, text=True, cwd=ROOT)
    if proc.returncode != 0:
        raise SystemExit(f"the main job failed (exit {proc.returncode}): {proc.stderr.strip()[-800:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _print(kind: str, res: dict, top: int) -> None:
    cols = ("wall", "trace", "lower", "compile", "cache reads")  # exclusive: they add up with 'other'
    print(f"\n{kind}: {sum(p['wall'] for p in res['phases']):.1f} s; {res['evaluations']} evaluations in "
          f"{res['program_calls']} runs of the batched value and gradient; objective {res['objective']:.12g}")
    print(f"  {'phase':<40}" + "".join(f"{c:>12}" for c in cols) + f"{'other':>10}")
    total = {c: 0.0 for c in cols}
    for p in res["phases"]:
        other = p["wall"] - sum(p[c] for c in cols[1:])
        print(f"  {p['phase']:<40}" + "".join(f"{p[c]:>12.2f}" for c in cols) + f"{other:>10.2f}")
        for c in cols:
            total[c] += p[c]
    other = total["wall"] - sum(total[c] for c in cols[1:])
    print(f"  {'total':<40}" + "".join(f"{total[c]:>12.2f}" for c in cols) + f"{other:>10.2f}")
    print(f"  the longest traces (a jit inside another counts in both): "
          + ", ".join(f"{name} {d:.2f} s" for d, name in res["traces"][:top]))
    comp = res["compiles"]
    print(f"  {len(comp)} programs compiled or read from the cache ({sum(d for d, _ in comp):.1f} s); the longest:")
    for d, name in comp[:top]:
        print(f"    {d:7.2f} s  {name}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default="configs/ice.yaml")
    ap.add_argument("--top", type=int, default=6, help="programs to list by compile time (default 6)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.config, args.out)
        return
    with tempfile.TemporaryDirectory() as work:
        cache = os.path.join(work, "cache")
        cold = _run_child(args.config, cache, os.path.join(work, "out_cold"))
        warm = _run_child(args.config, cache, os.path.join(work, "out_warm"))
    print(f"{args.config}: phases of the main job (seconds; trace, lower and compile are the unions of JAX's "
          "event spans in each phase)")
    _print("cold (empty compilation cache)", cold, args.top)
    _print("warm (the cache the cold run left)", warm, args.top)


if __name__ == "__main__":
    main()
