"""The traced-program cache: a design problem's programs kept once per machine, so a later process loads
them instead of tracing, differentiating and lowering them again.

Two layers:

* JAX's persistent compilation cache (:func:`enable_compilation_cache`: ``$TRACKOPT_CACHE`` or
  ``~/.cache/trackopt/jax``) keeps XLA's executables, keyed by the lowered program;
* trackopt keeps the lowered programs themselves (:func:`cached_program`, a :mod:`jax.export` artifact in
  ``trackopt-programs/`` inside that cache), keyed by an identity that determines the program: a closed
  jaxpr, or a string from :func:`program_identity` (a problem's :func:`value_fingerprint` and the names of
  the program's parts), with the argument shapes, the trace options, the trackopt sources and the JAX,
  jaxlib, NumPy and Python versions. Each file names its key, so a copied or swapped file is traced again.

One switch turns the second layer off: ``TRACKOPT_PROGRAM_CACHE=0`` (every program is then traced as
``jax.jit`` traces it). :func:`clear_caches` forgets what this process holds in memory (JAX's own caches
included); the files on disk go with the cache folder.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import sys

import numpy as np

from ..io import write_bytes
from .lock import EXECUTION_LOCK

__all__ = ["enable_compilation_cache", "program_cache_dir", "programs_kept", "clear_caches", "value_fingerprint",
           "program_identity", "cached_program", "identified_program", "shape_structs", "PROGRAM_CACHE_ENV"]

#: Environment variable that turns the traced-program cache off when set to 0, false, no or off.
PROGRAM_CACHE_ENV = "TRACKOPT_PROGRAM_CACHE"
#: What :func:`clear_caches` empties besides JAX's caches (each cache's clear function).
_CLEARS: list = []


def programs_kept() -> bool:
    """Whether traced programs are kept (:data:`PROGRAM_CACHE_ENV` not set to 0, false, no or off)."""
    return os.environ.get(PROGRAM_CACHE_ENV, "").strip().lower() not in ("0", "false", "no", "off")


def clear_caches() -> None:
    """Forget every program this process holds: trackopt's traced programs (and its fingerprint of its own
    sources) and JAX's caches (``jax.clear_caches``). Kept files on disk are not touched."""
    import jax

    for clear in _CLEARS:
        clear()
    _source_fingerprint.cache_clear()
    jax.clear_caches()


def shape_structs(args):
    """``args`` (a pytree of arrays, scalars or ShapeDtypeStructs) as ShapeDtypeStructs of the same shapes
    and dtypes."""
    import jax

    return jax.tree_util.tree_map(
        lambda a: jax.ShapeDtypeStruct(np.shape(a), a.dtype if hasattr(a, "dtype") else np.result_type(a)), args)


def program_identity(base: str | None, *parts) -> str | None:
    """The identity of one program of an object whose identity is ``base`` (a :func:`value_fingerprint`
    string; None: the object has none, and neither has the program): ``base`` and each part, a name
    (``"objective_and_constraints"``) or a value, which enters by its :func:`value_fingerprint`. None where
    a value cannot be described completely."""
    if base is None:
        return None
    words = [base]
    for part in parts:
        if isinstance(part, str):
            words.append(part)
        else:
            fp = value_fingerprint(part)
            if fp is None:
                return None
            words.append(fp)
    return " ".join(words)


def enable_compilation_cache() -> None:
    """Use JAX's persistent compilation cache (``$TRACKOPT_CACHE`` or ``~/.cache/trackopt/jax``; none where
    HOME names no folder or the folder cannot be written)."""
    import jax

    path = os.environ.get("TRACKOPT_CACHE")
    if not path:
        home = os.path.expanduser("~")
        if not os.path.isdir(home):  # HOME names no folder (a service account): no cache, nothing created
            return
        path = os.path.join(home, ".cache", "trackopt", "jax")
    try:
        os.makedirs(path, exist_ok=True)
        if not os.access(path, os.W_OK | os.X_OK):  # read-only: JAX would warn at every program it cannot keep
            return
        jax.config.update("jax_compilation_cache_dir", path)
        # every program, however small: an op run eagerly outside jit is compiled on its own (~50 ms each on
        # a 2-core machine; an analysis runs some 300 of them), which a later process then loads instead
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    except (OSError, AttributeError):  # read-only home or an old JAX: run without the cache
        pass


def program_cache_dir() -> str | None:
    """Where :func:`cached_program` keeps traced programs: ``trackopt-programs/`` inside the persistent
    compilation cache (``~/.cache/trackopt/jax/trackopt-programs``, so deleting the cache deletes them too),
    or None when that cache is not enabled."""
    import jax

    path = jax.config.jax_compilation_cache_dir
    return os.path.join(path, "trackopt-programs") if path else None


