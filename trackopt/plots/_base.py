"""The one backend rule and the one atomic save for every figure of trackopt."""

from __future__ import annotations

from ..io import write_atomic

__all__ = ["pyplot", "save"]


def pyplot():
    """``matplotlib.pyplot``, switched to the Agg backend unless a non-interactive one is already chosen."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        try:
            matplotlib.use("Agg")
        except Exception:  # an interactive session already chose a backend
            pass
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: str, dpi: int = 120, crop: bool = True) -> None:
    """Save ``fig`` to ``path`` atomically (:func:`trackopt.io.write_atomic`) and close it.

    ``crop``: cut the image to what is drawn (``bbox_inches="tight"``, which draws the figure twice), so
    that a legend or label outside the figure's frame is kept. A figure laid out by ``tight_layout`` with
    everything inside its frame can pass False."""
    import os


    fmt = os.path.splitext(path)[1].lstrip(".") or "png"
    write_atomic(path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight" if crop else None))
    pyplot().close(fig)
