"""File output and the compilation cache: what results, stores and CLIs share.

Outputs are written to a temporary file in the target folder and renamed, so an interrupted run leaves
nothing half-written; they get the mode of any new file (``0o666 & ~umask``), not the temporary file's
0600.
"""

from __future__ import annotations

import contextlib
import errno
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
           "locked", "remove_temporaries", "write_set", "TEMP_PREFIX", "SET_PREFIX"]

#: Prefix of the temporary files the atomic writers create next to their target.
TEMP_PREFIX = ".tmp-"


def enable_compilation_cache() -> None:
    """Use JAX's persistent compilation cache (``$TRACKOPT_CACHE`` or ~/.cache/trackopt/jax)."""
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
                head, _, body = fh.read().partition(b"\n")
            if head != key.encode():  # a file that is not this key's (copied, swapped, cut): not used
                raise ValueError("program file does not match its key")
            exported = export.deserialize(bytearray(body))
        except Exception:  # not there yet, or unreadable: trace, lower and keep it
            exported = export.export(jax.jit(fn))(*shapes)
            data = key.encode() + b"\n" + exported.serialize()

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


#: Output folders this process holds locked (realpath -> depth): :func:`locked` is re-entrant, so a CLI can
#: take a folder's lock before its work and the result's save take it again.
_HELD: dict = {}


@contextlib.contextmanager
def locked(out: str, what: str = "run", lock_name: str = ".lock", reentrant: bool = False):
    """Hold an exclusive lock on the output folder ``out`` (``out/.lock``) while a run writes into it.

    A second run into the same folder is refused at once with a ConfigError naming ``--out``. The lock is
    an advisory ``flock`` that goes with the process, so a killed run never leaves the folder locked.
    ``reentrant``: join a lock this process already holds on ``out`` (a CLI locks the folder before its
    work, the result's save then locks it again) instead of being refused by it. Where ``fcntl`` is
    missing (Windows) runs are not locked.
    """
    from .errors import ConfigError

    os.makedirs(out, exist_ok=True)
    key = os.path.realpath(out)
    if reentrant and key in _HELD:
        _HELD[key] += 1
        try:
            yield
        finally:
            _HELD[key] -= 1
        return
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
        _HELD[key] = 1
        try:
            yield
        finally:
            _HELD.pop(key, None)
    finally:
        fh.close()


#: Prefix of the folder a result set is written into before it replaces the output folder (beside it).
SET_PREFIX = ".tmp-set-"


def _exchange(a: str, b: str) -> bool:
    """Swap the folders ``a`` and ``b`` in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False where the
    system or its file system has no such call."""
    import ctypes

    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP if hasattr(errno, "ENOTSUP") else errno.EINVAL):
        return False
    raise OSError(err, os.strerror(err), b)


def _set_names(folder: str, marker: str) -> set:
    """The files of the result set in ``folder``: its marker and the names the marker lists."""
    try:
        with open(os.path.join(folder, marker), encoding="utf-8") as fh:
            listed = json.load(fh).get("files", [])
    except (OSError, ValueError, AttributeError):
        listed = []
    names = {marker}
    for name in listed if isinstance(listed, list) else []:
        if isinstance(name, str) and name and os.path.basename(name) == name and not name.startswith("."):
            names.add(name)
    return names


def _staging_folders(out: str) -> list[str]:
    """The staging folders of :func:`write_set` for ``out`` (``.tmp-set-<name>-XXXXXXXX``, and ``-old``)."""
    parent, base = os.path.split(out)
    pattern = re.compile(rf"{re.escape(SET_PREFIX + base)}-[a-z0-9_]{{8}}(-old)?")
    try:
        names = os.listdir(parent or ".")
    except OSError:
        return []
    return [os.path.join(parent, n) for n in sorted(names) if pattern.fullmatch(n)
            and os.path.isdir(os.path.join(parent, n)) and not os.path.islink(os.path.join(parent, n))]


def _recover(out: str, marker: str) -> None:
    """Clear what a run killed while switching result sets left beside ``out``: a staging folder holds a
    new set not yet switched in, or the old set switched out, with the user's folders of ``out`` that were
    not yet moved back. Those folders go back into ``out``; the rest is removed. An ``out`` without a set
    (a first run killed before its switch, or the fallback killed between its two renames) takes a
    staging folder's complete set."""
    import shutil

    for folder in _staging_folders(out):
        if not os.path.exists(os.path.join(out, marker)) and os.path.exists(os.path.join(folder, marker)):
            for name in sorted(_set_names(folder, marker) - {marker}):
                if os.path.lexists(os.path.join(folder, name)):
                    os.replace(os.path.join(folder, name), os.path.join(out, name))
            os.replace(os.path.join(folder, marker), os.path.join(out, marker))
        for entry in os.scandir(folder):
            if entry.is_dir(follow_symlinks=False) and not os.path.lexists(os.path.join(out, entry.name)):
                os.rename(entry.path, os.path.join(out, entry.name))
        shutil.rmtree(folder, ignore_errors=True)