@functools.lru_cache(maxsize=1)
def _source_fingerprint() -> str:
    """SHA-256 of every source file of the trackopt package and of the versions that trace its programs."""
    import jax
    import jaxlib
    import numpy as np

    h = hashlib.sha256(f"{jax.__version__} {jaxlib.__version__} {np.__version__} {sys.version}".encode())
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # the trackopt package
    for folder, dirs, files in sorted(os.walk(root)):
        dirs.sort()
        for name in sorted(f for f in files if f.endswith(".py")):
            path = os.path.join(folder, name)
            h.update(os.path.relpath(path, root).encode())
            with open(path, "rb") as fh:
                h.update(fh.read())
    return h.hexdigest()


def _jaxpr_fingerprint(closed) -> str:
    """SHA-256 of a closed jaxpr: its text (memory addresses removed) and the bytes of every constant, the
    nested jaxprs' included (the text names constants but does not show them)."""
    import numpy as np
    from jax.extend.core import ClosedJaxpr, Jaxpr

    h = hashlib.sha256(re.sub(r" at 0x[0-9a-fA-F]+", "", str(closed.jaxpr)).encode())

    def walk(j):
        if isinstance(j, ClosedJaxpr):
            for c in j.consts:
                a = np.asarray(c)
                h.update(f"{a.dtype} {a.shape}".encode())
                h.update(np.ascontiguousarray(a).tobytes())
            j = j.jaxpr
        for eqn in j.eqns:
            for value in eqn.params.values():
                for sub in value if isinstance(value, (tuple, list)) else (value,):
                    if isinstance(sub, (ClosedJaxpr, Jaxpr)):
                        walk(sub)

    walk(closed)
    return h.hexdigest()


class _NotEncodable(Exception):
    pass


#: Modules whose functions and classes a fingerprint may name (their code is in the trackopt sources or in
#: the versions :func:`cached_program`'s key records); anything else could change without the key changing.
_KNOWN_MODULES = ("trackopt", "builtins", "numpy", "jax", "math", "functools", "operator")


def _known(obj) -> str:
    module = getattr(obj, "__module__", None) or ""
    if module.split(".")[0] not in _KNOWN_MODULES:
        raise _NotEncodable(f"{module}.{getattr(obj, '__qualname__', type(obj).__qualname__)}")
    return f"{module}.{getattr(obj, '__qualname__', getattr(obj, '__name__', '?'))}"


def _encode(obj, out: list, path: set) -> None:
    """Append a canonical encoding of ``obj`` to ``out`` (bytes); _NotEncodable for anything it cannot
    describe completely."""
    import dataclasses
    import enum
    import types

    import numpy as np

    t = type(obj)
    if obj is None or t in (bool, int, float, complex, str):
        out.append(f"{t.__name__}:{obj!r};".encode())
        return
    if t is bytes:
        out.append(b"bytes:%d:" % len(obj) + obj)
        return
    if isinstance(obj, (np.ndarray, np.generic)) or (t.__module__.split(".")[0] in ("jax", "jaxlib")
                                                       and hasattr(obj, "dtype") and hasattr(obj, "shape")):
        try:
            a = np.asarray(obj)
        except Exception as exc:  # a tracer: no value to describe
            raise _NotEncodable(t.__qualname__) from exc
        if a.dtype.hasobject:
            raise _NotEncodable("object array")
        out.append(f"array:{t.__qualname__}:{a.dtype.str}:{a.shape}:".encode() + np.ascontiguousarray(a).tobytes())
        return
    if id(obj) in path:
        raise _NotEncodable("a cycle")
    path.add(id(obj))
    try:
        if isinstance(obj, enum.Enum):
            out.append(f"enum:{_known(t)}:{obj.name};".encode())
        elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
            out.append(f"dataclass:{_known(t)}(".encode())
            for field in dataclasses.fields(obj):
                out.append(f"{field.name}=".encode())
                _encode(getattr(obj, field.name), out, path)
            out.append(b")")
        elif isinstance(obj, (tuple, list)):
            out.append(f"{_known(t)}:{len(obj)}[".encode())
            for item in obj:
                _encode(item, out, path)
            out.append(b"]")
        elif isinstance(obj, dict):  # in order: an order can matter (a parameter vector's)
            out.append(f"{_known(t)}:{len(obj)}{{".encode())
            for key, value in obj.items():
                _encode(key, out, path)
                _encode(value, out, path)
            out.append(b"}")
        elif isinstance(obj, (set, frozenset)):
            items = []
            for item in obj:
                sub: list = []
                _encode(item, sub, path)
                items.append(b"".join(sub))
            out.append(f"{t.__name__}:{len(obj)}{{".encode() + b",".join(sorted(items)) + b"}")
        elif isinstance(obj, types.FunctionType):  # its code is named; what it captures is encoded
            out.append(f"function:{_known(obj)}(".encode())
            for part in (obj.__defaults__, obj.__kwdefaults__,
                         tuple(c.cell_contents for c in obj.__closure__ or ())):
                _encode(part, out, path)
            out.append(b")")
        elif isinstance(obj, types.MethodType):
            out.append(b"method(")
            _encode(obj.__func__, out, path)
            _encode(obj.__self__, out, path)
            out.append(b")")
        elif isinstance(obj, functools.partial):
            out.append(b"partial(")
            for part in (obj.func, obj.args, obj.keywords):
                _encode(part, out, path)
            out.append(b")")
        elif isinstance(obj, (type, types.BuiltinFunctionType, np.ufunc)):
            out.append(f"named:{_known(obj)};".encode())
        else:
            raise _NotEncodable(t.__qualname__)
    finally:
        path.discard(id(obj))


