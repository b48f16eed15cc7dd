"""Gradient cost against forward cost of the design objective and constraints (target: ≤ 4×, the
cost of a reverse-mode gradient over the forward pass that makes gradient-based design pay off).

For each config's design problem, on the optimiser's starts (``design.optimizer.starts``, the baseline
and a Latin hypercube), times side by side in one process, warm (compile excluded, reported apart):

* forward: ``jit(vmap(objective_and_constraints))`` — f and every constraint g of every start;
* value and gradient: ``jit(vmap(value_and_grad(L)))`` of the PHR augmented Lagrangian
  ``L = f + Σ(max(0, λ + ρ g)² − λ²) / 2ρ`` with f and g as auxiliary outputs: the program the L-BFGS
  optimiser runs at every evaluation (``trackopt.design.optimizer``), in the same unconstrained
  coordinates z (θ = the box's map of z);
* the ratio of the two: the cost of the gradient in units of one forward evaluation (reverse mode,
  whatever the number of variables; the target is ≤ 4).

Each timing is the best of ``--repeat`` interleaved calls.

    python benchmarks/bench_gradient.py [--repeat 20] [configs/ice_source.yaml configs/paper_wagon.yaml ...]
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

import trackopt
from trackopt import design
from trackopt._compile.flags import program_options
from trackopt.design import Box, sample_starts


def _best(fn, repeat):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t)
    return best


def _timed(fn):
    t = time.perf_counter()
    jax.block_until_ready(fn())
    return time.perf_counter() - t


def measure(path, repeat):
    model = trackopt.load(path)
    pr = design.problem(model)
    box = Box(*pr.bounds)
    starts = sample_starts(box, pr.starts, pr.seed, first=pr.start_theta)
    z = jnp.asarray(np.stack([box.to_unconstrained(s) for s in starts]))

    def fg(zz):
        f, g = pr.objective_and_constraints(box.to_physical(zz))
        return f, jnp.atleast_1d(g)

    def lagrangian(zz, lam, rho):
        f, g = fg(zz)
        shifted = jnp.maximum(0.0, lam + rho * g)
        return f + jnp.sum(shifted**2 - lam**2) / (2.0 * rho), (f, g)

    # compiled as the optimiser compiles its evaluation (program_options), the forward program alike
    options = program_options()
    forward = jax.jit(jax.vmap(fg), compiler_options=options)
    vg = jax.jit(jax.vmap(jax.value_and_grad(lagrangian, has_aux=True)), compiler_options=options)
    n_con = int(jnp.atleast_1d(fg(z[0])[1]).shape[0])
    lam = jnp.full((z.shape[0], n_con), 0.5)
    rho = jnp.full((z.shape[0],), 10.0)

    c_fwd = _timed(lambda: forward(z))
    c_vg = _timed(lambda: vg(z, lam, rho))
    (_, (f_vg, _)), _ = vg(z, lam, rho)
    f_fwd, _ = forward(z)
    if not np.allclose(np.asarray(f_vg), np.asarray(f_fwd), rtol=1e-10, atol=0.0):
        raise AssertionError("forward and value-and-gradient programs disagree on f")
    t_fwd, t_vg = np.inf, np.inf
    for _ in range(repeat):  # interleaved, so that load from other processes hits both alike
        t_fwd = min(t_fwd, _best(lambda: forward(z), 1))
        t_vg = min(t_vg, _best(lambda: vg(z, lam, rho), 1))
    return dict(name=model.name, n_var=len(pr.variables), n_con=n_con, starts=z.shape[0],
                cases=pr.n_cases, points=pr.frequency_points, c_fwd=c_fwd, c_vg=c_vg, t_fwd=t_fwd, t_vg=t_vg)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("configs", nargs="*", default=["configs/ice_source.yaml", "configs/paper_wagon.yaml",
                                                   "configs/track_pads.yaml"])
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args(argv)
    print(f"jax {jax.__version__} on {jax.devices()[0].platform}; best of {args.repeat} warm calls; "
          "compile = first call (trace + compile, or a cache load)")
    header = (f"{'problem':<34} {'vars':>4} {'cons':>4} {'starts':>6} {'forward ms':>10} {'f+grad ms':>10} "
              f"{'ratio':>6} {'compile fwd s':>13} {'compile grad s':>14}")
    print(header)
    print("-" * len(header))
    for path in args.configs:
        r = measure(path, args.repeat)
        print(f"{r['name'][:34]:<34} {r['n_var']:>4} {r['n_con']:>4} {r['starts']:>6} {1e3 * r['t_fwd']:>10.2f} "
              f"{1e3 * r['t_vg']:>10.2f} {r['t_vg'] / r['t_fwd']:>6.2f} {r['c_fwd']:>13.1f} {r['c_vg']:>14.1f}",
              flush=True)
    print("ratio = value-and-gradient time / forward time (target ≤ 4)")


if __name__ == "__main__":
    main()
