"""Benchmark: the track models of trackopt.superstructure against numpy/scipy doing the same maths.

    python benchmarks/bench_track.py [--designs 10000] [--freqs 512] [--numpy-designs 200] [--quick]

(i) Coupled vehicle–track FRF. The ICE3 coach (configs/ice_source.yaml, 10 DOF, wheels on contact springs) on the
    continuous Euler rail by receptance coupling (``coupled_track_frf``: the four wheel forces per m of
    profile at 300 km/h, 512 frequencies 0.6–160 Hz), batched over N track designs with k_pad ~ log-U(100,
    1000) MN/m and k_b ~ log-U(40, 200) MN/m per rail seat (60E1, ballasted preset otherwise). Per design the
    reduction is the peak |ΔQ_i| over frequency of each wheel (N, 4); the full FRFs (N, 512, 4) are also
    timed, on the first 2000 designs (scaled to N).

    * trackopt: ``jax.jit`` of ``batch_map`` (chunks of ``jax.vmap``), warm (compilation timed separately),
      ``block_until_ready``, best of ``--repeat``. The vehicle parameters are the same for every design, so
      vmap leaves the vehicle's FRF unbatched (it is not recomputed per design).
    * numpy, per design: the same maths in a Python loop over designs, each vectorised over the
      frequencies: the vehicle's dynamic stiffness Z(ω) = K − ω²M + iωC stacked (512, 10, 10) and
      ``np.linalg.solve`` for the wheel-load FRF H_Q, the rail receptance by the same closed form (roots
      of EI ξ⁴ + S = 0), A = α(|x_i − x_j|)/2 and the 4×4 solve (I + A H_Q) u = r, ΔQ = H_Q u.
    * numpy, vehicle hoisted: the same with H_Q solved once outside the design loop (what vmap does).
    Both numpy variants are timed on ``--numpy-designs`` designs and scaled linearly to N (marked *).

(ii) Discrete rail: ``discrete_track(n_sleepers=120, elements_per_bay=6, beam="timoshenko")`` point
    receptance at mid-span over 512 frequencies 20–3000 Hz (721 nodes, 1442 DOFs; periodic absorbing ends).
    trackopt: compile time (first call) and warm run time. Reference: the same system assembled in numpy
    from ``element_matrices`` (rail elements, the two-layer seat stiffness at every sleeper node and the
    periodic end terminations by the same cell doubling), solved per frequency with
    ``scipy.linalg.solve_banded`` (bandwidth 3 + 3), and with a dense ``np.linalg.solve`` on
    ``--dense-freqs`` frequencies scaled to 512 (marked *).

``--quick`` runs N = 1000, 50 numpy designs, 2 dense frequencies, one repeat and skips the full-FRF variant (< 60 s).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import trackopt  # noqa: E402
from trackopt.frequency import batch_map  # noqa: E402
from trackopt.assembly import wheel_positions  # noqa: E402
from trackopt.superstructure import (coupled_track_frf, discrete_track, element_matrices,  # noqa: E402
                                     track_parameters, wheel_load_outputs)

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def _timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def best(fn, repeat):
    return min(_timed(fn)[0] for _ in range(repeat))


# ------------------------------------------------------------------------------------------ (i) coupled FRF
def track_designs(n, seed=0):
    rng = np.random.default_rng(seed)
    kp = np.exp(rng.uniform(np.log(100e6), np.log(1000e6), n))
    kb = np.exp(rng.uniform(np.log(40e6), np.log(200e6), n))
    return kp, kb


def np_receptance_euler(tp, w, x):
    """Point/transfer receptance of the infinite Euler rail on the two-layer support (numpy port of
    trackopt.superstructure.continuous.receptance for beam="euler"): (nw,) × (...) -> (nw, ...)."""
    w = w[:, None]
    kp = tp["k_pad"] + 1j * w * tp["c_pad"]
    zb = tp["k_b"] + 1j * w * tp["c_b"] - tp["m_s"] * w * w
    S = kp * zb / (kp + zb) / tp["d"] - tp["m_r"] * w * w
    a, b, c = tp["EI"], 0.0 * S, S
    sd = np.sqrt(b * b - 4.0 * a * c)
    sd = np.where(np.real(np.conj(b) * sd) >= 0.0, sd, -sd)
    t = -0.5 * (b + sd)
    z1, z2 = t / a, c / t
    q1, q2 = np.sqrt(-z1), np.sqrt(-z2)
    q1 = np.where((q1.real == 0) & (q1.imag < 0), -q1, q1)
    q2 = np.where((q2.real == 0) & (q2.imag < 0), -q2, q2)
    x = np.abs(np.asarray(x, float)).reshape(1, -1)
    alpha = (np.exp(-q1 * x) / q1 - np.exp(-q2 * x) / q2) / (2.0 * a * (z1 - z2))
    return alpha


def np_vehicle_frf(mats, om, w):
    """Wheel-load FRF per unit input (nw, p, m): np.linalg.solve of Z(ω) stacked over ω."""
    M, C, K, Mu, Cu, Ku = mats
    Cq, Cv, Ca, Dq, Dv, Da = om
    ww = w[:, None, None]
    Z = K[None] - ww**2 * M[None] + 1j * ww * C[None]                 # (nw, n, n)
    F = Ku[None] + 1j * ww * Cu[None] - ww**2 * Mu[None]               # (nw, n, m)
    Q = np.linalg.solve(Z, F)                                          # (nw, n, m)
    crow = Cq[None] + 1j * ww * Cv[None] - ww**2 * Ca[None]            # (nw, p, n)
    drow = Dq[None] + 1j * ww * Dv[None] - ww**2 * Da[None]            # (nw, p, m)
    return crow @ Q + drow


def np_coupled(hq, tp, w, x, V):
    dx = np.abs(x[:, None] - x[None, :])
    A = np_receptance_euler(tp, w, dx.ravel()).reshape(len(w), len(x), len(x)) / 2.0
    r = np.exp(1j * w[:, None] * x[None, :] / V)
    u = np.linalg.solve(np.eye(len(x))[None] + A @ hq, r[..., None])[..., 0]
    return np.einsum("wqm,wm->wq", hq, u)


def bench_coupled(args):
    model = trackopt.load(os.path.join(ROOT, "configs", "ice_source.yaml"))
    p = model.params
    wo = wheel_load_outputs(model)
    tp0 = track_parameters("60E1", "ballasted")
    V = 300 / 3.6
    w = 2 * np.pi * np.geomspace(0.6, 160.0, args.freqs)
    wj = jnp.asarray(w)

    def one_full(kp, kb):
        return coupled_track_frf(model, wo, p, dict(tp0, k_pad=kp, k_b=kb), V, wj, wheel_outs=wo).wheel_force

    def one_peak(kp, kb):
        return jnp.max(jnp.abs(one_full(kp, kb)), axis=0)

    peak = jax.jit(lambda a, b: batch_map(one_peak, a, b, chunk_size=args.chunk))
    full = jax.jit(lambda a, b: batch_map(one_full, a, b, chunk_size=args.chunk))
    N = args.designs
    kp, kb = (jnp.asarray(v) for v in track_designs(N))
    t_compile, peaks_all = _timed(lambda: peak(kp, kb).block_until_ready())
    t_jax = best(lambda: peak(kp, kb).block_until_ready(), args.repeat)
    n_full = min(N, 2000)  # the full FRFs (n_full, nf, 4) complex: 65 MB at 2000 × 512
    t_full = float("nan")
    if not args.quick:  # a second compilation (~10 s)
        kp_f, kb_f = kp[:n_full], kb[:n_full]
        full0 = np.asarray(full(kp_f, kb_f)[0])
        t_full = best(lambda: full(kp_f, kb_f).block_until_ready(), args.repeat)

    # numpy on a subset
    n_np = min(args.numpy_designs, N)
    kp_n, kb_n = (np.asarray(v)[:n_np] for v in (kp, kb))
    m = model.matrices(p)
    mats = tuple(np.asarray(a) for a in (m.M, m.C, m.K, m.M_u, m.C_u, m.K_u))
    om = tuple(np.asarray(a) for a in wo.matrices(p))
    x = np.asarray(wheel_positions(model.network, p))

    def numpy_per_design():
        return np.stack([np.max(np.abs(np_coupled(np_vehicle_frf(mats, om, w), dict(tp0, k_pad=a, k_b=b), w, x, V)),
                                axis=0) for a, b in zip(kp_n, kb_n)])

    def numpy_hoisted():
        hq = np_vehicle_frf(mats, om, w)
        return np.stack([np.max(np.abs(np_coupled(hq, dict(tp0, k_pad=a, k_b=b), w, x, V)), axis=0)
                         for a, b in zip(kp_n, kb_n)])

    t_np1, ref = _timed(numpy_per_design)
    t_np2 = best(numpy_hoisted, 1)
    got = np.asarray(peaks_all)[:n_np]
    full_ref = np_coupled(np_vehicle_frf(mats, om, w), dict(tp0, k_pad=kp_n[0], k_b=kb_n[0]), w, x, V)
    s1, s2 = t_np1 / n_np * N, t_np2 / n_np * N
    print(f"\n== (i) coupled_track_frf: ICE3 wheel forces on the continuous rail, {args.freqs} frequencies, "
          f"N = {N} track designs (k_pad, k_b random), chunk {args.chunk} ==")
    full_txt = "" if args.quick else (f"; full FRF of design 0 "
                                      f"{np.max(np.abs(full0 - full_ref)) / np.max(np.abs(full_ref)):.1e}")
    print(f"agreement with numpy on {n_np} designs: peak |ΔQ| max rel. diff "
          f"{np.max(np.abs(got - ref) / np.abs(ref)):.1e}{full_txt}")
    print(f"{'method':<44} {'time for N [s]':>15} {'designs/s':>12} {'ratio vs trackopt':>18}")
    print(f"{'trackopt jit + batch_map(vmap), peak |ΔQ|':<44} {t_jax:>15.3f} {N / t_jax:>12.0f} {1.0:>18.1f}")
    t_full_n = t_full / n_full * N
    mark = "*" if n_full < N else " "
    if not args.quick:
        print(f"{'trackopt, full FRFs (N, %d, 4) returned' % args.freqs:<44} {t_full_n:>14.3f}{mark} "
              f"{N / t_full_n:>12.0f} {t_full_n / t_jax:>18.1f}")
    print(f"{'numpy, vehicle solve per design':<44} {s1:>14.2f}* {N / s1:>12.0f} {s1 / t_jax:>18.1f}")
    print(f"{'numpy, vehicle FRF hoisted out of the loop':<44} {s2:>14.2f}* {N / s2:>12.0f} {s2 / t_jax:>18.1f}")
    full_txt = "" if args.quick else f", full FRFs on {n_full} ({t_full:.3f} s)"
    print(f"trackopt compile + first run: {t_compile:.2f} s. * numpy timed on {n_np} designs "
          f"({t_np1:.2f} s and {t_np2:.2f} s){full_txt}, scaled linearly to N.")


# ------------------------------------------------------------------------------------------ (ii) discrete rail
def _inv2(A):
    a, b, c, d = A[..., 0, 0], A[..., 0, 1], A[..., 1, 0], A[..., 1, 1]
    r = 1.0 / (a * d - b * c)
    return np.stack([np.stack([d * r, -b * r], -1), np.stack([-c * r, a * r], -1)], -2)


def _join(X, Y, extra):
    A, B, C = X
    A2, B2, C2 = Y
    S = _inv2(C + A2 + extra)
    Bt, B2t = np.swapaxes(B, -1, -2), np.swapaxes(B2, -1, -2)
    return A - B @ S @ Bt, -(B @ S @ B2), C2 - B2t @ S @ B2


def np_discrete_system(track, p, w, K, M):
    """Banded (nw, 7, 2N) dynamic stiffness of the discrete rail, assembled in numpy (the model of
    trackopt.superstructure.discrete: elements K − ω²M, seat stiffness at sleeper nodes, periodic
    terminations); K, M the (4, 4) element matrices."""
    E = (K[None] - (w**2)[:, None, None] * M[None]).astype(complex)
    E11, E12, E22 = E[:, :2, :2], E[:, :2, 2:], E[:, 2:, 2:]
    kp = p["k_pad"] + 1j * w * p["c_pad"]
    zb = p["k_b"] + 1j * w * p["c_b"] - p["m_s"] * w * w
    s = kp * zb / (kp + zb)
    support = np.zeros_like(E11)
    support[:, 0, 0] = s
    half = track.elements_per_bay // 2
    cell = (E11, E12, E22)
    for step in range(half - 1 + 1 + track.termination_doublings):
        own = step >= half - 1
        extra = support if step == half - 1 else 0.0
        cell = _join(cell, cell if own else (E11, E12, E22), extra)
    t_left, t_right = cell[2], cell[0]
    N = track.n_nodes
    D = np.broadcast_to(E11 + E22, (N,) + E11.shape).copy()  # (N, nw, 2, 2)
    D[0] = E11 + t_left
    D[-1] = E22 + t_right
    D[track.sleeper_nodes, :, 0, 0] += s[None, :]
    nw, u = len(w), 3
    ab = np.zeros((nw, 7, 2 * N), complex)
    n = np.arange(N)
    for a in range(2):
        for b in range(2):
            ab[:, u + a - b, 2 * n + b] += np.moveaxis(D[:, :, a, b], 0, 1)
            ab[:, u + a - 2 - b, 2 * n[:-1] + 2 + b] = E12[:, a, b][:, None]
            ab[:, u + 2 + a - b, 2 * n[:-1] + b] = E12[:, b, a][:, None]
    return ab


def banded_to_dense(ab_k, u=3):
    n = ab_k.shape[1]
    A = np.zeros((n, n), complex)
    for r in range(ab_k.shape[0]):
        k = u - r  # diagonal offset j − i
        i0 = max(0, -k)
        idx = np.arange(i0, min(n, n - k))
        A[idx, idx + k] = ab_k[r, idx + k]
    return A


def bench_discrete(args):
    p = track_parameters("60E1", "ballasted")
    track = discrete_track(n_sleepers=120, elements_per_bay=6, beam="timoshenko")
    w = 2 * np.pi * np.geomspace(20.0, 3000.0, args.freqs)
    wj = jnp.asarray(w)
    t_compile, _ = _timed(lambda: track.receptance(p, wj, 0.0).block_until_ready())
    t_run = best(lambda: track.receptance(p, wj, 0.0).block_until_ready(), max(args.repeat, 3))
    got = np.asarray(track.receptance(p, wj, 0.0))
    node = track.n_elements // 2  # x = 0 is a node (mid-span)
    dof = 2 * node
    # the element matrices are given to both sides (trackopt builds them inside its compiled program)
    K, M = (np.asarray(a) for a in element_matrices(p, p["d"] / track.elements_per_bay, track.beam))

    def scipy_banded():
        ab = np_discrete_system(track, p, w, K, M)
        rhs = np.zeros(2 * track.n_nodes, complex)
        rhs[dof] = 1.0
        return np.array([scipy.linalg.solve_banded((3, 3), ab[k], rhs, check_finite=False)[dof]
                         for k in range(len(w))])

    t_assemble = best(lambda: np_discrete_system(track, p, w, K, M), 2)
    t_banded, ref = _timed(scipy_banded)
    t_banded = min(t_banded, best(scipy_banded, max(args.repeat - 1, 1)))
    ks = np.linspace(0, len(w) - 1, args.dense_freqs).astype(int)
    ab = np_discrete_system(track, p, w[ks], K, M)
    dense = [banded_to_dense(ab[i]) for i in range(len(ks))]
    rhs = np.zeros(2 * track.n_nodes, complex)
    rhs[dof] = 1.0
    t_dense, ref_dense = _timed(lambda: np.array([np.linalg.solve(A, rhs)[dof] for A in dense]))
    t_dense_512 = t_dense / len(ks) * len(w)
    print(f"\n== (ii) discrete_track(n_sleepers=120, elements_per_bay=6, beam='timoshenko'): point receptance, "
          f"{track.n_nodes} nodes ({2 * track.n_nodes} DOFs), {len(w)} frequencies ==")
    print(f"agreement: scipy banded vs trackopt max rel. diff {np.max(np.abs(ref - got) / np.abs(got)):.1e}; "
          f"dense vs trackopt {np.max(np.abs(ref_dense - got[ks]) / np.abs(got[ks])):.1e} ({len(ks)} frequencies)")
    print(f"{'method':<50} {'time [s]':>10} {'ratio vs trackopt run':>22}")
    print(f"{'trackopt compile + first call':<50} {t_compile:>10.3f} {t_compile / t_run:>22.1f}")
    print(f"{'trackopt warm (block Thomas, lax.scan)':<50} {t_run:>10.4f} {1.0:>22.1f}")
    print(f"{'numpy assembly + scipy.linalg.solve_banded per ω':<50} {t_banded:>10.4f} {t_banded / t_run:>22.1f}")
    print(f"{'  of which numpy assembly (terminations included)':<50} {t_assemble:>10.4f} {t_assemble / t_run:>22.1f}")
    print(f"{'dense np.linalg.solve, scaled to %d frequencies' % len(w):<50} {t_dense_512:>9.2f}* "
          f"{t_dense_512 / t_run:>22.0f}")
    print(f"* dense: {t_dense:.2f} s for {len(ks)} frequencies (assembly not timed), scaled linearly.")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=10000)
    ap.add_argument("--freqs", type=int, default=512)
    ap.add_argument("--chunk", type=int, default=128, help="designs per vmap chunk in batch_map")
    ap.add_argument("--numpy-designs", type=int, default=200)
    ap.add_argument("--dense-freqs", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="N = 1000, 50 numpy designs, 2 dense frequencies")
    args = ap.parse_args(argv)
    if args.quick:
        args.designs, args.numpy_designs, args.dense_freqs, args.repeat = 1000, 50, 2, 1
    print(f"devices: {jax.devices()}; CPU cores visible: {os.cpu_count()}")
    t0 = time.perf_counter()
    bench_coupled(args)
    bench_discrete(args)
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
