"""Chunked batching of a per-design function: bounded memory, vectorised chunks."""

from __future__ import annotations

from typing import Callable

import jax

__all__ = ["batch_map", "chunked_under_vmap"]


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


def chunked_under_vmap(fn: Callable, chunk_size: int = 128) -> Callable:
    """``fn``, except that under ``jax.vmap`` it maps itself with :func:`batch_map` (chunks of
    ``chunk_size``) instead of vectorising over the whole batch at once.

    For kernels whose intermediates are batch × (their own size): a frequency response materialises its
    pivots, each designs × frequencies complex, and a plain vmap over 10⁴ designs takes them out of the
    cache. Arguments that the vmap does not batch are passed to every chunk whole. Derivatives are those of
    ``fn`` itself: the JVP rule is ``jax.jvp(fn, ...)``, vmapped plainly, so gradients and their programs
    do not change (``jax.custom_batching.custom_vmap`` has no reverse mode of its own).

    >>> import jax, jax.numpy as jnp
    >>> f = chunked_under_vmap(lambda x, y: jnp.sin(x) * y, chunk_size=2)
    >>> jax.vmap(f, in_axes=(0, None))(jnp.arange(5.0), 2.0).shape
    (5,)
    >>> float(jax.grad(lambda x: jax.vmap(f, in_axes=(0, None))(x, 2.0).sum())(jnp.zeros(3))[0])
    2.0
    """
    mapped = jax.custom_batching.custom_vmap(fn)

    @mapped.def_vmap
    def _rule(axis_size, in_batched, *args):
        leaves, tree = jax.tree_util.tree_flatten(args)
        flags = jax.tree_util.tree_leaves(in_batched)
        batched = [x for x, b in zip(leaves, flags) if b]

        def one(*rows):
            it = iter(rows)
            return fn(*jax.tree_util.tree_unflatten(tree, [next(it) if b else x for x, b in zip(leaves, flags)]))

        if axis_size <= chunk_size:  # one chunk: a plain vmap, without a loop around it
            return jax.vmap(one)(*batched), True
        return batch_map(one, *batched, chunk_size=int(chunk_size)), True

    @jax.custom_jvp
    def wrapped(*args):
        return mapped(*args)

    @wrapped.defjvp
    def _jvp(primals, tangents):
        return jax.jvp(fn, primals, tangents)

    return wrapped
