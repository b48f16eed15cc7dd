"""The one backend rule and the one atomic save for every figure of trackopt."""

from __future__ import annotations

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
    """Save ``fig`` to ``path`` atomically (:func:`trackopt.io.save_figure`, ``crop`` as there) and close it."""
    from ..io import save_figure

    save_figure(fig, path, dpi=dpi, crop=crop)
