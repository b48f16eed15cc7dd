"""A study's results on disk: chunked, written as chunks finish, resumable after an interruption.

:func:`trackopt.study.run` evaluates a study chunk by chunk and hands each finished chunk here;
:func:`load_results` reads the table back as :class:`Results`.

Files in the output folder
--------------------------
``study.json`` (definition, its hash, columns, status), ``chunks/chunk-NNNNNN.npy`` (one per finished
chunk, written to a temporary file and renamed: the record of progress), ``results.csv`` (appended and
fsynced as chunks finish; rebuilt from the chunk files on resume, so a kill mid-row loses nothing) and,
with ``format: npy``, ``results.npy`` (float64 (n, columns), assembled at the end without holding it in
memory). Once the study is complete the chunk files are removed (and ``chunks/`` with them unless it
holds a user's own files or folders, which are never touched). Rerunning the same command resumes; a
changed study definition or config is refused unless ``--restart`` (or a new ``--out``).

A full disk (ENOSPC, or a quota: EDQUOT, or a file-size limit: EFBIG) while writing is a one-line :class:`~trackopt.errors.ConfigError`
("no space left on device writing PATH; free space and rerun to resume"): a chunk file is written to a
temporary file that is removed again, and results.csv is cut back to its last whole row, so the
finished chunks stay and a rerun resumes from them (:func:`load_results` also ignores a last line without
its newline, should a crash leave one).

A table (a chunk, the CSV, the npy file) has one row per design and the columns ``index`` (the design's
position in the study, stored as float), the study's parameters (SI), the outputs of
:func:`trackopt.study.outputs.evaluate_fn` and ``status`` (0: evaluated; otherwise the design breaks a
physical rule and its outputs are NaN, see :mod:`trackopt.study.validity`; the count is ``invalid`` in
study.json).
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import glob
import hashlib
import io
import json
import os
from typing import Callable, Mapping

import numpy as np

from .. import __version__
from .._compile.cache import value_fingerprint
from ..errors import ConfigError, suggest
from ..io import locked as locked_folder, write_json, write_set, write_text

__all__ = ["Results", "load_results", "fingerprint", "prepare", "locked", "chunk_path", "save_npy", "rebuild_csv",
           "append_rows", "CsvAppender", "no_space", "count_invalid", "complete_invalid", "finish", "COMPLETE", "MISMATCH",
           "MANIFEST", "CSV", "NPY"]

#: errno values of a full disk or quota, and of a file-size limit (``ulimit -f``: Python ignores SIGXFSZ)
_NO_SPACE = {errno.ENOSPC, errno.EFBIG} | ({errno.EDQUOT} if hasattr(errno, "EDQUOT") else set())
_write = os.write  # every byte of a chunk file, results.csv and results.npy goes through this (a test hook)


@contextlib.contextmanager
def no_space(path: str, exact: bool = False):
    """Turn a full disk while writing into the one-line ConfigError of the module docstring, naming ``path``
    (``exact``) or else the file the error names, if any, in the folder ``path``."""
    try:
        yield
    except OSError as exc:
        if exc.errno in _NO_SPACE:
            where = exc.filename if not exact and isinstance(exc.filename, str) and exc.filename else path
            if exc.errno == errno.EFBIG:
                raise ConfigError("", f"file size limit reached writing {where}; raise the limit (ulimit -f) and "
                                      "rerun to resume") from None
            raise ConfigError("", f"no space left on device writing {where}; free space and rerun to resume") from None
        raise


def _space(path: str):
    return no_space(path, exact=True)


def _write_all(fd: int, data) -> None:
    view = memoryview(data).cast("B")
    while view.nbytes:
        n = _write(fd, view)
        view = view[n:]


def _is_file(path: str) -> bool:
    return os.path.isfile(path) and not os.path.islink(path)


def _own_files(out: str) -> list[str]:
    """The study's own files in ``out/chunks``: chunk files and temporaries (plain files, never a folder)."""
    paths = glob.glob(os.path.join(out, CHUNKS, "chunk-*.npy")) + glob.glob(os.path.join(out, CHUNKS, ".tmp-*"))
    return [p for p in paths if _is_file(p)]

MANIFEST, CSV, NPY, CHUNKS, LOCK = "study.json", "results.csv", "results.npy", "chunks", ".lock"
COMPLETE, MISMATCH = -1, -2  # codes of prepare() besides the number of finished chunks


