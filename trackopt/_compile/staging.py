"""Concrete values from inside a trace.

Some quantities are constants computed from traceable functions on first use: the sparsity plan of a
network's matrices (:mod:`trackopt.frequency`), the baseline values a design objective is normalised by
(:class:`trackopt.design.Problem`, which compiles its evaluation ahead of time the same way). That first
use may be inside a traced function (``jax.jit(problem.objective)``), where an ordinary call would be staged
into the caller's program rather than computed. ``jax.ensure_compile_time_eval`` computes it, but op by op:
every primitive is dispatched (and compiled) on its own, which cost ~10 s per process for the ICE design
problem. :func:`evaluate_now` instead lowers and compiles the function as one program, ahead of time, and
runs the executable on the concrete arguments: it works the same inside and outside a trace.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from .._numerics.linsolve import traced_dense
from .cache import cached_program, shape_structs
from .flags import once_program_options, program_options
from .lock import EXECUTION_LOCK

__all__ = ["fast_jit", "jit_entry", "compile_now", "evaluate_now", "exportable"]


def fast_jit(fn, **jit_kwargs):
    """``jax.jit(fn, **jit_kwargs)`` compiled with trackopt's compile options
    (:func:`~trackopt._compile.flags.program_options`) when it is called as a program of its own; inside a
    caller's trace it is staged into the caller's program (whose options are the caller's: JAX refuses
    options on a nested jit)."""
    plain = jax.jit(fn, **jit_kwargs)
    options = program_options()
    if options is None:
        return plain
    fast = jax.jit(fn, compiler_options=options, **jit_kwargs)

    @functools.wraps(fn)
    def call(*args, **kwargs):
        if any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves((args, kwargs))):
            return plain(*args, **kwargs)
        try:
            return fast(*args, **kwargs)
        except ValueError as exc:  # concrete arguments, but called inside a trace (through a closure)
            if "compiler_options" not in str(exc):
                raise
            return plain(*args, **kwargs)

    return call


def jit_entry(*static_argnames: str):
    """Decorator for a public array function: :func:`fast_jit` with ``static_argnames``, after turning
    positional lists and tuples (``[[1.0]]``) into arrays, which a bare ``jit`` would take as pytrees.

    A call outside a trace then runs one program, compiled once per shape, instead of every operation
    compiled on its own (~40 ms each on a 2-core machine).

    >>> f = jit_entry()(lambda a: a.sum())
    >>> float(f([[1.0, 2.0]]))
    3.0
    """
    def decorate(fn):
        jitted = fast_jit(fn, static_argnames=static_argnames)

        @functools.wraps(fn)
        def entry(*args, **kwargs):
            args = tuple(jnp.asarray(a) if isinstance(a, (list, tuple)) else a for a in args)
            return jitted(*args, **kwargs)

        return entry

    return decorate


def compile_now(fn, *args, identity: str | None = None):
    """``fn`` compiled ahead of time for arguments shaped like ``args`` (concrete or ShapeDtypeStructs):
    an executable that can be called with concrete arguments, also from inside a trace. It computes
    constants and reports, so it is compiled to run once (:func:`~trackopt._compile.flags.once_program_options`),
    its model FRFs traced with the dense solves that compile fastest (:func:`~trackopt.frequency.dense_solves`;
    a jitted ``fn`` whose trace JAX already holds keeps that trace). With ``identity``, a string that
    determines ``fn``, the program is traced once per machine
    (:func:`~trackopt._compile.cache.cached_program`)."""
    options = once_program_options()
    fn = traced_dense(fn)
    program = (jax.jit(fn, compiler_options=options) if identity is None
               else cached_program(fn, args, identity, compiler_options=options))
    with EXECUTION_LOCK.released():
        return program.lower(*shape_structs(args)).compile()


def evaluate_now(fn, *args):
    """``fn(*args)`` as NumPy arrays (a pytree), computed now by one compiled program, even inside a trace.

    ``args`` must be concrete (NumPy arrays, Python scalars or pytrees of them), never tracers."""
    args = jax.tree_util.tree_map(np.asarray, args)
    return jax.tree_util.tree_map(np.asarray, compile_now(fn, *args)(*args))


def exportable(cls):
    """Class decorator for a NamedTuple that programs take or return: :mod:`jax.export` can then serialise
    those programs (:func:`~trackopt._compile.cache.cached_program` keeps them), under the name ``module.qualname``."""
    try:
        jax.export.register_namedtuple_serialization(cls, serialized_name=f"{cls.__module__}.{cls.__qualname__}")
    except ValueError:  # registered already (the module imported again)
        pass
    return cls
