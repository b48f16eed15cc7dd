"""Designs of experiments: full-factorial grids, Latin hypercubes and Sobol sequences, drawn by chunk.

A design of ``n`` points over ``d`` parameters is described by a :class:`Design`; ``design.chunk(start,
stop)`` returns rows ``start:stop`` of the (n, d) table of SI values without building the whole table,
so a study of 10⁶ designs holds one chunk at a time. Every row depends only on the design's definition
(and seed), never on the chunk size, so a resumed study draws exactly the rows it would have drawn.

* ``grid``: the full factorial of each parameter's ``points`` values; the first parameter varies slowest
  (``numpy.meshgrid(..., indexing="ij")`` order). Row ``i`` comes from ``numpy.unravel_index``.
* ``lhs``: a Latin hypercube (McKay et al. 1979): per parameter, one point in each of the ``n`` equal
  strata of [0, 1), the strata shuffled independently. Held as ``d`` permutations of ``n`` (4 bytes
  per design and parameter).
* ``sobol``: a scrambled Sobol sequence (``scipy.stats.qmc.Sobol``); chunk
  ``start`` is reached with ``fast_forward``, so memory is one chunk. Choose n = 2^m for the sequence's
  balance properties.

Unit-cube coordinates ``u`` map to values ``lo + u (hi − lo)`` (linear) or ``lo (hi/lo)^u`` (log).
Grid points include both ends (``u = k/(points − 1)``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["Axis", "Design", "DESIGN_TYPES"]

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
        """Unit-cube coordinates u ∈ [0, 1] → SI values."""
        u = np.asarray(u, float)
        if self.log:
            return np.exp(np.log(self.lo) + u * (np.log(self.hi) - np.log(self.lo)))
        return self.lo + u * (self.hi - self.lo)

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
        if self.type == "grid" and self.n != int(np.prod([a.points for a in self.axes])):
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
            perms, jitter = self._lhs()
            rows = np.arange(start, stop)
            return (perms[:, rows].T + jitter(rows)) / self.n
        return self._sobol(start, stop)

    def chunk(self, start: int, stop: int) -> np.ndarray:
        """SI values of rows ``start:stop``, (stop − start, d), columns in the order of ``axes``."""
        u = self.unit(start, stop)
        return np.stack([a.values(u[:, j]) for j, a in enumerate(self.axes)], axis=1).reshape(-1, len(self.axes))

    # ----- generators ---------------------------------------------------------------------------------
    def _lhs(self):
        cached = getattr(self, "_lhs_cache", None)
        if cached is None:
            rng = np.random.default_rng(self.seed)
            perms = np.stack([rng.permutation(self.n).astype(np.int32) for _ in self.axes])
            # The jitter within a stratum is a hash of (seed, row, axis), so no n-long float array is kept.
            seed = int(self.seed)
            d = len(self.axes)

            def jitter(rows):
                ss = np.random.SeedSequence([seed, 0x1A5])
                key = ss.generate_state(2, np.uint64)
                x = (rows.astype(np.uint64)[:, None] * np.uint64(d) + np.arange(d, dtype=np.uint64)[None, :])
                return _hash_unit(x, key)

            cached = (perms, jitter)
            object.__setattr__(self, "_lhs_cache", cached)
        return cached

    def _sobol(self, start, stop):
        import warnings

        from scipy.stats import qmc

        engine = qmc.Sobol(d=len(self.axes), scramble=True, seed=self.seed)
        if start:
            engine.fast_forward(start)
        with warnings.catch_warnings():  # chunks are rarely 2^m long; the balance of the whole n is the user's
            warnings.simplefilter("ignore", UserWarning)
            return engine.random(stop - start) if stop > start else np.zeros((0, len(self.axes)))


def _hash_unit(x, key) -> np.ndarray:
    """Uniform [0, 1) floats from uint64 counters ``x`` (splitmix64 finaliser, keyed)."""
    with np.errstate(over="ignore"):
        z = x + key[0] * np.uint64(0x9E3779B97F4A7C15) + key[1]
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) / float(2**53)