@dataclasses.dataclass
class Results:
    """A study's table: ``data`` (n, 1 + d + m) float64 with ``columns`` (index, parameters, outputs).

    ``results["f_1"]`` (a column, by its name with or without the unit); ``results.grid("f_1")`` reshapes a
    grid study's column to (points of parameter 1, points of parameter 2, ...).
    """

    columns: tuple
    data: np.ndarray
    grid_shape: tuple | None = None
    #: How many columns after ``index`` are the study's parameters (None: read from the grid or the names).
    n_parameters: int | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.columns:
            match = [c for c in self.columns if c.rsplit(" [", 1)[0] == name]
            if len(match) != 1:
                raise KeyError(f"no column '{name}'{suggest(name, self.columns)}")
            name = match[0]
        return self.data[:, self.columns.index(name)]

    def grid(self, name: str) -> np.ndarray:
        """A column of a grid study reshaped to the grid, first axis = first parameter."""
        if self.grid_shape is None:
            raise ValueError("grid() needs a grid study")
        return self[name].reshape(self.grid_shape)

    @property
    def parameters(self) -> tuple:
        """The parameter columns (between ``index`` and the outputs)."""
        names = [c for c in self.columns[1:] if c != "status"]
        n_params = self.n_parameters
        if n_params is None:
            n_params = len(self.grid_shape) if self.grid_shape is not None else 1
        return tuple(names[:n_params])

    @property
    def outputs(self) -> tuple:
        """The output columns."""
        return tuple(c for c in self.columns[1 + len(self.parameters):] if c != "status")

    def _evaluated(self) -> np.ndarray:
        status = self["status"] if "status" in self.columns else np.zeros(len(self.data))
        return status == 0

    def table(self) -> str:
        """A summary: the number of designs, and per column its least, median and largest value over the
        evaluated designs (status 0)."""
        ok = self._evaluated()
        lines = [f"{len(self.data)} designs, {int(np.count_nonzero(ok))} evaluated"
                 + (f" (a grid of {' x '.join(map(str, self.grid_shape))})" if self.grid_shape else ""),
                 f"  {'column':<48} {'min':>12} {'median':>12} {'max':>12}"]
        for name in self.parameters + self.outputs:
            x = self[name][ok]
            x = x[np.isfinite(x)]
            cells = [f"{v:>12.5g}" for v in (np.min(x), np.median(x), np.max(x))] if x.size else ["-".rjust(12)] * 3
            lines.append(f"  {name[:48]:<48} " + " ".join(cells))
        return "\n".join(lines)

    def to_json(self) -> dict:
        """The table's shape and per-column summary (the rows themselves are the CSV of :meth:`save`)."""
        ok = self._evaluated()

        def stats(x):
            x = x[ok]
            x = x[np.isfinite(x)]
            return {"min": float(np.min(x)), "median": float(np.median(x)), "max": float(np.max(x))} if x.size else None

        return {"n": int(len(self.data)), "evaluated": int(np.count_nonzero(ok)), "columns": list(self.columns),
                "grid_shape": None if self.grid_shape is None else list(self.grid_shape),
                "parameters": list(self.parameters), "outputs": list(self.outputs),
                "summary": {c: stats(self[c]) for c in self.parameters + self.outputs}}

    def plot(self, max_outputs: int = 6) -> dict:
        """The figures: ``{"results.png": figure}``, each of the first ``max_outputs`` outputs against the
        first parameter (a scatter of the evaluated designs)."""
        from .. import plots

        return {"results.png": plots.study_scatter(self, max_outputs)}

    def save(self, out: str, progress: Callable[[str], None] | None = None) -> list[str]:
        """Write ``results.csv`` (every row), the figures and ``results.json`` (:meth:`to_json`, last) into
        ``out`` as one result set (:func:`trackopt.io.write_set`); returns the paths."""
        from .. import plots

        say = progress or (lambda msg: None)
        header = ",".join(f'"{c}"' for c in self.columns)
        text = header + "\n" + "".join(",".join(repr(float(v)) for v in row) + "\n" for row in self.data)
        files = {"results.csv": lambda path: write_text(path, text)}
        files.update({name: (lambda path, fig=fig: plots.save(fig, path)) for name, fig in self.plot().items()})
        written = write_set(out, files, "results.json", self.to_json(), "study results")
        for path in written:
            say(f"wrote {path}")
        return written




def load_results(out: str) -> Results:
    """Read a study's table from ``out`` (results.npy if present, else results.csv; a partial study's CSV
    holds its finished chunks)."""
    with open(os.path.join(out, MANIFEST), encoding="utf-8") as fh:
        manifest = json.load(fh)
    columns = tuple(manifest["columns"])
    npy = os.path.join(out, NPY)
    if os.path.exists(npy):
        data = np.load(npy)
    else:
        import csv

        with open(os.path.join(out, CSV), encoding="utf-8", newline="") as fh:
            lines = fh.read().split("\n")
        # every whole row ends in a newline: a last line without one is a row a crash cut off (dropped)
        reader = csv.reader(lines[1:-1])
        data = np.array([[float(v) for v in row] for row in reader], float).reshape(-1, len(columns))
    shape = tuple(manifest["grid_shape"]) if manifest.get("design_type") == "grid" else None
    return Results(columns, data, shape, manifest.get("n_parameters"))


