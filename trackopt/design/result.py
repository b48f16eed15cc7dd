"""Optimise a model's suspension: :func:`optimize` runs a config's design problem and reports on it.

``python -m trackopt.optimize`` is a thin shell over :func:`optimize`; the result object writes
``result.json``, a markdown report and figures.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import time
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from .. import frequency, hunting, interrupts, modal
from .._compile.cache import identified_program, program_identity
from .._compile.flags import once_program_options
from .._numerics.eig import STABLE_RTOL
from ..io import write_set, write_text
from ..model import Model
from ..network import gravity_load
from ..outputs import Output, outputs, outputs as make_outputs
from ..response import (
    band_note, modes_below_band_note, reported_response, response_notes, response_outputs, response_summary
)
from ..units import format_quantity
from .case import GRAVITY
from .optimizer import Box, Result, Settings, minimize, sample_starts
from .problem import Problem, problem as build_problem

__all__ = ["OptimizationResult", "optimize", "check_gradients", "gradient_summary", "settings_of", "GRADIENT_RTOL",
           "GRADIENT_FLOOR", "ROUNDOFF_EPS"]


@dataclasses.dataclass
class OptimizationResult:
    """Baseline and optimised design of one problem, with the optimiser's record."""

    problem: Problem
    baseline: dict
    optimized: dict
    result: Result
    seed: int
    starts: int
    wall_time_s: float
    #: The baseline's half of the report, computed while the optimiser ran (:func:`optimize`), or None.
    prepared: _Prepared | None = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def converged(self) -> bool:
        return self.result.converged

    @property
    def feasible(self) -> bool:
        return self.result.feasible

    def bands_hz(self) -> list[list[float]]:
        sc = self.problem.model.scenario
        return [] if sc is None else [[b.lo_rad_s / (2 * math.pi), b.hi_rad_s / (2 * math.pi)] for b in sc.bands()]

    def before_after(self) -> dict:
        """The curves of the before/after figure, computed here so that figures compute no physics.

        Models with track inputs: ``kind "frf"``, the transmissibility |H| of the reported body's
        displacement at nominal speed on a log grid over the problem's band, per design and load case.
        With a modelled track (elements to the ground) also ``track_curves``: |H| of the leading wheel's load
        and of its force into the ground (N per m of profile), named by ``track_names``.
        Lateral models without track inputs: ``kind "damping"``, the least damping ratio of the oscillating
        roots against speed (1 m/s to 2 V_max). Otherwise ``kind "none"``.
        """

        pr = self.problem
        model = pr.model
        designs = ((self.baseline, "--", "baseline"), (self.optimized, "-", "optimised"))

        if model.network.inputs:
            rep = reported_response(model)
            f, v = _frf_grid(pr)
            prepared = self.prepared.curves if self.prepared is not None else None
            parts = [prepared or _frf_curves(pr, self.baseline, "--", "baseline"),
                     _frf_curves(pr, self.optimized, "-", "optimised")]
            out = {"kind": "frf", "f_hz": f, "curves": parts[0][0] + parts[1][0], "body": rep.body,
                   "motion": rep.motion, "speed_m_s": v}
            if rep.ground and rep.wheels:  # a modelled track: the leading wheel's load and its force into the ground
                out["track_names"] = (rep.wheels[0], rep.ground[0])
                out["track_curves"] = parts[0][1] + parts[1][1]
            return out
        if not model.network.has_contacts:
            return {"kind": "none"}
        sc = model.scenario
        vmax = sc.speed_max_m_s if sc is not None else model.params.get("speed", 50.0)
        v = np.linspace(1.0, 2.0 * vmax, 300)
        curves = []
        for d, style, name in designs:
            lam = np.asarray(hunting.speed_sweep_eigenvalues(model, _case_params(pr, d)[0], v))
            mag = np.abs(lam)
            zeta = np.where(lam.imag > STABLE_RTOL * mag.max(), -lam.real / np.where(mag > 0, mag, 1.0), np.inf)
            curves.append((name, style, zeta.min(axis=1)))
        return {"kind": "damping", "speeds_m_s": v, "curves": curves,
                "band_m_s": None if sc is None else (sc.speed_min_m_s, sc.speed_max_m_s)}

    @functools.cached_property
    def _trade_off_data(self) -> tuple[list[dict], list[str]]:
        return self._compute_trade_offs()

    @property
    def _trade_offs(self) -> list[dict]:
        return self._trade_off_data[0]

    @property
    def response_warnings(self) -> list[str]:
        """Warnings about the response at the nominal speed of the baseline and the optimum, per load case:
        an unstable operating point, undamped modes, resonances narrower than the grid
        (:func:`trackopt.response.response_notes`), e.g. ``"optimized [laden]: UNDAMPED mode(s) at ..."``."""
        return self._trade_off_data[1]

    def trade_offs(self) -> list[dict]:
        """See :meth:`_compute_trade_offs` (the rows; cached)."""
        return self._trade_offs

    def _compute_trade_offs(self) -> tuple[list[dict], list[str]]:
        """Every comfort and safety figure of the baseline and the optimum, per load case.

        Whatever the objective, so a reviewer sees what got worse: at the nominal speed on the analysis
        grid (:data:`trackopt.analysis.DEFAULT_F_HZ`, the numbers ``python -m trackopt.analyze`` prints),
        the reported body's peak transmissibility and its frequency, RMS acceleration, Wb (Wd lateral), Wf
        (vertical), Sperling Wz and RMS suspension travels (band rule); for vertical models the static
        deflection under gravity of the elements a ``static_deflection`` constraint limits (else of every
        element but the wheel–rail contacts ``contact_*``) and the settlement of the bodies it limits (a
        rail); with a modelled track (elements to the ground), σ_Q/Q₀ of each wheel, the RMS force into the
        ground and every body's modes in the analysis range; the damped frequency and damping ratio of
        the body's modes (:func:`~trackopt.design.constraints.mode_root`; "overdamped" where the mode no
        longer oscillates) and the least damping ratio of the oscillating modes below 20 Hz.

        Rows: ``{name, unit, better, baseline: {case: value}, optimized: {case: value}}``, ``better`` one of
        ``"lower"``, ``"higher"`` or ``None`` (no direction). NaN marks an overdamped mode (in a mode row) or
        an undefined response (an unstable operating point); inf an unbounded one (an undamped mode).
        Returned with the :attr:`response_warnings` lines.
        """
        prepared = self.prepared
        table = prepared.table if prepared is not None and prepared.table is not None else _TradeOffTable(self.problem)
        base = prepared.trade_offs if prepared is not None else None
        rows: dict[str, dict] = {}
        warnings, other = [], set()
        for entries, notes, labels in (base or table.entries("baseline", self.baseline),
                                       table.entries("optimized", self.optimized)):
            for name, unit, better, which, case, value in entries:
                row = rows.setdefault(name, {"name": name, "unit": unit, "better": better, "baseline": {},
                                             "optimized": {}})
                row[which][case] = float(value)
            warnings += notes
            other |= labels
        for label in other:  # other bodies' modes only where they matter: below 20 Hz (a track's: in the
            # analysis range) or overdamped
            f = [x for w in ("baseline", "optimized") for x in rows[f"{label} f_d"][w].values()]
            if all(math.isfinite(x) and x > table.other_below_hz for x in f):
                rows.pop(f"{label} f_d")
                rows.pop(f"{label} damping ratio")
        return list(rows.values()), warnings

    def bound_limited(self, rtol: float = 1e-3) -> dict[str, str]:
        """Variables of the optimum that end on a bound: ``{name: "lower" | "upper"}``.

        On a bound means within ``rtol`` of the bound's range (in log space for log-scaled variables):
        there the bound, not the physics, decides the design."""
        out = {}
        for v in self.problem.variables:
            x = self.optimized["params"][v.members[0]]
            t = (lambda y: math.log(y)) if v.log else (lambda y: y)
            span = t(v.hi) - t(v.lo)
            if abs(t(x) - t(v.lo)) <= rtol * span:
                out[v.name] = "lower"
            elif abs(t(v.hi) - t(x)) <= rtol * span:
                out[v.name] = "upper"
        return out

    def plot(self) -> dict:
        """The figures of the result: {file name: matplotlib figure}."""
        from .. import plots

        before_after = self.before_after()
        figures = {"transmissibility.png": plots.transmissibility_before_after(before_after, self.bands_hz()),
                   "frequencies.png": plots.frequencies_against_bands(self),
                   "convergence.png": plots.convergence(self)}
        if "track_curves" in before_after:
            figures["track_forces.png"] = plots.track_forces_before_after(before_after, self.bands_hz())
        return figures

    def to_json(self) -> dict:
        def design(d):
            return {
                "params": d["params"],
                "objective": d["objective"],
                "objective_terms": d["objective_terms"],
                "natural_frequencies_hz": d["natural_frequencies_hz"],
                "natural_frequencies_hz_by_case": d["natural_frequencies_hz_by_case"],
                "constraints": [{k: c[k] for k in ("name", "value", "limit", "satisfied", "unit", "g", "active")}
                                for c in d["constraints"]],
            }

        sc = self.problem.model.scenario
        model = self.problem.model
        return {
            "model": model.name,
            "config": model.source or None,
            "config_sha256": model.digest or None,
            "baseline": design(self.baseline),
            "optimized": design(self.optimized),
            "bands_hz": self.bands_hz(),
            "band_labels": [] if sc is None else [f"{b.excitation} k={b.harmonic}" for b in sc.bands()],
            "feasible": self.feasible,
            "converged": self.converged,
            "interrupted": self.result.interrupted,
            "iterations": self.result.iterations,
            "evaluations": self.result.evaluations,
            "program_calls": self.result.program_calls,
            "time_to_first_iteration_s": self.result.history[0]["elapsed_s"] if self.result.history else None,
            "seed": self.seed,
            "starts": self.starts,
            "best_start": self.result.best_start,
            "load_cases": list(self.problem.case_names),
            "bound_limited": self.bound_limited(),
            "baseline_outside_bounds": list(self.problem.baseline_outside),
            "trade_offs": self._trade_offs,
            "response_warnings": self.response_warnings,
            "wall_time_s": self.wall_time_s,
            "history": self.result.history,
        }

    # ----- text ----------------------------------------------------------------------------------------
    def table(self) -> str:
        pr = self.problem
        lines = [pr.model.name, ""]
        status = "feasible" if self.feasible else "INFEASIBLE: no start satisfied every constraint"
        lines.append(f"Result: {status}; {'converged' if self.converged else 'not converged'}"
                     f"{' (interrupted)' if self.result.interrupted else ''}; best of {self.starts} starts "
                     f"(#{self.result.best_start}), {self.result.iterations} iterations, "
                     f"{self.wall_time_s:.1f} s")
        lines.append("")
        lines.append(f"  {'parameter':<14} {'baseline':>14} {'optimized':>14} {'bounds':>28}")
        on_bound = self.bound_limited()
        for j, v in enumerate(pr.variables):
            b = self.baseline["params"][v.members[0]]
            o = self.optimized["params"][v.members[0]]
            bounds = f"[{format_quantity(v.lo, v.kind)}, {format_quantity(v.hi, v.kind)}]"
            flag = f"  bound-limited ({on_bound[v.name]})" if v.name in on_bound else ""
            if v.name in pr.baseline_outside:
                flag += "  baseline OUTSIDE the bounds"
            lines.append(f"  {v.name:<14} {format_quantity(b, v.kind):>14} {format_quantity(o, v.kind):>14} "
                         f"{bounds:>28}{flag}")
            for m in v.scaled:  # kept in proportion to the variable
                kind = next(sp.kind for name, sp in pr.model.specs.items() if m == name or m in sp.members)
                bs, os_ = self.baseline["params"][m], self.optimized["params"][m]
                lines.append(f"  {m:<14} {format_quantity(bs, kind):>14} {format_quantity(os_, kind):>14} "
                             f"{'(scales with ' + v.name + ')':>28}")
        lines.append("")
        lines.append(f"  {'objective (baseline = weights summed)':<48} {_shown(self.baseline['objective'], 12, '.5g')} "
                     f"{_shown(self.optimized['objective'], 12, '.5g')}")
        for tb, to in zip(self.baseline["objective_terms"], self.optimized["objective_terms"]):
            for case in tb["values"]:
                name = tb["name"] + ("" if len(tb["values"]) == 1 else f" [{case}]")
                lines.append(f"    {name:<46} {_shown(tb['values'][case], 12, '.5g')} "
                             f"{_shown(to['values'][case], 12, '.5g')} {tb['unit']}")
        unbounded = sorted({case for d in (self.baseline, self.optimized) for t in d["objective_terms"]
                            for case, x in t["values"].items() if math.isinf(x)})
        if unbounded:
            lines.append(f"  UNBOUNDED in {', '.join(unbounded)}: an undamped mode lies in the frequency grid, so the "
                         "response integrals are unbounded (the optimiser saw the grid's finite sums)")
        lines.append("")
        bands = self.bands_hz()
        sc = pr.model.scenario
        labels = [] if sc is None else [f"{b.excitation} k={b.harmonic}" for b in sc.bands()]
        if bands:
            lines.append("  excited bands [Hz]: " + ", ".join(f"{lab} {lo:.2f}–{hi:.2f}" for (lo, hi), lab in zip(bands, labels)))
        sc = pr.model.scenario
        if sc is not None and not pr.model.network.has_contacts:

            if sc.spectrum() is not None:
                lines.append("  " + band_note(pr.model, sc.speed_nominal_m_s, pr.f_hz))
            for d, name in ((self.baseline, "baseline"), (self.optimized, "optimised")):
                for case, freqs in d["natural_frequencies_hz_by_case"].items():
                    note = modes_below_band_note(pr.model, sc.speed_nominal_m_s, freqs)
                    if note:
                        lines.append(f"  {name}{'' if pr.n_cases == 1 else f' [{case}]'}: {note}")
        if pr.model.network.has_contacts:
            lines.append("  natural frequencies: not shown (the creep stiffness is not symmetric; see the "
                         "complex modes of `python -m trackopt.analyze`)")
        for case in ([] if pr.model.network.has_contacts else pr.case_names):
            fb = self.baseline["natural_frequencies_hz_by_case"][case]
            fo = self.optimized["natural_frequencies_hz_by_case"][case]
            lines.append(f"  natural frequencies [Hz] {'' if len(pr.case_names) == 1 else f'[{case}]'}")
            for i, (a, b) in enumerate(zip(fb, fo), 1):
                lines.append(f"    mode {i:>2}: {a:>9.3f} -> {b:>9.3f}   {_band_note(a, bands, labels)} -> "
                             f"{_band_note(b, bands, labels)}")
        lines.append("")
        lines.append(f"  {'constraint':<58} {'baseline':>11} {'optimized':>11} {'limit':>11}  status")
        for cb, co in zip(self.baseline["constraints"], self.optimized["constraints"]):
            status = "ok" if co["satisfied"] else "VIOLATED"
            if co["satisfied"] and co.get("active"):
                status = "ok (active)"
            lines.append(f"  {co['name'][:58]:<58} {_shown(cb['value'], 11, '.4g')} {_shown(co['value'], 11, '.4g')} "
                         f"{co['limit']:>11.4g}  {status}")
        lines.append("")
        lines.extend(self._trade_off_lines())
        return "\n".join(lines)

    def _trade_off_lines(self, worse: float = 1.05) -> list[str]:
        rows = self._trade_offs
        if not rows:
            return []
        sc = self.problem.model.scenario
        head = "Trade-offs (every comfort and safety figure"
        if sc is not None:
            head += f", {sc.speed_nominal_m_s * 3.6:.0f} km/h"
        lines = [head + f"; WORSE: more than {worse - 1:.0%} worse than the baseline)"]
        lines.append(f"  {'figure':<52} {'case':<8} {'baseline':>10} {'optimized':>10} {'ratio':>7}")
        n_worse = 0
        for r in rows:
            for case in r["baseline"]:
                b, o = r["baseline"][case], r["optimized"][case]
                ratio = o / b if b and math.isfinite(b) and math.isfinite(o) else math.nan
                flag = ""
                if r["better"] == "lower" and ratio > worse or r["better"] == "higher" and ratio < 1 / worse:
                    flag, n_worse = "  WORSE", n_worse + 1
                mode_row = r["name"].endswith((" f_d", " damping ratio"))
                fmt = lambda x: (f"{x:.4g}" if math.isfinite(x) else "overdamped" if mode_row  # noqa: E731
                                 else "unbounded" if math.isinf(x) else "undefined")
                lines.append(f"  {r['name'] + ' [' + r['unit'] + ']':<52} {case[:8]:<8} {fmt(b):>10} {fmt(o):>10} "
                             f"{ratio:>7.3f}{flag}")
        lines.append(f"  {n_worse} figure(s) worse than the baseline by more than {worse - 1:.0%}" if n_worse
                     else f"  no figure worse than the baseline by more than {worse - 1:.0%}")
        dead = sorted({r["name"][:-4] for r in rows if r["name"].endswith(" f_d")
                       and any(not math.isfinite(x) for x in r["optimized"].values())})
        if dead:
            lines.append("  OVERDAMPED in the optimum (no oscillation; band avoidance on their undamped frequency "
                         "says nothing): " + ", ".join(dead))
        lines.extend(f"  {w}" for w in self.response_warnings)
        return lines

    def markdown(self) -> str:
        j = self.to_json()
        out = [f"# Suspension optimisation: {j['model']}", ""]
        out.append(f"- result: {'feasible' if j['feasible'] else '**infeasible**'}, "
                   f"{'converged' if j['converged'] else 'not converged'}; seed {j['seed']}, {j['starts']} starts "
                   f"(best #{j['best_start']}), {j['iterations']} iterations, {j['evaluations']} evaluations "
                   f"({j['program_calls']} program runs), "
                   f"{j['wall_time_s']:.1f} s")
        out.append(f"- load cases: {', '.join(j['load_cases'])}")
        out.append("")
        out.append("```")
        out.append(self.table())
        out.append("```")
        out.append("")
        out.append("Figures: `transmissibility.png` (before/after, excited bands shaded), "
                   "`frequencies.png` (natural frequencies against the bands), `convergence.png`.")
        return "\n".join(out) + "\n"

    def save(self, out: str, progress: Callable[[str], None] | None = None) -> list[str]:
        """Write ``report.md``, the figures and ``result.json`` into ``out`` (each atomically).

        ``result.json`` is the commit mark of the set (:func:`trackopt.io.write_set`): written last, listing
        the set's files, so a run killed while saving never leaves a ``result.json`` beside older figures.
        """
        from .. import plots

        say = progress or (lambda msg: None)
        files = {"report.md": lambda path: write_text(path, self.markdown())}
        # the result's figures are laid out by tight_layout, everything inside their frames: not cropped,
        # they are drawn once rather than twice (~0.8 s of the ICE run's three)
        for name, fig in self.plot().items():
            files[name] = lambda path, fig=fig: plots.save(fig, path, crop=False)
        written = write_set(out, files, "result.json", self.to_json(), "optimize run")
        for p in written:
            say(f"wrote {p}")
        return written


