"""The derivative check: a design problem's AD gradients against finite differences, with a verdict.

``python -m trackopt.optimize CONFIG --check-gradients`` prints :func:`check_gradients`' rows and
:func:`gradient_summary`'s lines, and exits 1 on FAIL.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .problem import Problem

__all__ = ["check_gradients", "gradient_summary", "GRADIENT_RTOL", "GRADIENT_FLOOR", "ROUNDOFF_EPS"]


#: A gradient row agrees when its relative error is at most this (central differences with a 1e-6 relative
#: step are accurate to ~1e-8 on a smooth function; the rest is the margin for round-off in the responses).
GRADIENT_RTOL = 1e-4
#: Log-sensitivities |θ ∂f/∂θ| below this (f normalised: objective terms by their baseline value,
#: constraints as g) are not compared: both derivatives are round-off.
GRADIENT_FLOOR = 1e-8
#: The round-off of a function value, in units of its machine epsilon: its finite difference is uncertain by
#: about this × eps × |f| / the relative step (an eigen-solve or a frequency-response integral carries
#: up to ~1e-13 relative error).
ROUNDOFF_EPS = 1000.0


def check_gradients(pr: Problem, theta=None, rel_step: float = 1e-6, rtol: float = GRADIENT_RTOL) -> list[dict]:
    """Gradients of every objective term (per load case, divided by its baseline value, weighted) and of
    every constraint entry (its normalised g) against finite differences, with a verdict per row.

    Derivatives are taken in the physical design variables at ``theta`` (default: the baseline), with a
    step ``h_j = rel_step · |θ_j|`` (``rel_step`` times the bounds' span for a variable at 0), and compared
    as log-sensitivities ``θ_j ∂f/∂θ_j`` (the change of f per relative change of θ_j, so N/m and kN·s/m
    variables are compared alike). A difference quotient is uncertain by the round-off of the values it
    divides, about :data:`ROUNDOFF_EPS` · eps · |f| / ``rel_step`` in those units, which every comparison
    allows for. The objective itself is the max (or mean) of its terms over the load cases; its terms are
    checked one by one, since at the baseline every case's normalised term is 1 and the max has a kink there.

    Each row is ``{function, variable, analytic, fd, rel_error, verdict}`` with ``verdict`` one of
    ``"ok"`` (relative error ≤ ``rtol``, beyond the round-off), ``"kink"`` (the central difference
    disagrees, but a one-sided one agrees: a mode crossing, a tie of a min or max; checked one-sided),
    ``"small"`` (both within the round-off or below :data:`GRADIENT_FLOOR`: nothing to compare),
    ``"FAIL"`` or ``"not finite"``.
    """
    theta = np.asarray(pr.baseline_theta if theta is None else theta, float)
    weights = np.asarray([t.weight for t in pr.terms], float)
    scale = np.asarray(pr.term_scale, float)
    applied = np.asarray(pr.applied, bool)
    eps = float(np.finfo(float).eps)

    def values(t):
        ev = pr.evaluate_all(t)
        terms = (ev["terms"] * jnp.asarray(weights / scale)).ravel()
        return jnp.concatenate([terms, ev["g"]])

    # One compiled program gives both the values and a directional derivative (forward mode): the
    # analytic column j is its tangent along e_j, the finite differences are its values at θ ± h_j e_j.
    jvp = jax.jit(lambda t, e: jax.jvp(values, (t,), (e,)))
    zero = np.zeros_like(theta)
    term_names = [t.label if pr.n_cases == 1 else f"{t.label} [{case}]" for case in pr.case_names for t in pr.terms]
    names = [f"objective term {n}" for n in term_names] + pr.constraint_labels
    keep = np.concatenate([np.ones(len(term_names), bool), applied])
    f0 = np.asarray(jvp(theta, zero)[0])
    rows = []
    for j, v in enumerate(pr.variables):
        x = abs(float(theta[j])) or (v.hi - v.lo)  # the variable's scale
        h = rel_step * x
        e = zero.copy()
        e[j] = 1.0
        analytic = np.asarray(jvp(theta, e)[1])
        plus, minus = np.asarray(jvp(theta + h * e, zero)[0]), np.asarray(jvp(theta - h * e, zero)[0])
        fd = (plus - minus) / (2 * h)
        for i, name in enumerate(names):
            if not keep[i]:
                continue
            a, b = float(analytic[i]), float(fd[i])
            noise = ROUNDOFF_EPS * eps * max(abs(f0[i]), abs(plus[i]), abs(minus[i])) / rel_step
            big = max(abs(a), abs(b)) * x
            diff = abs(a - b) * x
            rel = 0.0 if big == 0 else diff / big
            if not (math.isfinite(a) and math.isfinite(b)):
                verdict = "not finite"
            elif big <= max(GRADIENT_FLOOR, noise):
                verdict = "small"
            elif diff <= rtol * big + noise:
                verdict = "ok"
            else:
                sides = ((plus[i] - f0[i]) / h, (f0[i] - minus[i]) / h)
                agree = any(abs(a - s_) * x <= rtol * max(abs(a), abs(s_)) * x + 2 * noise for s_ in sides)
                verdict = "kink" if agree else "FAIL"
            rows.append({"function": name, "variable": v.name, "analytic": a, "fd": b, "rel_error": rel,
                         "verdict": verdict})
    return rows


def gradient_summary(rows: list[dict], rtol: float = GRADIENT_RTOL) -> tuple[list[str], bool]:
    """Summary lines of :func:`check_gradients` rows ending in ``PASS`` or ``FAIL``, and whether it passed.

    Rows that are not finite (NaN or inf) or that disagree beyond ``rtol`` both ways fail the check; they
    are counted and the first is named, never dropped. Rows at a kink (checked one-sided) are counted."""
    bad = [r for r in rows if not (math.isfinite(r["analytic"]) and math.isfinite(r["fd"]))]
    verdict = {id(r): r.get("verdict") or ("not finite" if r in bad else "ok" if r["rel_error"] <= rtol else "FAIL")
               for r in rows}
    failed = [r for r in rows if verdict[id(r)] == "FAIL"]
    kinks = [r for r in rows if verdict[id(r)] == "kink"]
    compared = [r for r in rows if verdict[id(r)] in ("ok", "kink", "FAIL")]
    lines = []
    if bad:
        first = bad[0]
        lines.append(f"{len(bad)} of {len(rows)} rows are not finite (NaN or inf), first: "
                     f"{first['function']} / {first['variable']}: the model or a constraint is undefined there")
    if failed:
        worst = max(failed, key=lambda r: r["rel_error"])
        lines.append(f"{len(failed)} of {len(compared)} compared rows disagree beyond {rtol:g} (central and one-sided), "
                     f"worst: {worst['function']} / {worst['variable']}: relative error {worst['rel_error']:.2e}")
    if compared:
        smooth = [r["rel_error"] for r in compared if verdict[id(r)] == "ok"]
        if smooth:
            lines.append(f"largest relative error of the smooth rows: {max(smooth):.2e} (tolerance {rtol:g}, over "
                         f"{len(smooth)} rows)")
        if kinks:
            lines.append(f"{len(kinks)} row(s) at a kink (a mode crossing, a tie of a min or max) agree one-sided")
    else:
        lines.append(f"no row with a log-sensitivity above {GRADIENT_FLOOR:g} to compare")
    ok = not bad and not failed and bool(compared)
    lines.append("PASS" if ok else "FAIL")
    return lines, ok
