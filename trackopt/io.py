"""File output and the compilation cache: what results, stores and CLIs share.

Outputs are written to a temporary file in the target folder and renamed, so an interrupted run leaves
nothing half-written; they get the mode of any new file (``0o666 & ~umask``), not the temporary file's
0600.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import math
import os
import re
import sys
import tempfile
from typing import Callable

__all__ = ["enable_compilation_cache", "cached_program", "identified_program", "program_cache_dir", "value_fingerprint", "check_out_dir", "write_text", "write_json", "json_safe", "save_figure",
           "locked", "remove_temporaries", "write_set", "TEMP_PREFIX"]

#: Prefix of the temporary files the atomic writers create next to their target.
TEMP_PREFIX = ".tmp-"


def enable_compilation_cache() -> None:
    """Use JAX's persistent compilation cache (``$TRACKOPT_CACHE`` or ~/.cache/trackopt/jax)."""
    import jax

    path = os.environ.get("TRACKOPT_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "trackopt", "jax")
    try:
        os.makedirs(path, exist_ok=True)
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
    root = os.path.dirname(os.path.abspath(__file__))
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

    from ._numerics.staging import shape_structs

    directory = program_cache_dir()
    if directory is None:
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
                exported = export.deserialize(bytearray(fh.read()))
        except Exception:  # not there yet, or unreadable: trace, lower and keep it
            exported = export.export(jax.jit(fn))(*shapes)
            data = exported.serialize()

            def write(tmp):
                with open(tmp, "wb") as fh:
                    fh.write(data)

            try:
                _atomic(path, write)
            except OSError:  # a read-only cache: use the program this once
                pass
        return jax.jit(exported.call, compiler_options=compiler_options)
    except Exception:  # an unexportable program (a custom call JAX does not serialise), no flatbuffers, ...
        return jax.jit(fn, compiler_options=compiler_options)


def identified_program(fn, identity: str | None, compiler_options=None):
    """``jax.jit(fn, compiler_options=compiler_options)``, whose program for each argument shape comes from
    :func:`cached_program` under ``identity`` (a string that determines ``fn``): traced once per machine.
    Called with concrete arguments (the first call of a shape builds its program); plain ``jax.jit``
    where ``identity`` is None."""
    import jax

    from ._numerics.staging import shape_structs

    if identity is None:
        return jax.jit(fn, compiler_options=compiler_options)
    programs: dict = {}

    @functools.wraps(fn)
    def call(*args):
        shapes = shape_structs(args)
        key = (jax.tree_util.tree_structure(shapes), tuple(jax.tree_util.tree_leaves(shapes)))
        if key not in programs:
            programs[key] = cached_program(fn, args, identity, compiler_options=compiler_options)
        return programs[key](*args)

    return call


def _new_file_mode() -> int:
    """The mode ``open()`` gives a new file, ``0o666 & ~umask``; the umask can only be read by setting it."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _atomic(path: str, write: Callable[[str], None]) -> None:
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=TEMP_PREFIX, suffix=os.path.splitext(path)[1], dir=directory)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, _new_file_mode())  # mkstemp creates 0600; the output should read like any other file
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def remove_temporaries(folder: str) -> list[str]:
    """Remove the atomic writers' temporary files (``.tmp-*``, plain files only) that a killed run left in
    ``folder``; returns their names. Call it only while holding :func:`locked` on the folder."""
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        path = os.path.join(folder, name)
        if name.startswith(TEMP_PREFIX) and os.path.isfile(path) and not os.path.islink(path):
            try:
                os.unlink(path)
                removed.append(name)
            except OSError:
                pass
    return removed


@contextlib.contextmanager
def locked(out: str, what: str = "run", lock_name: str = ".lock"):
    """Hold an exclusive lock on the output folder ``out`` (``out/.lock``) while a run writes into it.

    A second run into the same folder is refused at once with a ConfigError naming ``--out``. The lock is
    an advisory ``flock`` that goes with the process, so a killed run never leaves the folder locked.
    Where ``fcntl`` is missing (Windows) runs are not locked.
    """
    from .errors import ConfigError

    os.makedirs(out, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # pragma: no cover
        yield
        return
    fh = open(os.path.join(out, lock_name), "a+", encoding="utf-8")
    try:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            raise ConfigError("--out", f"'{out}' is in use by another {what} ({holder}); wait for it to finish "
                                       "or use another --out") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()}")
        fh.flush()
        yield
    finally:
        fh.close()


def write_set(out: str, files: dict, marker: str, marker_obj: dict, what: str = "run") -> list[str]:
    """Write a result set into ``out``: ``files`` ({name: writer(path)}, each atomic), then the JSON
    ``marker`` (e.g. ``result.json``) last, listing the set's file names under ``files``.

    The marker is the set's commit mark: an older one is removed before anything is written, so a run
    killed while saving leaves no marker beside a mix of new and old files; files the older marker listed
    that the new set does not write are removed (plain names in ``out`` only, never a user's other
    files), and temporary files a killed run left are cleared. Holds :func:`locked` on ``out``.
    Returns the paths written, the marker last.
    """
    import json

    with locked(out, what):
        remove_temporaries(out)
        marker_path = os.path.join(out, marker)
        old = []
        try:
            with open(marker_path, encoding="utf-8") as fh:
                old = json.load(fh).get("files", [])
        except (OSError, ValueError, AttributeError):
            pass
        if os.path.exists(marker_path):
            os.unlink(marker_path)
        written = []
        for name, write in files.items():
            path = os.path.join(out, name)
            write(path)
            written.append(path)
        names = list(files) + [marker]
        for name in old if isinstance(old, list) else []:
            if (isinstance(name, str) and name and os.path.basename(name) == name and not name.startswith(".")
                    and name not in names):
                try:
                    os.unlink(os.path.join(out, name))
                except OSError:
                    pass
        write_json(marker_path, {**marker_obj, "files": names})
        written.append(marker_path)
    return written


def write_text(path: str, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""

    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    _atomic(path, write)


def check_out_dir(path: str, key: str = "--out") -> None:
    """Refuse an output folder that cannot be written, before any work is done (nothing is created).

    ``path`` must be a writable folder, or not exist below a writable folder. Raises ConfigError(key, ...).
    """
    from .errors import ConfigError

    path = os.path.abspath(path)
    if os.path.exists(path):
        if not os.path.isdir(path):
            raise ConfigError(key, f"'{path}' exists and is not a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise ConfigError(key, f"cannot write into '{path}' (permission denied)")
        return
    parent = os.path.dirname(path)
    while parent and not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise ConfigError(key, f"cannot create '{path}': '{parent}' is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(key, f"cannot create '{path}' (permission denied in '{parent}')")
    # Permission bits do not tell everything (root, /proc, read-only mounts): create the folders, then
    # remove exactly those this check created.
    created = []
    probe = path
    while probe != parent:
        created.append(probe)
        probe = os.path.dirname(probe)
    try:
        os.makedirs(path)
    except OSError as exc:
        raise ConfigError(key, f"cannot create '{path}' ({exc.strerror or exc})") from None
    finally:
        for folder in created:  # deepest first
            try:
                os.rmdir(folder)
            except OSError:
                pass


def json_safe(obj):
    """``obj`` with every non-finite float (NaN, ±inf) replaced by None, so that it is standard JSON
    (``null``: an undefined value, e.g. the frequency of an overdamped mode); tuples become lists."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def write_json(path: str, obj) -> None:
    """Write ``obj`` as indented, standard JSON to ``path`` atomically (non-finite floats as ``null``).

    >>> import json; json.dumps(json_safe({"f": float("nan"), "g": [1.0, float("inf")]}))
    '{"f": null, "g": [1.0, null]}'
    """
    write_text(path, json.dumps(json_safe(obj), indent=2, allow_nan=False) + "\n")


def save_figure(fig, path: str, dpi: int = 120, crop: bool = True) -> None:
    """Save a matplotlib figure atomically and close it.

    ``crop``: cut the image to what is drawn (``bbox_inches="tight"``, which draws the figure twice), so
    that a legend or label outside the figure's frame is kept. A figure laid out by ``tight_layout`` with
    everything inside its frame can pass False."""
    import matplotlib.pyplot as plt

    fmt = os.path.splitext(path)[1].lstrip(".") or "png"
    _atomic(path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight" if crop else None))
    plt.close(fig)
