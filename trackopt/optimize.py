"""``python -m trackopt.optimize CONFIG [--out DIR] [--seed N] [--starts N] [--check-gradients]``.

Tunes the suspension parameters named in the config's ``design:`` section so that resonances leave the
excited bands while the objective (body transmissibility, RMS acceleration, ride comfort) falls. A thin
shell over :func:`trackopt.design.optimize`.
"""

from __future__ import annotations

import argparse
import os
import sys

from .cli import run
from .io import check_out_dir, enable_compilation_cache

__all__ = ['build_parser', 'check_memory', 'main']


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m trackopt.optimize", description=__doc__.splitlines()[2].strip())
    p.add_argument("config", help="YAML config with a design: section")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/<config name>)")
    p.add_argument("--seed", type=int, help="seed of the multi-start sample (default: the config's, else 0)")
    p.add_argument("--starts", type=int, help="number of starts run together (default: the config's, else 8)")
    p.add_argument("--check-gradients", action="store_true",
                   help="compare gradients with finite differences at the baseline and exit")
    return p


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def check_memory(pr, n_starts: int, limit=None) -> int:
    """A conservative estimate (bytes) of one value-and-gradient evaluation of every start, refused with a
    one-line ConfigError when it exceeds the machine's memory (``limit``: bytes, default the physical memory).

    Per start and load case: the dynamic stiffness and its input columns, ``n² + n·m`` complex (16-byte)
    numbers, at every frequency point (:attr:`Problem.frequency_points`), held for the value, its tangent
    and the reverse pass (× 3, × 2 for a solution beside its matrix), as the study limits count a chunk."""
    from .errors import ConfigError
    from .study.limits import memory_limit

    model = pr.model
    n, m = model.n_dof, max(len(model.network.inputs), 1)
    need = int(n_starts) * pr.n_cases * 3 * 2 * 16 * (n * n + n * m) * pr.frequency_points
    if limit is None:
        known = memory_limit()
        limit = known[0] if known else None
    if limit is not None and need > limit:
        exc = ConfigError("design.optimizer.starts", f"{n_starts} starts of this {n}-DOF model over "
                          f"{pr.n_cases} load case(s) and {pr.frequency_points} frequency points need about "
                          f"{need / 1e9:.1f} GB, more than the {limit / 1e9:.1f} GB of memory here: use fewer starts (--starts) "
                          "or fewer design.frequencies points")
        raise exc.with_source(model.source) if model.source else exc
    return need


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.starts is not None and args.starts < 1:
        parser.error("--starts must be at least 1")
    if args.seed is not None and not -2**63 <= args.seed < 2**63:
        parser.error(f"--seed must be a 64-bit integer (|seed| < 2^63), got {str(args.seed)[:30]}")
    from .config import load
    from .design import problem

    enable_compilation_cache()  # before the config: loading it compiles the model's matrices
    model = load(args.config)
    pr = problem(model)
    if args.check_gradients:
        from .design import check_gradients, gradient_summary

        _say("checking gradients against central finite differences at the baseline ...")
        rows = check_gradients(pr)
        print(f"{'function':<60} {'variable':<12} {'analytic':>13} {'finite diff':>13} {'rel error':>10}")
        for r in rows:
            print(f"{r['function'][:60]:<60} {r['variable']:<12} {r['analytic']:>13.6g} {r['fd']:>13.6g} "
                  f"{r['rel_error']:>10.2e}")
        lines, ok = gradient_summary(rows)
        print("\n".join(lines))
        if not ok:
            return 1
        return 0

    from .design import optimize

    out = args.out or os.path.join("out", os.path.splitext(os.path.basename(args.config))[0])
    check_out_dir(out)  # before the work: an optimum is never lost to an unwritable --out
    n_starts = args.starts or pr.starts
    check_memory(pr, n_starts)  # before compiling: a job that cannot fit is refused with its numbers
    if model.n_dof > 40:
        _say(f"note: a {model.n_dof}-DOF model compiles for minutes on first use (a 50-body chain: ~5 min on "
             "2 cores, benchmarks/bench_chain.py); the compilation cache makes reruns faster")
    _say(f"optimising {len(pr.variables)} variables, {len(pr.constraint_labels)} constraint entries, "
         f"{pr.n_cases} load case(s), {n_starts} starts (compiling on first use) ...")

    def progress(entry):
        _say(f"  outer {entry['outer']:>2}/{pr.driver.outer_iterations}: objective {entry['objective']:.6g}, "
             f"max violation {entry['max_violation']:.2e}, feasible starts {entry['feasible_starts']}/{n_starts}")

    try:
        result = optimize(model, seed=args.seed, starts=args.starts, progress=progress, problem=pr)
    except KeyboardInterrupt:
        _say("interrupted before the first outer iteration finished: no design to report, nothing written")
        return 130
    print(result.table())
    result.save(out, progress=_say)
    if result.result.interrupted:
        _say("interrupted: the best design found so far was written")
        return 130
    return 0


if __name__ == "__main__":
    run(main)
