"""Designs of experiments: full-factorial grids, Latin hypercubes and Sobol sequences, drawn by chunk.

A design of ``n`` points over ``d`` parameters is described by a :class:`Design`; ``design.chunk(start,
stop)`` returns rows ``start:stop`` of the (n, d) table of SI values without building the whole table,
so a study of 10⁶ designs holds one chunk at a time. Every row depends only on the design's definition
(and seed), never on the chunk size, so a resumed study draws exactly the rows it would have drawn.

* ``grid``: the full factorial of each parameter's ``points`` values; the first parameter varies slowest
  (``numpy.meshgrid(..., indexing="ij")`` order). Row ``i`` comes from ``numpy.unravel_index``.
* ``lhs``: a Latin hypercube (McKay et al. 1979): per parameter, one point in each of the ``n`` equal
  strata of [0, 1), the strata shuffled independently. Nothing n-long is held: row ``i`` of parameter
  ``j`` lies in stratum ``π_j(i)``, where ``π_j`` is a keyed pseudo-random permutation of [0, n) — a
  balanced Feistel network on the smallest even number of bits that covers n, restricted to [0, n) by
  cycle walking (Black & Rogaway 2002) — and within the stratum at the jitter number ``i`` of a Philox
  counter stream (``numpy.random.Philox``, reached directly by its counter). Both are keyed by
  ``SeedSequence([seed, j])``, so a row depends on (definition, seed, row index) only and a chunk of
  any size costs memory in proportion to its own rows.
* ``sobol``: a scrambled Sobol sequence (``scipy.stats.qmc.Sobol``); chunk
  ``start`` is reached with ``fast_forward``, so memory is one chunk. Choose n = 2^m for the sequence's
  balance properties.

Unit-cube coordinates ``u`` map to values ``lo + u (hi − lo)`` (linear) or ``lo (hi/lo)^u`` (log);
the ends are exact (``u = 0`` gives ``lo``, ``u = 1`` gives ``hi``, and ``lo = hi`` gives ``lo``, bit for
bit, where ``exp(log(lo))`` would be off in the last bit). Grid points include both ends
(``u = k/(points − 1)``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["Axis", "Design", "DESIGN_TYPES", "feistel_permutation"]

DESIGN_TYPES = ("grid", "lhs", "sobol")


@dataclasses.dataclass(frozen=True)
class Axis:
    """One parameter of a design: SI bounds, log or linear scale, grid points (grid designs only)."""

    name: str
    lo: float
    hi: float
    log: bool = True
    points: int = 0

    def values(self, u) -> np.ndarray:
        """Unit-cube coordinates u ∈ [0, 1] → SI values; u = 0 → ``lo`` and u = 1 → ``hi`` exactly."""
        u = np.asarray(u, float)
        if self.lo == self.hi:
            return np.full(u.shape, float(self.lo))
        if self.log:
            v = np.exp(np.log(self.lo) + u * (np.log(self.hi) - np.log(self.lo)))
        else:
            v = self.lo + u * (self.hi - self.lo)
        return np.where(u == 0.0, float(self.lo), np.where(u == 1.0, float(self.hi), v))

    def grid(self) -> np.ndarray:
        """The axis' grid values, (points,), both ends included."""
        return self.values(np.linspace(0.0, 1.0, self.points)) if self.points > 1 else np.array([self.lo])


