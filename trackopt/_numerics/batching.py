"""Chunked batching of a per-design function: bounded memory, vectorised chunks."""

from __future__ import annotations

from typing import Callable

import jax

__all__ = ["batch_map"]


def batch_map(fn: Callable, *args, chunk_size: int = 256):
    """``fn`` over the leading axis of ``args`` (pytrees), ``chunk_size`` designs at a time.

    ``jax.lax.map`` over chunks of ``jax.vmap``: memory is bounded by one chunk's intermediates
    (chunk × frequencies × matrix entries), while each chunk runs vectorised. Every leaf of ``args``
    must have the batch axis first. Jit the caller for speed.

    Examples
    --------
    >>> import jax.numpy as jnp
    >>> batch_map(lambda a, b: a * b, jnp.arange(5.0), jnp.ones(5), chunk_size=2)
    Array([0., 1., 2., 3., 4.], dtype=float64)
    """
    n = jax.tree_util.tree_leaves(args)[0].shape[0]
    return jax.lax.map(lambda a: fn(*a), args, batch_size=min(int(chunk_size), n))