class _Prepared:
    """The baseline's half of a result's report, computed in a background thread while the optimiser runs.

    Much of the optimiser's first outer iteration holds one core (tracing and lowering its program, then
    running it; only XLA's compilation of it uses both), so :func:`optimize` starts this beside it: the
    baseline's report (:meth:`Problem.report`), its trade-off rows and before/after curves, which compiles
    the report's programs, and most of matplotlib's import (choosing no backend). The optimum's half runs programs
    that are already compiled (a :class:`_TradeOffTable` shared with the result). The values are those
    computed in turn: the same programs on the same inputs. A step that fails leaves its value None, and
    the result computes it again (where the error shows as it would have). The ICE main job, against the
    tree before (``benchmarks/bench_main_job.py --ref cad2b24``, interleaved): cold 71.3 → 67.2 s, warm
    29.0 → 26.3 s; the optimiser itself runs 3–7 s slower beside it (the thread's tracing holds the GIL,
    its compilation shares the cores)."""

    def __init__(self, pr: Problem, tol: float):
        self._pr, self._tol = pr, tol
        self._thread = None
        self._cancelled = False
        self.report = self.trade_offs = self.curves = None
        self.table = None

    def start(self) -> None:
        import threading

        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="trackopt-report", daemon=True)
            self._thread.start()

    def cancel(self) -> None:
        """Stop after the step in progress (the caller is leaving: an interrupt or an error)."""
        self._cancelled = True

    def _run(self) -> None:
        pr = self._pr
        steps = (("table", lambda: _TradeOffTable(pr)),
                 ("report", lambda: pr.report(pr.baseline_theta, self._tol)),
                 ("trade_offs", lambda: self.table.entries("baseline", self.report)),
                 ("curves", lambda: (_frf_curves(pr, self.report, "--", "baseline") if pr.model.network.inputs
                                     else None)))
        try:
            for name, compute in steps:
                if self._cancelled:
                    return
                setattr(self, name, compute())
            if not self._cancelled:  # most of matplotlib's import (~1 s), choosing no backend: pyplot's is the
                # caller's (plots.pyplot(), when the figures are drawn)
                import matplotlib.backends.backend_agg  # noqa: F401
                import matplotlib.figure  # noqa: F401
        except Exception:  # computed again, in turn, by the result
            pass

    def join(self) -> _Prepared:
        """Wait for the thread (if started); returns self."""
        if self._thread is not None:
            self._thread.join()
        return self