@dataclasses.dataclass(frozen=True)
class Design:
    """A design of experiments over ``axes``.

    Attributes
    ----------
    type : {"grid", "lhs", "sobol"}
    axes : tuple of Axis
    n : int
        Number of designs (for a grid, the product of the axes' points).
    seed : int
        Seed of the LHS shuffle or the Sobol scramble.
    """

    type: str
    axes: tuple
    n: int
    seed: int = 0

    def __post_init__(self):
        if self.type not in DESIGN_TYPES:
            raise ValueError(f"unknown design type {self.type!r}")
        if self.type == "grid" and self.n != math.prod(a.points for a in self.axes):
            raise ValueError("a grid's n is the product of its axes' points")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape (points per axis) for a grid; (n,) otherwise."""
        return tuple(a.points for a in self.axes) if self.type == "grid" else (self.n,)

    def unit(self, start: int, stop: int) -> np.ndarray:
        """Unit-cube coordinates of rows ``start:stop``, (stop − start, d)."""
        start, stop = int(start), min(int(stop), self.n)
        d = len(self.axes)
        if self.type == "grid":
            idx = np.unravel_index(np.arange(start, stop), self.shape)
            return np.stack([i / max(a.points - 1, 1) for i, a in zip(idx, self.axes)], axis=1).reshape(-1, d)
        if self.type == "lhs":
            return self._lhs(start, stop)
        return self._sobol(start, stop)

    def chunk(self, start: int, stop: int) -> np.ndarray:
        """SI values of rows ``start:stop``, (stop − start, d), columns in the order of ``axes``."""
        u = self.unit(start, stop)
        return np.stack([a.values(u[:, j]) for j, a in enumerate(self.axes)], axis=1).reshape(-1, len(self.axes))

    # ----- generators ---------------------------------------------------------------------------------
    def _lhs(self, start: int, stop: int) -> np.ndarray:
        rows = np.arange(start, max(start, stop), dtype=np.uint64)
        d, n = len(self.axes), self.n
        u = np.empty((rows.size, d))
        for j in range(d):
            perm_keys, jitter_key = _lhs_keys(self.seed, j)
            stratum = feistel_permutation(rows, n, perm_keys).astype(np.float64)
            jitter = _philox_uniform(jitter_key, start, rows.size)
            # the stratum's point; kept inside [k/n, (k+1)/n) where rounding would reach the next stratum
            u[:, j] = np.clip((stratum + jitter) / n, stratum / n, np.nextafter((stratum + 1.0) / n, 0.0))
        return u

    def _sobol(self, start, stop):
        import warnings

        from scipy.stats import qmc

        engine = qmc.Sobol(d=len(self.axes), scramble=True, seed=self.seed)
        if start:
            engine.fast_forward(start)
        with warnings.catch_warnings():  # chunks are rarely 2^m long; the balance of the whole n is the user's
            warnings.simplefilter("ignore", UserWarning)
            return engine.random(stop - start) if stop > start else np.zeros((0, len(self.axes)))


#: Rounds of the Feistel network of the LHS permutations (4 already give a pseudo-random permutation
#: for a good round function; 8 leave a margin, and cost little next to a design's evaluation).
FEISTEL_ROUNDS = 8
_MASK64 = (1 << 64) - 1


def _lhs_keys(seed: int, axis: int):
    """Round keys of parameter ``axis``'s permutation and the key of its jitter stream."""
    state = np.random.SeedSequence([int(seed), int(axis), 0x1A5]).generate_state(FEISTEL_ROUNDS + 2, np.uint64)
    return state[:FEISTEL_ROUNDS], (int(state[-2]) << 64) | int(state[-1])


def _mix64(z):
    """The splitmix64 finaliser (a bijection of uint64 with full avalanche), elementwise."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def feistel_permutation(x, n: int, keys) -> np.ndarray:
    """``π(x)`` for the keyed pseudo-random permutation ``π`` of [0, n), elementwise on ``x`` (uint64, < n).

    A balanced Feistel network permutes [0, 4^h) (h bits per half, 4^h ≥ n, so 4^h < 4n); values that land
    at or beyond ``n`` are sent through it again (cycle walking) until they fall in [0, n), which restricts
    the permutation of [0, 4^h) to one of [0, n). Expected passes < 4; memory is that of ``x``.
    """
    x = np.asarray(x, dtype=np.uint64)
    if n <= 1:
        return np.zeros_like(x)
    half = max(1, ((n - 1).bit_length() + 1) // 2)
    mask = np.uint64((1 << half) - 1)
    keys = [np.uint64(k) for k in keys]

    def rounds(v):
        left, right = v >> np.uint64(half), v & mask
        with np.errstate(over="ignore"):
            for k in keys:
                left, right = right, left ^ (_mix64(right ^ k) & mask)
        return (left << np.uint64(half)) | right

    y = rounds(x)
    out = y >= np.uint64(n)
    while out.any():
        y[out] = rounds(y[out])
        out[out] = y[out] >= np.uint64(n)
    return y


def _philox_uniform(key: int, first: int, count: int) -> np.ndarray:
    """Uniform [0, 1) doubles ``first`` … ``first + count − 1`` of the Philox4x64 stream of ``key``: double p
    is word p % 4 of counter block p // 4 (one 64-bit word per double), whatever ``first`` is."""
    if count == 0:
        return np.zeros(0)
    block, skip = divmod(int(first), 4)
    gen = np.random.Generator(np.random.Philox(key=key, counter=block))
    return gen.random(skip + count)[skip:]
