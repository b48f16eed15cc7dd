"""File output and the compilation cache: what results, stores and CLIs share.

Outputs are written to a temporary file in the target folder and renamed, so an interrupted run leaves
nothing half-written; they get the mode of any new file (``0o666 & ~umask``), not the temporary file's
0600.
"""

from __future__ import annotations

import json
import os
import tempfile
from typing import Callable

__all__ = ["enable_compilation_cache", "write_text", "write_json", "save_figure"]


def enable_compilation_cache() -> None:
    """Use JAX's persistent compilation cache (``$TRACKOPT_CACHE`` or ~/.cache/trackopt/jax)."""
    import jax

    path = os.environ.get("TRACKOPT_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "trackopt", "jax")
    try:
        os.makedirs(path, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", path)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.1)
    except (OSError, AttributeError):  # read-only home or an old JAX: run without the cache
        pass


def _new_file_mode() -> int:
    """The mode ``open()`` gives a new file, ``0o666 & ~umask``; the umask can only be read by setting it."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _atomic(path: str, write: Callable[[str], None]) -> None:
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(path)[1], dir=directory)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, _new_file_mode())  # mkstemp creates 0600; the output should read like any other file
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text(path: str, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""

    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    _atomic(path, write)


def write_json(path: str, obj) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically."""
    write_text(path, json.dumps(obj, indent=2) + "\n")


def save_figure(fig, path: str, dpi: int = 120) -> None:
    """Save a matplotlib figure atomically and close it."""
    import matplotlib.pyplot as plt

    fmt = os.path.splitext(path)[1].lstrip(".") or "png"
    _atomic(path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight"))
    plt.close(fig)