class _TradeOffTable:
    """What :meth:`OptimizationResult.trade_offs` computes for one problem: the outputs, grids and compiled
    programs, built once and shared by both designs (and by a :class:`_Prepared` thread and the result it
    hands them to, so that the second design's programs are cache hits)."""

    def __init__(self, pr: Problem):
        from ..analysis import DEFAULT_F_HZ
        from .constraints import mode_root

        self.pr = pr
        model = pr.model
        net = model.network
        sc = model.scenario
        self.rep = rep = reported_response(model)
        self.outs = outs = response_outputs(model, rep)
        self.f = f = np.geomspace(*DEFAULT_F_HZ)
        self.n_massive = n_massive = model.n_dof - model.n_massless
        # the reported body's modes, and every other body's below 20 Hz or overdamped (a bogie mode that no
        # longer oscillates must show: band avoidance on its undamped frequency would say nothing)
        self.body_dofs = body_dofs = list(range(n_massive))
        # static deflections: of the elements the design limits (static_deflection), else of every element
        # but the wheel–rail contacts (an air spring's m·g/k is no deflection: its pressure carries the load)
        limited = [e for c in pr.constraint_specs if c.type == "static_deflection" for e in c.elements]
        self.suspension = suspension = (list(dict.fromkeys(limited))
                                        or [e.name for e in net.elements if not e.name.startswith("contact")])
        self.vertical = rep.direction == "z"
        self.travels = make_outputs(model, [Output("travel", e) for e in suspension])  # built once
        # a modelled track: the rails' settlements a static_deflection constraint limits, and every mode in
        # the analysis range (the P2 and track resonances), not only those below 20 Hz
        self.settled = settled = list(dict.fromkeys(b for c in pr.constraint_specs if c.type == "static_deflection"
                                                    for b in getattr(c, "bodies", ())))
        self.settlements = make_outputs(model, [Output("displacement", b) for b in settled]) if settled else None
        self.other_below_hz = DEFAULT_F_HZ[1] if rep.ground else 20.0
        self.v = v = sc.speed_nominal_m_s if sc is not None else None
        # Each per-case computation as one compiled program, reused for every case and both designs (run op
        # by op, the modes and response summaries of two designs × two load cases took ~30 s of the ICE run),
        # compiled to run a few times (once_program_options: the ICE's three in ~7 s rather than ~13 s)
        # Where the problem has an identity, each program is traced once per machine (identified_program):
        # the thread's tracing and lowering (~1 s for the ICE) held the GIL beside the optimiser.
        once = once_program_options()
        ident = pr.identity  # what the programs close over (rep, outs, f, v) is derived from the problem
        self.modes_of = identified_program(lambda p: modal.complex_modes(*pr.case_matrices(p)[:3], model.n_massless),
                                           program_identity(ident, "modes_of"), compiler_options=once)
        self.roots_of = identified_program(lambda cm, M: [mode_root(cm, M, i, n_massive) for i in body_dofs],
                                           program_identity(ident, "roots_of"), compiler_options=once)
        self.statics_of = identified_program(self._statics, program_identity(ident, "statics_of"),
                                             compiler_options=once)
        self.summary_of = identified_program(lambda p: response_summary(model, p, v, f, rep=rep, outs=outs),
                                             program_identity(ident, "summary_of"), compiler_options=once)

    def _statics(self, p):
        """What the static deflections need besides K: the gravity load and the output rows of the travels,
        the settlements and the reported outputs (one program rather than each operation on its own)."""
        net = self.pr.model.network
        return (gravity_load(net, p, GRAVITY), self.travels.matrices(p).Cq,
                None if self.settlements is None else self.settlements.matrices(p).Cq, self.outs.matrices(p).Cq)

    def entries(self, which: str, d: dict) -> tuple[list[tuple], list[str], set]:
        """The rows' values of design ``d`` (``which``: "baseline" or "optimized"), per load case:
        ``(entries, warnings, labels)``, entries ``(name, unit, better, which, case, value)`` in the order
        the table lists them, ``labels`` the other bodies' modes that appeared."""
        from .constraints import rigid_roots

        pr, rep, outs, f, v = self.pr, self.rep, self.outs, self.f, self.v
        model = pr.model
        net = model.network
        entries, warnings, other = [], [], set()

        def put(name, unit, better, which, case, value):
            entries.append((name, unit, better, which, case, value))

        for case, p in zip(pr.case_names, _case_params(pr, d)):
            mats = pr.case_matrices(p)
            cm = self.modes_of(p)
            lam = np.asarray(cm.eigenvalues)
            roots = [] if net.has_contacts else self.roots_of(cm, mats.M)
            for i, root in zip(self.body_dofs, roots):
                k, osc = (np.asarray(x) for x in root)
                name = model.dof_names[i]
                f_d = lam[k].imag / (2 * np.pi) if osc else np.nan
                if name.split(".")[0] != rep.body:
                    other.add(net.dof_label(name))
                label = net.dof_label(name)
                put(f"{label} f_d", "Hz", None, which, case, f_d)
                put(f"{label} damping ratio", "-", None, which, case, -lam[k].real / abs(lam[k]) if osc else np.nan)
            keep = (lam.imag > 0) & ~np.asarray(rigid_roots(jnp.asarray(lam))) & (np.abs(lam) <= 2 * np.pi * 20.0)
            if keep.any():
                put("least damping ratio below 20 Hz", "-", "higher", which, case,
                    np.min(-lam.real[keep] / np.abs(lam[keep])))
            if self.vertical and not net.has_contacts:
                load, c_travel, c_settle, c_out = self.statics_of(p)
                q = np.linalg.solve(np.asarray(mats.K), np.asarray(load))
                delta = np.abs(np.asarray(c_travel) @ q)
                for e, x in zip(self.suspension, delta):
                    put(f"static deflection {e}", "mm", None, which, case, 1e3 * x)
                if self.settlements is not None:
                    for b, x in zip(self.settled, np.abs(np.asarray(c_settle) @ q)):
                        put(f"static settlement {b}", "mm", None, which, case, 1e3 * x)
                n_w = len(rep.wheels)
                if n_w:  # the static wheel loads Q0 (the wheel-force rows of the reported outputs)
                    first = 2 + len(rep.travel)
                    q0 = np.abs(np.asarray(c_out)[first:first + n_w] @ q)
            if not net.inputs or v is None:
                continue
            s = self.summary_of(p)
            warnings += [f"{which} [{case}]: {note}" for note in response_notes(s, f)]
            put(f"peak transmissibility {rep.body} {rep.motion}", "-", "lower", which, case, s.peak_transmissibility)
            put("peak transmissibility frequency", "Hz", None, which, case, s.peak_frequency_hz)
            if s.rms is None:
                continue
            rms = np.asarray(s.rms)
            put(f"RMS {rep.body} acceleration", "m/s^2", "lower", which, case, rms[1])
            put(f"{rep.weighting}-weighted RMS {rep.body}", "m/s^2", "lower", which, case, s.comfort_rms)
            if s.wf_rms is not None:
                put(f"Wf-weighted RMS {rep.body} (kinetosis, in band)", "m/s^2", "lower", which, case, s.wf_rms)
            put(f"Sperling Wz {rep.body}", "-", "lower", which, case, s.sperling)
            for j, e in enumerate(rep.travel):
                put(f"RMS travel {e}", "mm", "lower", which, case, 1e3 * rms[2 + j])
            if rep.ground:  # a modelled track: the dynamic wheel loads and the forces into the subgrade
                first = 2 + len(rep.travel)
                for j, i in enumerate(rep.wheels):
                    put(f"RMS dynamic wheel load {i} / static (sigma_Q/Q0)", "-", "lower", which, case,
                        rms[first + j] / q0[j] if self.vertical and not net.has_contacts and q0[j] > 0 else np.nan)
                for j, e in enumerate(rep.ground):
                    put(f"RMS force into the ground {e}", "kN", "lower", which, case,
                        1e-3 * rms[first + len(rep.wheels) + j])
        return entries, warnings, other