def _carry(out: str, staged: str, skip: set) -> list[str] | None:
    """Hard-link the entries of ``out`` that belong to no result set (the lock file, a user's files) into
    ``staged``; returns the names of the user's folders (moved after the switch), or None when a file cannot
    be linked (another file system, links refused): then the set is written in place."""
    folders = []
    for entry in os.scandir(out):
        if entry.name in skip or entry.name.startswith(TEMP_PREFIX):
            continue
        if entry.is_dir(follow_symlinks=False):
            folders.append(entry.name)
            continue
        try:
            os.link(entry.path, os.path.join(staged, entry.name), follow_symlinks=False)
        except OSError:
            return None
    return folders


def write_set(out: str, files: dict, marker: str, marker_obj: dict, what: str = "run") -> list[str]:
    """Write a result set into the folder ``out`` so that it always holds one complete set, the old or the new.

    ``files`` are ``{name: writer(path)}``; the JSON ``marker`` (e.g. ``result.json``, with ``marker_obj``
    and the set's file names under ``files``) is written last. The set is written into a folder beside
    ``out`` (``.tmp-set-<name>-*``), which then takes ``out``'s place in one step (Linux
    ``renameat2(RENAME_EXCHANGE)``; elsewhere two renames, a gap a rerun repairs); entries of ``out`` that
    belong to no result set (a user's files and folders) stay. Files of the previous set that the new one
    does not write go with it. SIGINT and SIGTERM wait until the switch is done (:func:`trackopt.interrupts
    .deferred`), so only a kill -9 or a power cut can stop a save midway, and then the old set stays
    whole; a rerun clears what is left beside ``out``. Where no folder can be made beside ``out`` (its
    parent is read-only, ``out`` is a mount point or on a file system without hard links), the set is
    written into ``out`` itself: every file first under a temporary name, then renamed into place with the
    marker last, so only a kill in those milliseconds can mix the sets. Holds :func:`locked` on ``out``.
    Returns the paths of the set in ``out``, the marker last.
    """
    import shutil

    from . import interrupts

    out_real = os.path.realpath(out)  # a folder reached by a link: its target is replaced, not the link
    os.makedirs(out_real, exist_ok=True)
    names = list(files) + [marker]
    with locked(out_real, what, reentrant=True):
        remove_temporaries(out_real)
        _recover(out_real, marker)
        old = _set_names(out_real, marker)
        with interrupts.deferred():
            staged = None
            try:
                staged = tempfile.mkdtemp(prefix=f"{SET_PREFIX}{os.path.basename(out_real)}-",
                                          dir=os.path.dirname(out_real))
            except OSError:
                pass
            switched = False
            try:
                folders = None if staged is None else _carry(out_real, staged, old | set(names))
                if folders is None:
                    _write_in_place(out_real, files, marker, marker_obj, old)
                else:
                    os.chmod(staged, os.stat(out_real).st_mode & 0o7777)
                    for name, write in files.items():
                        write(os.path.join(staged, name))
                    write_json(os.path.join(staged, marker), {**marker_obj, "files": names})
                    try:
                        switched = _switch(staged, out_real)
                    except OSError as exc:
                        if exc.errno not in (errno.EXDEV, errno.EBUSY):
                            raise
                    if switched:  # staged now holds the previous set and the user's folders
                        for name in folders:
                            os.rename(os.path.join(staged, name), os.path.join(out_real, name))
                    else:  # out is a mount point: write in place
                        _write_in_place(out_real, files, marker, marker_obj, old)
            finally:
                if staged is not None and os.path.isdir(staged):
                    shutil.rmtree(staged, ignore_errors=True)
    return [os.path.join(out, name) for name in names]


def _switch(staged: str, out: str) -> bool:
    """Put the folder ``staged`` in place of ``out``; ``staged`` then holds what ``out`` held."""
    if _exchange(staged, out):
        return True
    parked = staged + "-old"
    os.rename(out, parked)
    try:
        os.rename(staged, out)
    except OSError:
        os.rename(parked, out)
        raise
    os.rename(parked, staged)
    return True


def _write_in_place(out: str, files: dict, marker: str, marker_obj: dict, old: set) -> None:
    """The fallback of :func:`write_set`: every file under a temporary name first, then each renamed into
    place, the files of the previous set it does not write removed, and the marker last."""
    names = list(files) + [marker]
    temps = {}
    try:
        for name, write in files.items():
            temps[name] = os.path.join(out, f"{TEMP_PREFIX}set-{name}")
            write(temps[name])
        marker_path = os.path.join(out, marker)
        if os.path.exists(marker_path):
            os.unlink(marker_path)
        for name, tmp in temps.items():
            os.replace(tmp, os.path.join(out, name))
        for name in old - set(names):
            try:
                os.unlink(os.path.join(out, name))
            except OSError:
                pass
        write_json(marker_path, {**marker_obj, "files": names})
    finally:
        for tmp in temps.values():
            if os.path.exists(tmp):
                os.unlink(tmp)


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
