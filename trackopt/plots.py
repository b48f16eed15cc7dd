"""Figures for analysis results: mode shapes and pole maps (matplotlib, Agg backend).

Plotting lives at the end of the pipeline: these functions take result objects, return figures and never
compute physics of their own. :func:`save` writes a figure atomically.
"""

from __future__ import annotations

import math

import numpy as np


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        try:
            matplotlib.use("Agg")
        except Exception:  # an interactive session already chose a backend
            pass
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: str) -> None:
    """Save ``fig`` to ``path`` atomically and close it."""
    from .cli import save_figure

    save_figure(fig, path)


def mode_shapes(analysis, max_modes: int = 12):
    """Bar charts of the undamped mode shapes (mass-normalised, scaled to a peak of 1), one per mode."""
    plt = _plt()
    modes = analysis.undamped_modes[:max_modes]
    shapes = np.asarray(analysis.undamped_shapes)
    n2 = shapes.shape[0]
    labels = [analysis.model.network.dof_label(d) for d in analysis.model.dof_names[:n2]]
    ncol = min(3, len(modes))
    nrow = math.ceil(len(modes) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 2.2 + 0.35 * n2 * nrow), squeeze=False)
    for ax, mode in zip(axes.flat, modes):
        phi = shapes[:, mode["index"] - 1]
        phi = phi / (np.max(np.abs(phi)) or 1.0)
        ax.barh(range(n2), phi, color=["tab:blue" if v >= 0 else "tab:red" for v in phi])
        ax.set_yticks(range(n2))
        ax.set_yticklabels(labels, fontsize=7)
        ax.invert_yaxis()
        ax.set_xlim(-1.1, 1.1)
        ax.axvline(0, color="k", lw=0.5)
        ax.set_title(f"{mode['hz']:.3f} Hz: {mode['shape']}", fontsize=8)
    for ax in list(axes.flat)[len(modes):]:
        ax.set_visible(False)
    fig.suptitle(f"{analysis.model.name}: undamped mode shapes", fontsize=10)
    fig.tight_layout()
    return fig


def pole_map(analysis):
    """Eigenvalues in the complex plane (rad/s) with lines of constant damping ratio."""
    plt = _plt()
    lam = np.asarray(analysis.eigenvalues)
    fig, ax = plt.subplots(figsize=(6.5, 5))
    stable = lam.real <= 0
    ax.plot(lam.real[stable], lam.imag[stable], "x", color="tab:blue", label="stable")
    if (~stable).any():
        ax.plot(lam.real[~stable], lam.imag[~stable], "x", color="tab:red", label="unstable")
    r = 1.05 * max(np.max(np.abs(lam)), 1e-12)
    for zeta in (0.05, 0.1, 0.2, 0.5):
        t = math.acos(zeta)
        for s in (1, -1):
            ax.plot([0, -r * math.cos(t)], [0, s * r * math.sin(t)], ":", color="0.6", lw=0.8)
        ax.annotate(f"ζ={zeta}", (-r * math.cos(t), r * math.sin(t)), fontsize=7, color="0.4")
    ax.axvline(0, color="k", lw=0.6)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("Re λ [1/s]")
    ax.set_ylabel("Im λ [rad/s]")
    ax.set_title(f"{analysis.model.name}: pole map")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig
