"""Batched complex eigenvalues: trackopt (its batch route, and jit + vmap) against numpy's stacked ``np.linalg.eigvals``.

Builds each config's state matrices (by default the ICE3 10-DOF pitch-plane model's, (N, 20, 20)) for N
random designs (every suspension, mass and geometry parameter scaled by an independent factor in
[0.7, 1.3]) with ``vmap(model.matrices)`` + ``vmap(state_space.state_space)``, then times on the same
matrices:

* trackopt batch: ``modal.complex_eigenvalues_batch`` from M, C, K (state matrix, eigenvalues, sorting;
  chunks of ``modal.EIG_BATCH_CHUNK``, each LAPACK call the first operation of its own program), checked
  bit for bit against the next column;
* trackopt vmap: ``jit(vmap(modal.complex_eigenvalues))`` from M, C, K, what a user's own jitted program
  does, warm (compile excluded), ``block_until_ready``;
* trackopt eigvals: ``jit(vmap(modal.state_eigenvalues))`` (unsorted) on the prebuilt A (the eigen-solve alone);
* numpy: ``np.linalg.eigvals(A)`` on the stacked A (the eigen-solve alone, the harder comparison);
* numpy from M, C, K: the same work as trackopt's first two columns written in numpy (the state matrix by a
  stacked ``np.linalg.solve``, ``eigvals``, the same order by ``np.lexsort``).

Each timing is the best of ``--repeat`` interleaved runs, as wall-clock and as CPU time of this
process (steadier on a shared machine; the batch route's CPU time exceeds its wall clock when it runs
on several cores). Prints one row per N. OpenBLAS runs on one thread
(``OPENBLAS_NUM_THREADS=1`` unless set): its threads do not speed up 20×20 problems, and they make
the CPU times of numpy's run meaningless.

Usage::

    python benchmarks/bench_eig.py [--sizes 1000 10000 100000] [--repeat 3] [--config configs/ice_source.yaml ...]

Several ``--config`` files run one after another (e.g. the 6-DOF bogie, the 10-DOF ICE and the 18-DOF
track_pads vehicle on its track: state dimensions 12, 20 and 36).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads OpenBLAS

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import trackopt  # noqa: E402
from trackopt import modal, state_space  # noqa: E402


def random_designs(model, n: int, seed: int = 0) -> dict:
    """Parameter dicts with leading axis n: each default scaled by U(0.7, 1.3), independently."""
    rng = np.random.default_rng(seed)
    return {k: jnp.asarray(v * rng.uniform(0.7, 1.3, n)) for k, v in model.params.items()}


def best_times(fns: dict, repeat: int) -> dict:
    """Best wall-clock and CPU (process) seconds of each no-argument callable, runs interleaved so that
    load from other processes hits every contender alike. CPU time is the steadier figure on a shared
    machine; all contenders here run on one thread."""
    best = {k: [np.inf, np.inf] for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            w0, c0 = time.perf_counter(), time.process_time()
            fn()
            w, c = time.perf_counter() - w0, time.process_time() - c0
            best[k] = [min(best[k][0], w), min(best[k][1], c)]
    return best


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--config", nargs="+",
                        default=[os.path.join(os.path.dirname(__file__), "..", "configs", "ice_source.yaml")])
    args = parser.parse_args(argv)
    for config in args.config:
        run_config(config, args.sizes, args.repeat)


def numpy_from_mck(M, C, K):
    """What a numpy user writes for the sorted eigenvalues of M q'' + C q' + K q = 0 (no massless DOFs):
    the state matrix [[0, I], [-M⁻¹K, -M⁻¹C]] by one stacked solve, eigvals, then trackopt's order
    (|λ| ascending, Im λ descending, Re λ ascending)."""
    n = M.shape[-1]
    sol = np.linalg.solve(M, np.concatenate([K, C], axis=-1))
    A = np.zeros(M.shape[:-2] + (2 * n, 2 * n))
    A[..., :n, n:] = np.eye(n)
    A[..., n:, :] = -sol
    lam = np.linalg.eigvals(A)
    order = np.lexsort((lam.real, -lam.imag, np.abs(lam)), axis=-1)
    return np.take_along_axis(lam, order, axis=-1)


def run_config(config, sizes, repeat) -> None:
    model = trackopt.load(config)
    n_massless = model.n_massless

    @jax.jit
    def system(params):
        mats = jax.vmap(model.matrices)(params)
        return mats.M, mats.C, mats.K

    state = jax.jit(jax.vmap(lambda M, C, K: state_space.state_space(M, C, K, n_massless)))
    eig_mck = jax.jit(jax.vmap(lambda M, C, K: modal.complex_eigenvalues(M, C, K, n_massless)))
    eig_a = jax.jit(jax.vmap(lambda A: modal.state_eigenvalues(A, sort=False)))

    print(f"{model.name}: {model.n_dof} DOF, state dimension {2 * model.n_dof - n_massless}; "
          f"jax {jax.__version__} on {jax.devices()[0].platform}, numpy {np.__version__}, {os.cpu_count()} cores")
    print("seconds, best of", repeat, "(wall clock / CPU time of this process); ratios of wall clock")
    cols = [("batch", "batch (M, C, K)"), ("full", "vmap (M, C, K)"), ("a", "vmap eigvals(A)"),
            ("np", "numpy eigvals(A)"), ("np_mck", "numpy (M, C, K)")]
    header = f"{'designs':>9} " + " ".join(f"{label:>17}" for _, label in cols) + (
        f" {'batch/np(A)':>11} {'batch/np(MCK)':>13} {'vmap/np(A)':>10}")
    print(header)
    print("-" * len(header))
    if n_massless:
        print("(massless DOFs: numpy's from-M, C, K column is left out)")
    for n in sizes:
        M, C, K = system(random_designs(model, n))
        A = state(M, C, K).block_until_ready()
        A_np = np.asarray(A)
        eig_a(A).block_until_ready()  # compile (the next two compile in their first, checked, runs)
        lam_all = np.asarray(eig_mck(M, C, K))
        if not np.array_equal(np.asarray(modal.complex_eigenvalues_batch(M, C, K, n_massless)), lam_all):
            raise AssertionError("complex_eigenvalues_batch differs from vmap(complex_eigenvalues)")
        M_np, C_np, K_np = (np.asarray(x) for x in (M, C, K))
        lam = lam_all[:64]
        check_same_spectra(lam, np.linalg.eigvals(A_np[:64]))
        fns = {"batch": lambda: modal.complex_eigenvalues_batch(M, C, K, n_massless).block_until_ready(),
               "full": lambda: eig_mck(M, C, K).block_until_ready(),
               "a": lambda: eig_a(A).block_until_ready(),
               "np": lambda: np.linalg.eigvals(A_np)}
        if not n_massless:
            check_same_spectra(lam, numpy_from_mck(M_np[:64], C_np[:64], K_np[:64]))
            fns["np_mck"] = lambda: numpy_from_mck(M_np, C_np, K_np)
        t = best_times(fns, repeat)
        cell = lambda k: f"{t[k][0]:>7.3f} / {t[k][1]:>7.3f}" if k in t else f"{'-':>17}"  # noqa: E731
        ratio = lambda a, b: f"{t[a][0] / t[b][0]:.2f}" if a in t and b in t else "-"  # noqa: E731
        print(f"{n:>9d} " + " ".join(f"{cell(k):>17}" for k, _ in cols)
              + f" {ratio('batch', 'np'):>11} {ratio('batch', 'np_mck'):>13} {ratio('full', 'np'):>10}", flush=True)
        del M, C, K, A, A_np, M_np, C_np, K_np, lam_all


def check_same_spectra(lam_trackopt, lam_numpy):
    """Both give the same multiset of eigenvalues per design (sorted by |λ| then Im λ; repeated
    roots agree to rounding, so their order does not matter)."""
    for a, b in zip(lam_trackopt, lam_numpy):
        a = a[np.lexsort((a.imag, np.abs(a)))]
        b = b[np.lexsort((b.imag, np.abs(b)))]
        if not np.allclose(a, b, rtol=1e-8, atol=1e-8 * np.abs(b).max()):
            raise AssertionError("trackopt and numpy spectra differ")


if __name__ == "__main__":
    main()
