"""The study runner: chunk by chunk, over every device, resumable (see :mod:`trackopt.study.definition`)."""

from __future__ import annotations

import contextlib
import time
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from .. import interrupts
from ..errors import ConfigError
from ..units import si_unit
from . import store as study_store
from .definition import Study
from .devices import Sharded
from .limits import check_chunk_memory
from .outputs import evaluate_fn
from .validity import STATUS_CODES, STATUS_OK, status_fn

__all__ = ["run", "Interrupted", "STATUS_COLUMN", "row_fn"]

#: The last column of every table: 0 for an evaluated design, else why it was not (validity.STATUS_CODES).
STATUS_COLUMN = "status"


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`run`; ``saved`` designs (whole chunks, from the first) are in chunk files."""

    def __init__(self, saved: int, n: int):
        super().__init__(saved, n)
        self.saved, self.n = saved, n


def run(study: Study, out: str, *, progress: Callable[[int, int], None] | None = None, restart: bool = False,
        max_chunks: int | None = None, chunk_saved: Callable[[int], None] | None = None) -> dict:
    """Evaluate ``study`` into the folder ``out`` chunk by chunk, resuming what an earlier run left.

    Parameters
    ----------
    study : Study
    out : str
        Output folder (created). Holds study.json, results.csv / results.npy and, while running, chunks/.
    progress : callable, optional
        ``progress(designs_done, designs_total)`` after each chunk (and once at the start).
    restart : bool
        Discard what ``out`` holds instead of resuming.
    max_chunks : int, optional
        Evaluate at most this many chunks (≥ 1) in this call, then return (status "partial").
    chunk_saved : callable, optional
        ``chunk_saved(i)`` once chunk ``i``'s file is on disk, before its rows are appended to results.csv
        (the record of progress a resume starts from).

    Returns
    -------
    dict
        ``status`` ("complete" | "partial"), ``n``, ``done``, ``columns``, ``resumed_from`` (designs),
        ``invalid`` (designs of the ``done`` ones not evaluated: status ≠ 0), ``seconds`` and
        ``designs_per_s`` (of this call's evaluation, compilation included).

    Raises
    ------
    ConfigError
        ``out`` holds a different study (the definition or the config changed) and ``restart`` is False;
        one chunk would not fit in memory (names chunk_size); the disk is full (the finished chunks stay).
    Interrupted
        Ctrl-C (a KeyboardInterrupt), with the number of designs saved.
    """
    t0 = time.perf_counter()
    if max_chunks is not None and (isinstance(max_chunks, bool) or not isinstance(max_chunks, (int, np.integer))
                                   or max_chunks < 1):
        raise ValueError(f"max_chunks must be a positive integer, got {max_chunks!r}")
    writer = jax.process_index() == 0
    ev = evaluate_fn(study.model, study.design.names, study.outputs, f_hz=study.f_hz, speed_m_s=study.speed_m_s)
    columns = (("index",) + tuple(f"{a.name} [{si_unit(study.model.specs[a.name].kind)}]" for a in study.design.axes)
               + ev.columns + (STATUS_COLUMN,))
    n_dev = len(jax.devices())
    rows = -(-min(study.chunk_size, study.n) // n_dev) * n_dev  # a chunk padded to the devices
    check_chunk_memory(study, rows, n_dev, len(columns))  # before anything is allocated or written
    manifest = {"name": study.name, "fingerprint": study.fingerprint, "n": study.n, "chunk_size": study.chunk_size,
                "n_chunks": study.n_chunks, "format": study.format, "columns": list(columns),
                "design_type": study.design.type, "grid_shape": list(study.design.shape),
                "n_parameters": len(study.design.axes),
                "status_codes": {str(k): v for k, v in STATUS_CODES.items()}, "status": "running"}

    # a full disk anywhere else (the lock file, a folder) is the same one-line error as in the store
    with study_store.no_space(out), (study_store.locked(out) if writer else contextlib.nullcontext()):
        return _run_locked(study, out, ev, columns, manifest, writer, t0, progress, restart, max_chunks, rows,
                           chunk_saved)


def row_fn(study: Study, ev):
    """One design → its outputs (NaN where it is not evaluated) and its status code, last."""
    status = status_fn(study.model, study.design.names, study.speed_m_s)

    def row(x):
        code = status(x)
        y = ev.fn(x)
        return jnp.concatenate([jnp.where(code == STATUS_OK, y, jnp.nan), code[None]])

    return row


def _run_locked(study, out, ev, columns, manifest, writer, t0, progress, restart, max_chunks, rows,
                chunk_saved=None) -> dict:
    # Process 0 reads the folder and decides; with several processes the decision is broadcast, so every
    # process evaluates the same chunks (or none).
    code = study_store.prepare(out, manifest, restart=restart) if writer else 0
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        code = int(multihost_utils.broadcast_one_to_all(np.int64(code)))
    if code == study_store.MISMATCH:
        raise ConfigError("", f"{out} holds results of a different study: its definition, its config, a file "
                              "the config reads (such as vehicle.modal_data) or the trackopt version changed; use a "
                              "new --out, or --restart to discard them")
    if code == study_store.COMPLETE:
        return {"status": "complete", "n": study.n, "done": study.n, "columns": columns, "resumed_from": study.n,
                "invalid": study_store.complete_invalid(out) if writer else 0, "seconds": 0.0,
                "designs_per_s": 0.0}
    done_chunks = code
    csv = study.format in ("csv", "both")
    if writer and csv:
        study_store.rebuild_csv(out, columns, done_chunks)
    resumed_from = min(done_chunks * study.chunk_size, study.n)
    say = progress or (lambda done, total: None)
    say(resumed_from, study.n)

    evaluate = Sharded(row_fn(study, ev), len(ev.columns) + 1)
    last = study.n_chunks if max_chunks is None else min(study.n_chunks, done_chunks + int(max_chunks))
    appender = study_store.CsvAppender(out) if writer and csv else None
    saved = resumed_from  # designs in chunk files, from the first: what a resume keeps
    t_eval = time.perf_counter()
    try:
        for i in range(done_chunks, last):
            interrupts.check()  # an interrupt Python swallowed (during compilation) ends the run here
            start, stop = i * study.chunk_size, min((i + 1) * study.chunk_size, study.n)
            x = study.design.chunk(start, stop)
            y = evaluate(x, rows)
            table = np.concatenate([np.arange(start, stop, dtype=float)[:, None], x, y], axis=1)
            if writer:
                study_store.save_npy(study_store.chunk_path(out, i), table)
                saved = stop
                if chunk_saved is not None:
                    chunk_saved(i)
                if appender is not None:
                    appender.append(table)
            else:
                saved = stop
            say(stop, study.n)
        interrupts.check()
    except KeyboardInterrupt:
        raise Interrupted(saved, study.n) from None
    finally:
        if appender is not None:
            appender.close()
    seconds = time.perf_counter() - t_eval
    done = min(last * study.chunk_size, study.n)
    evaluated = done - resumed_from
    status = "complete" if last == study.n_chunks else "partial"
    invalid = study_store.count_invalid(out, last) if writer else 0
    if writer and status == "complete":
        study_store.finish(out, {**manifest, "invalid": invalid}, npy=study.format in ("npy", "both"))
    return {"status": status, "n": study.n, "done": done, "columns": columns, "invalid": invalid,
            "resumed_from": resumed_from, "seconds": time.perf_counter() - t0,
            "designs_per_s": evaluated / seconds if seconds > 0 else 0.0}