def fingerprint(definition: Mapping, config_text: str, model=None) -> str:
    """sha256 of a study ``definition`` (JSON-able), its config's source, the model as read (``model``: its
    parsed content, so also every file the config names, such as ``vehicle.modal_data``, by what it holds)
    and the trackopt version: a resumed study must match it."""

    definition = {**definition, "config_sha256": hashlib.sha256(config_text.encode()).hexdigest(),
                  "trackopt": __version__}
    if model is not None:
        # a model that cannot be described completely (a user's own function in it) keeps the config text
        # alone, and the repr of what it holds
        definition["model"] = value_fingerprint(model) or hashlib.sha256(repr(model).encode()).hexdigest()
    return hashlib.sha256(json.dumps(definition, sort_keys=True).encode()).hexdigest()


def prepare(out: str, manifest: Mapping, *, restart: bool = False) -> int:
    """Make ``out`` ready for the study that ``manifest`` describes (keys ``fingerprint``, ``n_chunks``,
    ``columns``, …; written as study.json) and say where to start.

    Returns the number of chunks already finished (kept), :data:`COMPLETE` when ``out`` holds this study
    complete, or :data:`MISMATCH` when it holds another study (nothing is touched then). ``restart`` (or an
    unreadable study.json) discards what ``out`` holds.
    """
    os.makedirs(out, exist_ok=True)
    manifest_path = os.path.join(out, MANIFEST)
    old = None
    if os.path.exists(manifest_path):
        try:
            with open(manifest_path, encoding="utf-8") as fh:
                old = json.load(fh)
        except (OSError, ValueError):
            old = None
    if restart or old is None:
        # only the study's own files: chunk files, their temporaries, the results (never a user's file)
        for path in _own_files(out) + [os.path.join(out, f) for f in (CSV, NPY)]:
            if _is_file(path):
                os.unlink(path)
        old = None
    if old is not None and old.get("fingerprint") != manifest["fingerprint"]:
        return MISMATCH
    if old is not None and old.get("status") == "complete":
        return COMPLETE
    os.makedirs(os.path.join(out, CHUNKS), exist_ok=True)
    for i in range(manifest["n_chunks"]):  # a folder where a chunk file goes would stop the run midway
        path = chunk_path(out, i)
        if not os.path.lexists(path):
            break
        if not _is_file(path):
            raise ConfigError("--out", f"'{path}' is in the way of the study's chunk file (it is not a plain "
                                       "file); move it away and rerun")
    with _space(manifest_path):
        write_json(manifest_path, dict(manifest))
    return _completed_chunks(out, manifest["n_chunks"], len(manifest["columns"]))


def chunk_path(out: str, i: int) -> str:
    """The file of chunk ``i`` in ``out``."""
    return os.path.join(out, CHUNKS, f"chunk-{i:06d}.npy")


def _npy_header(dtype, shape) -> bytes:
    """The .npy header np.save writes for a C-ordered array of ``dtype`` and ``shape`` (format 1.0)."""
    from numpy.lib import format as npy_format

    buf = io.BytesIO()
    npy_format.write_array_header_1_0(buf, {"descr": npy_format.dtype_to_descr(np.dtype(dtype)),
                                            "fortran_order": False, "shape": tuple(shape)})
    return buf.getvalue()


@contextlib.contextmanager
def _atomic_fd(path: str):
    """An fd on a temporary file beside ``path``, fsynced and renamed to ``path`` on success, removed on any
    failure (a full disk included: then the one-line ConfigError)."""
    tmp = os.path.join(os.path.dirname(path), f".tmp-{os.path.basename(path)}")
    with _space(path):
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        try:
            try:
                yield fd
                os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise


def save_npy(path: str, array: np.ndarray) -> None:
    """The .npy file of ``array`` (the bytes of np.save) via a temporary file, fsync and rename: the file
    exists complete or not at all."""
    array = np.ascontiguousarray(array)
    with _atomic_fd(path) as fd:
        _write_all(fd, _npy_header(array.dtype, array.shape))
        _write_all(fd, array.reshape(-1).view(np.uint8))


def _fmt_rows(table: np.ndarray) -> str:
    # repr-exact floats (17 significant digits), so the CSV round-trips bit for bit; index as an integer.
    lines = []
    for row in table:
        lines.append(",".join([str(int(row[0]))] + [repr(float(v)) for v in row[1:]]))
    return "\n".join(lines) + "\n"