def _case_params(pr: Problem, d: dict) -> list[dict]:
    """The parameters of every load case of the design ``d`` (a report's dict: its ``params``)."""
    theta = jnp.asarray([d["params"][var.members[0]] for var in pr.variables])
    p_all = pr.params(theta)
    return [{k: val[c] for k, val in p_all.items()} for c in range(pr.n_cases)]


def _frf_grid(pr: Problem) -> tuple[np.ndarray, float]:
    """The before/after figure's frequency grid (Hz, 800 log-spaced points over the problem's band) and
    speed (m/s: the nominal one, else 30)."""
    model = pr.model
    v = model.scenario.speed_nominal_m_s if model.scenario is not None else 30.0
    return np.geomspace(max(pr.f_hz[0], 0.05), pr.f_hz[-1], 800), v


def _frf_curves(pr: Problem, d: dict, style: str, name: str) -> tuple[list, list]:
    """The before/after figure's curves of one design, per load case (:meth:`OptimizationResult.before_after`):
    |H| of the reported body's displacement, and with a modelled track of the leading wheel's load and its
    force into the ground (else an empty list)."""

    model = pr.model
    rep = reported_response(model)
    outs = outputs(model, [("displacement", rep.body, 0.0, 0.0, 0.0, rep.direction)])
    f, v = _frf_grid(pr)
    w = 2 * np.pi * jnp.asarray(f)
    forces = (outputs(model, [("wheel_force", rep.wheels[0]), ("force", rep.ground[0])])
              if rep.ground and rep.wheels else None)
    curves, track_curves = [], []
    for case, p in zip(pr.case_names, _case_params(pr, d)):
        label = name + ("" if pr.n_cases == 1 else f" [{case}]")
        curves.append((label, style, np.abs(np.asarray(frequency.track_frf(model, outs, p, v, w)[:, 0]))))
        if forces is not None:
            track_curves.append((label, style, np.abs(np.asarray(frequency.track_frf(model, forces, p, v, w)))))
    return curves, track_curves