def value_fingerprint(*values) -> str | None:
    """SHA-256 of a canonical encoding of ``values``, or None where one of them holds something it cannot
    describe completely.

    It encodes scalars, strings, arrays (dtype, shape and bytes), tuples, lists, dicts (in order), sets,
    enums, dataclasses (class and fields), and functions and classes of trackopt, JAX and NumPy by name
    (with what a function captures: defaults and closure cells). A class or function from elsewhere (a
    user's registered objective), a tracer, an object array or a cycle gives None. With
    :func:`cached_program`'s key it names a traced program: equal fingerprints, equal programs (given the
    trackopt sources and the versions that key records).
    """
    out: list = []
    try:
        for value in values:
            _encode(value, out, set())
    except _NotEncodable:
        return None
    return hashlib.sha256(b"".join(out)).hexdigest()


def cached_program(fn, args, identity, compiler_options=None):
    """``jax.jit(fn, compiler_options=compiler_options)`` for arguments shaped like ``args``, traced and
    lowered once per machine.

    The lowered program (a :mod:`jax.export` artifact) is kept in :func:`program_cache_dir` under a key made
    of ``identity`` (a closed jaxpr, e.g. ``jax.make_jaxpr`` of the function ``fn`` differentiates, or a
    string naming everything the program depends on, such as a :func:`value_fingerprint`), the argument
    shapes, the options that change a trace (x64, matmul precision, rank and dtype promotion), the trackopt
    sources and the JAX, jaxlib, NumPy and Python versions. A later process deserialises it instead of tracing,
    differentiating and lowering ``fn`` again (the ICE design problem's value and gradient: ~10 s), and the
    persistent compilation cache then supplies the executable. Without that cache, or where the program
    cannot be exported, it is ``jax.jit(fn)``. ``identity`` must determine ``fn`` (given the trackopt
    sources): a jaxpr does, when every custom derivative rule in it is trackopt's or JAX's.
    """
    import jax

    directory = program_cache_dir()
    if directory is None or not programs_kept():
        return jax.jit(fn, compiler_options=compiler_options)
    shapes = shape_structs(args)
    ident = identity if isinstance(identity, str) else _jaxpr_fingerprint(identity)
    # the options that change what a trace gives (a jaxpr identity shows their effect; a string does not)
    flags = [getattr(jax.config, name, None) for name in ("jax_enable_x64", "jax_default_matmul_precision",
                                                          "jax_numpy_rank_promotion", "jax_numpy_dtype_promotion")]
    key = hashlib.sha256(f"{ident} {jax.tree_util.tree_structure(shapes)} {jax.tree_util.tree_leaves(shapes)} "
                         f"{flags} {_source_fingerprint()}".encode()).hexdigest()
    path = os.path.join(directory, key + ".jax")
    try:
        from jax import export

        try:
            with open(path, "rb") as fh:
                head, _, body = fh.read().partition(b"\n")
            if head != key.encode():  # a file that is not this key's (copied, swapped, cut): not used
                raise ValueError("program file does not match its key")
            exported = export.deserialize(bytearray(body))
        except Exception:  # not there yet, or unreadable: trace, lower and keep it
            exported = export.export(jax.jit(fn))(*shapes)
            data = key.encode() + b"\n" + exported.serialize()

            try:
                write_bytes(path, data)
            except OSError:  # a read-only cache: use the program this once
                pass
        return jax.jit(exported.call, compiler_options=compiler_options)
    except Exception:  # an unexportable program (a custom call JAX does not serialise), no flatbuffers, ...
        return jax.jit(fn, compiler_options=compiler_options)


def identified_program(fn, identity: str | None, compiler_options=None):
    """``jax.jit(fn, compiler_options=compiler_options)``, whose program for each argument shape comes from
    :func:`cached_program` under ``identity`` (a string that determines ``fn``): traced once per machine.
    Called with concrete arguments (the first call of a shape builds and compiles its program, with
    :data:`~trackopt._compile.lock.EXECUTION_LOCK` let go meanwhile); plain ``jax.jit`` where ``identity`` is
    None."""
    import jax

    if identity is None:
        return jax.jit(fn, compiler_options=compiler_options)
    programs: dict = {}
    _CLEARS.append(programs.clear)

    @functools.wraps(fn)
    def call(*args):
        shapes = shape_structs(args)
        key = (jax.tree_util.tree_structure(shapes), tuple(jax.tree_util.tree_leaves(shapes)))
        if key not in programs:
            program = cached_program(fn, args, identity, compiler_options=compiler_options)
            with EXECUTION_LOCK.released():  # compiled (or loaded) now, so that no program waits for it
                program.lower(*args).compile()
            programs[key] = program
        return programs[key](*args)

    return call