def _csv_header(columns) -> str:
    return ",".join(f'"{c}"' if "," in c else c for c in columns) + "\n"


def append_rows(fh, table: np.ndarray) -> None:
    """Append the rows of ``table`` (k, columns) to the open results.csv ``fh`` and fsync them."""
    fh.write(_fmt_rows(table))
    fh.flush()
    os.fsync(fh.fileno())


class CsvAppender:
    """results.csv of ``out``, open for appending whole chunks of rows: one buffer per chunk, fsynced; on
    any failure (a full disk, Ctrl-C) the file is cut back to its last whole row before the error goes on."""

    def __init__(self, out: str):
        self.path = os.path.join(out, CSV)
        self.fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)

    def append(self, table: np.ndarray) -> None:
        data = _fmt_rows(table).encode("utf-8")
        size = os.fstat(self.fd).st_size
        try:
            with _space(self.path):
                _write_all(self.fd, data)
                os.fsync(self.fd)
        except BaseException:
            with contextlib.suppress(OSError):
                os.ftruncate(self.fd, size)  # needs no space
            raise

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def _completed_chunks(out: str, n_chunks: int, width: int) -> int:
    """How many chunk files 0, 1, … exist complete (in order); later strays are removed."""
    done = 0
    while done < n_chunks and _is_file(chunk_path(out, done)):
        try:
            arr = np.load(chunk_path(out, done), mmap_mode="r")
            if arr.ndim != 2 or arr.shape[1] != width:
                break
        except (ValueError, OSError):
            break
        done += 1
    for path in glob.glob(os.path.join(out, CHUNKS, "*")):
        name = os.path.basename(path)
        stray_chunk = name.startswith("chunk-") and name.endswith(".npy") and name[6:-4].isdigit() \
            and int(name[6:-4]) >= done
        if (name.startswith(".tmp-") or stray_chunk) and _is_file(path):  # a user's folder is left alone
            os.unlink(path)
    return done


def count_invalid(out: str, n_chunks: int) -> int:
    """Designs whose ``status`` (the last column) is not 0 in the first ``n_chunks`` chunk files."""
    total = 0
    for i in range(n_chunks):
        status = np.load(chunk_path(out, i), mmap_mode="r")[:, -1]
        total += int(np.count_nonzero(status != 0))
    return total


def complete_invalid(out: str) -> int:
    """``invalid`` of a complete study's study.json (0 if absent)."""
    try:
        with open(os.path.join(out, MANIFEST), encoding="utf-8") as fh:
            return int(json.load(fh).get("invalid") or 0)
    except (OSError, ValueError, TypeError):
        return 0


def locked(out: str):
    """Hold an exclusive lock on the study folder ``out`` (``out/.lock``) for the duration of a run
    (:func:`trackopt.io.locked`): a second run into the same folder is refused at once with a ConfigError
    naming ``--out``, since two runs appending to one results.csv would lose rows."""

    return locked_folder(out, "study run", LOCK)


def rebuild_csv(out: str, columns, done: int) -> None:
    """results.csv from the first ``done`` chunk files, streamed, via a temporary file and a rename."""
    with _atomic_fd(os.path.join(out, CSV)) as fd:
        _write_all(fd, _csv_header(columns).encode("utf-8"))
        for i in range(done):
            _write_all(fd, _fmt_rows(np.load(chunk_path(out, i))).encode("utf-8"))


def _assemble_npy(out: str, n: int, width: int, n_chunks: int) -> None:
    # written in order, a chunk at a time (not a memory map: a full disk under a map is a SIGBUS)
    with _atomic_fd(os.path.join(out, NPY)) as fd:
        _write_all(fd, _npy_header(np.float64, (n, width)))
        for i in range(n_chunks):
            part = np.ascontiguousarray(np.load(chunk_path(out, i)), dtype=np.float64)
            _write_all(fd, part.reshape(-1).view(np.uint8))


def finish(out: str, manifest: Mapping, *, npy: bool) -> None:
    """Close a complete study: results.npy from the chunks (if ``npy``), study.json marked complete, the
    chunk files removed."""
    if npy:
        _assemble_npy(out, manifest["n"], len(manifest["columns"]), manifest["n_chunks"])
    with _space(os.path.join(out, MANIFEST)):
        write_json(os.path.join(out, MANIFEST), {**manifest, "status": "complete"})
    for path in _own_files(out):
        os.unlink(path)
    chunks = os.path.join(out, CHUNKS)
    if os.path.isdir(chunks) and not os.listdir(chunks):  # a user's own file or folder there keeps it
        os.rmdir(chunks)