def _shown(x: float, width: int, fmt: str) -> str:
    """A value for the report's columns: ``unbounded`` for inf (an undamped mode), ``undefined`` for NaN."""
    text = f"{x:{fmt}}" if math.isfinite(x) else "unbounded" if math.isinf(x) else "undefined"
    return f"{text:>{width}}"


def _band_note(f_hz, bands, labels=None) -> str:
    labels = labels or [f"band {i + 1}" for i in range(len(bands))]
    inside = [lab for (lo, hi), lab in zip(bands, labels) if lo <= f_hz <= hi]
    return ("in " + ", ".join(inside)) if inside else "out of all bands"


def settings_of(driver) -> Settings:
    """The optimiser :class:`~trackopt.design.optimizer.Settings` of a ``design.optimizer`` DriverSpec."""
    return Settings(method=driver.method, outer_iterations=driver.outer_iterations,
                    inner_iterations=driver.inner_iterations, learning_rate=driver.learning_rate)


def optimize(model: Model, *, seed: int | None = None, starts: int | None = None,
             progress: Callable[[dict], None] | None = None, problem: Problem | None = None,
             settings: Settings | None = None) -> OptimizationResult:
    """Run the design problem of ``model`` (its ``design:`` section) from many starts at once.

    Parameters
    ----------
    model : Model
    seed, starts : int, optional
        Override the config's ``design.optimizer`` seed and number of starts.
    progress : callable, optional
        Receives a dict after each outer (augmented-Lagrangian) iteration.
    problem : Problem, optional
        An already built problem of ``model`` (default: built from its ``design:`` section).
    settings : Settings, optional
        Optimiser settings replacing those of the config's ``design.optimizer`` (the driver spec).

    While the optimiser runs, a background thread computes the baseline's half of the report (its
    report, trade-off rows and figure curves; :class:`_Prepared`), joined before this returns.
    """
    t0 = time.perf_counter()
    pr = build_problem(model) if problem is None else problem
    seed = pr.seed if seed is None else int(seed)
    n_starts = pr.starts if starts is None else int(starts)
    settings = settings_of(pr.driver) if settings is None else settings
    box = Box(*pr.bounds)
    x0 = sample_starts(box, n_starts, seed, first=pr.start_theta)
    prepared = _Prepared(pr, settings.feasibility_tol)
    pr.baseline_terms  # noqa: B018  (the objective's normalisation: computed here, before the thread reads pr)
    pr.check_baseline()
    prepared.start()
    try:
        res = minimize(pr.objective_and_constraints, box, x0, settings, progress=progress, program_cache=True,
                       identity=pr.program_identity)
    except BaseException:
        prepared.cancel()
        with interrupts.deferred(raise_pending=False):
            prepared.join()  # also on an interrupt or an error: no thread outlives the call
        raise
    # The optimum exists: what follows (the report thread, the reports) is not interrupted; an interrupt
    # now marks the result interrupted, and the caller saves it.
    with interrupts.deferred(raise_pending=False):
        prepared.join()
        baseline = prepared.report or pr.report(pr.baseline_theta, settings.feasibility_tol)
        optimized = pr.report(res.theta, settings.feasibility_tol)
    if interrupts.requested() and not res.interrupted:
        res = dataclasses.replace(res, interrupted=True, converged=False)
    # Active: the augmented-Lagrangian multiplier of the entry is positive (the constraint pushes back).
    multipliers = np.asarray(res.multipliers).ravel()
    for row in optimized["constraints"]:
        lam = multipliers[row["index"]]
        row["multiplier"] = float(lam)
        row["active"] = bool(row["satisfied"] and (lam > 1e-8 or row["g"] > -1e-3))
    for row in baseline["constraints"]:
        row["active"] = False
    return OptimizationResult(pr, baseline, optimized, res, seed, n_starts, time.perf_counter() - t0, prepared)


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
        ev = pr.evaluate(t)
        terms = (ev["terms"] * jnp.asarray(weights / scale)).ravel()
        return jnp.concatenate([terms, ev["g"].ravel()])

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
