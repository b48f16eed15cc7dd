"""``python -m trackopt.simulate CONFIG [--input SPEC] [--speed V] [--duration T] [--out DIR]``.

Time histories of a vehicle running over a track input at constant speed, each wheel delayed by its
position. A thin shell over :func:`trackopt.simulation.simulate` (importable from here too). Input specs
(units optional, SI when omitted):

    dips                                      dipped rail joints (default: 20 m rails, 5 mm over 1 m)
    dips:wavelength=20 m,depth=5 mm,length=1 m,shape=angular,first=5 m
    step:height=10 mm,at=10 m                 a step in rail level at track position 'at'
    ramp:height=10 mm,length=5 m,at=10 m      a ramp
    harmonic:amplitude=5 mm,omega=1.6 rad/s   (or wavelength=20 m, or frequency=1 Hz)
    random:spectrum=german_low,seed=0,length=2 km,dx=0.2 m
                                              (the config's wavelength range unless
                                              wavelength_min= / wavelength_max= are given)
    profile.csv                               measured profile: columns position (m), height (m)
    csv:path=profile.csv,scale=0.001          heights in mm, scaled to m
    free:car.z=10 mm,bogie.z=0 m              free vibration from initial displacements

Limits: a run whose estimated memory (output times x columns, profile points, solver state) exceeds half
the physical memory is refused before anything is allocated (raise --dt, shorten --duration, or use a
shorter length= / larger dx= for a random profile); non-finite profile heights and non-finite results are
refused, nothing is written.
"""

from __future__ import annotations

import argparse
from array import array
import dataclasses
import math
import os
import stat
import sys

import numpy as np

from . import profiles
from .cli import enable_compilation_cache, run, say
from .config import load
from .errors import ConfigError, suggest
from . import interrupts
from .io import check_out_dir, locked
from .limits import MEMORY_FRACTION, memory_limit
from .network import with_speed
from .outputs import outputs as _outs
from .profiles import Flat, Sampled
from .simulation import (  # noqa: F401  (trackopt.simulate.simulate)
    Simulation, default_outputs, simulate, solver_named, wheel_unloading
)
from .state_space import state_space_input
from .track import track_spectrum
from .units import parse_quantity

__all__ = ["simulate", "build_parser", "parse_input", "read_profile_csv", "main", "MemoryBudget", "memory_limit",
           "output_bytes", "PROFILE_POINT_BYTES", "MEMORY_FRACTION"]

# ----- resource guard ------------------------------------------------------------------------------------
#: Bytes per point of a sampled profile (random or CSV): the samples, the synthesis (FFT, phases,
#: amplitudes) and the spline's slopes and intervals evaluated at each solver stage (measured: about
#: 175-300 B/point on the 2-DOF wagon).
PROFILE_POINT_BYTES = 320.0
#: Bytes per stored value of the output arrays, with the temporaries of their evaluation (x2).
_ARRAY_VALUE_BYTES = 16.0
#: Bytes per written value: its CSV text, the row strings, the figure's copy (measured with the arrays:
#: 500-900 B per output time on the 2-DOF wagon).
_WRITTEN_VALUE_BYTES = 80.0


def _gb(nbytes: float) -> str:
    return f"{nbytes / 1e9:.3g} GB"


def output_bytes(n_times: float, n_dof: int, n_state: int, n_inputs: int, n_outputs: int) -> float:
    """Estimated memory of the output side of a run, bytes: per output time the trajectory (t, q, v, a,
    u, u', y and the solver's saved states x, x', z) and the written rows (CSV text, figure), plus the
    solver's own state (stages, an implicit solver's Jacobian)."""
    values = 1 + 3 * n_dof + 2 * n_inputs + n_outputs + 3 * n_state
    written = 1 + n_outputs + n_inputs
    per_time = _ARRAY_VALUE_BYTES * values + _WRITTEN_VALUE_BYTES * written
    solver_state = 8.0 * (16 * n_state + 4 * n_state * n_state)
    return float(n_times) * per_time + solver_state


@dataclasses.dataclass
class MemoryBudget:
    """Memory committed so far against the limit; :meth:`take` refuses what would exceed it."""

    limit: float
    source: str
    used: float = 0.0

    def take(self, nbytes: float, path: str, what: str, fix: str) -> None:
        """Commit ``nbytes`` for ``what`` or raise a one-line ConfigError at ``path`` naming the estimate,
        the limit and ``fix`` (the option that lowers it)."""
        total = self.used + float(nbytes)
        if not total <= self.limit:
            raise ConfigError(path, f"{what} needs about {_gb(total)} of memory, over the limit of "
                                    f"{_gb(self.limit)} ({self.source}); {fix}")
        self.used = total

    def points_left(self) -> int:
        """How many sampled-profile points still fit."""
        return max(0, int((self.limit - self.used) // PROFILE_POINT_BYTES))

_INPUT_TYPES = ("dips", "step", "ramp", "harmonic", "random", "csv", "free")
_FIELDS = {
    "dips": {"wavelength": "length", "depth": "length", "length": "length", "first": "length", "shape": None},
    "step": {"height": "length", "at": "length"},
    "ramp": {"height": "length", "length": "length", "at": "length"},
    "harmonic": {"amplitude": "length", "omega": "angular_frequency", "frequency": "frequency",
                 "wavelength": "length", "phase": "dimensionless"},
    "random": {"spectrum": None, "seed": None, "length": "length", "dx": "length", "wavelength_min": "length",
               "wavelength_max": "length"},
    "csv": {"path": None, "scale": "dimensionless"},
}


def read_profile_csv(path: str, scale: float = 1.0, where: str = "--input", memory: MemoryBudget | None = None):
    """A measured profile from a CSV file of ``position, height`` rows (m; a header line is allowed).

    Returns a :class:`~trackopt.profiles.Sampled` profile with heights multiplied by ``scale``. Errors are
    one-line :class:`ConfigError` naming the file and line: text, NaN or infinite numbers, positions
    that do not increase, and (with a ``memory`` budget) a file with more rows than the memory allows
    (the file is read row by row, so such a file is refused before it is held in memory).
    """

    name = os.path.basename(path)
    max_rows = memory.points_left() if memory is not None else None
    s_m, z_m = array("d"), array("d")
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):  # a FIFO would block open(), a device never end
            raise ConfigError(where, f"{name}: not a regular file")
        with open(path, encoding="utf-8") as fh:
            for i, line in enumerate(fh, 1):
                text = line.strip()
                if not text or text.startswith("#"):
                    continue
                parts = [p.strip() for p in text.replace(";", ",").split(",")]
                try:
                    s, z = float(parts[0]), float(parts[1])
                except (ValueError, IndexError):
                    if not s_m:  # a header (text before the first row of numbers)
                        continue
                    raise ConfigError(where, f"{name} line {i}: expected 'position, height' numbers, "
                                             f"got {text!r}") from None
                if not (math.isfinite(s) and math.isfinite(z)):
                    which = "position" if not math.isfinite(s) else "height"
                    raise ConfigError(where, f"{name} line {i}: the {which} is not a finite number, got {text!r}")
                s_m.append(s)
                z_m.append(z)
                if max_rows is not None and len(s_m) > max_rows:
                    memory.take(len(s_m) * PROFILE_POINT_BYTES, where,
                                f"{name}: a profile of more than {max_rows} rows with the output",
                                "resample the profile more coarsely or trim it")
    except OSError as exc:
        raise ConfigError(where, f"cannot read profile '{path}': {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(where, f"{name}: not a UTF-8 text file") from None
    if len(s_m) < 3:
        raise ConfigError(where, f"{name}: expected at least 3 rows of 'position, height'")
    x = np.frombuffer(s_m, dtype=float).copy()
    with np.errstate(over="ignore"):  # an overflow is refused below
        z = np.frombuffer(z_m, dtype=float) * float(scale)
    if np.any(np.diff(x) <= 0):
        k = int(np.argmax(np.diff(x) <= 0)) + 2
        raise ConfigError(where, f"{name}: positions must increase (row {k})")
    if not np.all(np.isfinite(z)):
        raise ConfigError(where, f"{name}: heights times scale {scale:g} overflow (largest |height| "
                                 f"{np.max(np.abs(np.frombuffer(z_m, dtype=float))):g})")
    if memory is not None:
        memory.take(len(x) * PROFILE_POINT_BYTES, where, f"{name}: a profile of {len(x)} rows with the output",
                    "resample the profile more coarsely or trim it")
    return Sampled(x, z, 0.0)


def _fields(spec: str, kind: str, where: str) -> dict:
    body = spec.partition(":")[2]
    out = {}
    if not body.strip():
        return out
    for item in body.split(","):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise ConfigError(where, f"expected key=value in '{item.strip()}'")
        if key in out:
            raise ConfigError(f"{where} {kind}.{key}", f"given twice ('{out[key]}' and '{value.strip()}'); "
                                                       "give it once")
        out[key] = value.strip()
    allowed = _FIELDS.get(kind)
    if allowed is not None:
        for key in out:
            if key not in allowed:
                raise ConfigError(f"{where} {kind}.{key}",
                                  f"unknown field; expected one of {', '.join(allowed)}")
    return out


def _q(fields, key, kind, where, default=None):
    if key not in fields:
        return default
    return parse_quantity(fields[key], _FIELDS[kind][key], f"{where} {kind}.{key}")


def parse_input(spec: str, model, speed_m_s: float, where: str = "--input", memory: MemoryBudget | None = None,
                notes: list | None = None):
    """Turn an input spec (see the module docstring) into ``(profile, x0)``; ``x0`` is None or (q0, v0).

    With ``memory`` a sampled profile (random, CSV) is refused before it is built when its points would
    not fit in what is left of the budget. A random profile keeps the config's band rule (the wavelength
    range of ``scenario.track_spectrum``) also for a spectrum named in the spec, unless the spec gives
    ``wavelength_min`` / ``wavelength_max``; ``notes`` (a list) gets a line saying which range was used."""

    spec = spec.strip()
    kind = spec.partition(":")[0].strip().lower()
    if kind not in _INPUT_TYPES:
        if spec.lower().endswith(".csv") or os.path.exists(spec):
            return read_profile_csv(spec, 1.0, where, memory), None
        raise ConfigError(where, f"unknown input '{kind}': expected one of {', '.join(_INPUT_TYPES)} "
                                 "or a CSV file")
    f = _fields(spec, kind, where)
    if kind == "dips":
        shape = f.get("shape", "cosine")
        if shape not in ("cosine", "angular"):
            raise ConfigError(f"{where} dips.shape", f"expected cosine or angular, got '{shape}'")
        L = _q(f, "wavelength", kind, where, 20.0)
        depth = _q(f, "depth", kind, where, 0.005)
        ell = _q(f, "length", kind, where, 1.0)
        if not L > 0:
            raise ConfigError(f"{where} dips.wavelength", f"expected a positive joint spacing, got {L:g} m")
        if not 0 < ell < L:
            raise ConfigError(f"{where} dips.length", f"expected 0 < length < wavelength ({L:g} m), got {ell:g} m")
        return profiles.JointDips(L, depth, ell, _q(f, "first", kind, where, 5.0),
                                  1.0 if shape == "angular" else 0.0), None
    if kind in ("step", "ramp"):
        ell = 0.0 if kind == "step" else _q(f, "length", kind, where, 5.0)
        if ell < 0:
            raise ConfigError(f"{where} ramp.length", f"expected a non-negative length, got {ell:g} m")
        return profiles.Ramp(_q(f, "height", kind, where, 0.01), _q(f, "at", kind, where, 10.0), ell), None
    if kind == "harmonic":
        amp = _q(f, "amplitude", kind, where, 0.005)
        phase = _q(f, "phase", kind, where, 0.0)
        given = [k for k in ("omega", "frequency", "wavelength") if k in f]
        if len(given) > 1:
            raise ConfigError(f"{where} harmonic", "give one of omega, frequency, wavelength")
        if "wavelength" in f:
            L = _q(f, "wavelength", kind, where)
            if not L > 0:
                raise ConfigError(f"{where} harmonic.wavelength", f"expected a positive length, got {L:g} m")
            return profiles.Harmonic(amp, L, phase), None
        if speed_m_s <= 0:
            raise ConfigError("--speed", "a harmonic input given by its frequency needs a positive speed")
        omega = _q(f, "omega", kind, where) if "omega" in f else 2 * math.pi * _q(f, "frequency", kind, where, 1.0)
        if not omega > 0:
            raise ConfigError(f"{where} harmonic", f"expected a positive frequency, got {omega:g} rad/s")
        return profiles.Harmonic.at_frequency(amp, omega, speed_m_s, phase), None
    if kind == "random":

        sc = model.scenario
        scenario_spec = sc.spectrum() if sc is not None else None
        try:
            spec_obj = (track_spectrum(f["spectrum"]) if f.get("spectrum")
                        else scenario_spec or track_spectrum("german_low"))
        except (KeyError, ValueError) as exc:
            raise ConfigError(f"{where} random.spectrum", str(exc).strip("'\"")) from None
        # the band rule: the config's wavelength range (scenario.track_spectrum's wavelength_min/max) holds
        # for a spectrum named here too, as in the frequency domain, unless this input gives its own
        rule = "the spectrum's stated range"
        if sc is not None and sc.track_wavelengths_m is not None:
            # the config's own choice: where it moved an end of its spectrum's stated range, that end moves
            lo, hi = sc.track_wavelengths_m
            stated = track_spectrum(sc.track_spectrum)
            lo = lo if lo != stated.wavelength_min_m else spec_obj.wavelength_min_m
            hi = hi if hi != stated.wavelength_max_m else spec_obj.wavelength_max_m
            spec_obj = dataclasses.replace(spec_obj, wavelength_min_m=float(lo), wavelength_max_m=float(hi))
            rule = "the config's range"
        given = {k: _q(f, k, kind, where) for k in ("wavelength_min", "wavelength_max") if k in f}
        if given:
            lo = given.get("wavelength_min", spec_obj.wavelength_min_m)
            hi = given.get("wavelength_max", spec_obj.wavelength_max_m)
            if not 0 < lo < hi:
                raise ConfigError(f"{where} random.wavelength_min", f"expected 0 < wavelength_min < wavelength_max, "
                                                                    f"got {lo:g} m and {hi:g} m")
            spec_obj = dataclasses.replace(spec_obj, wavelength_min_m=float(lo), wavelength_max_m=float(hi))
            rule = "this input's range"
        if notes is not None:
            notes.append(f"random profile: {spec_obj.name}, wavelengths {spec_obj.wavelength_min_m:g}–"
                         f"{spec_obj.wavelength_max_m:g} m ({rule})")
        try:
            seed = int(f.get("seed", "0"))
        except ValueError:
            raise ConfigError(f"{where} random.seed", f"expected an integer, got '{f['seed']}'") from None
        length = _q(f, "length", kind, where, 2000.0)
        dx = _q(f, "dx", kind, where, 0.2)
        for key, value in (("length", length), ("dx", dx)):
            if not value > 0:
                raise ConfigError(f"{where} random.{key}", f"expected a positive length, got {value:g} m")
        n_points = length / dx
        if memory is not None:
            memory.take(n_points * PROFILE_POINT_BYTES, f"{where} random",
                        f"a profile of {n_points:.3g} points (length {length:g} m / dx {dx:g} m) with the output",
                        "use a shorter length= or a larger dx=")
        try:
            prof = profiles.random_profile(spec_obj, seed, length, dx)
        except ValueError as exc:  # named by the spec's own fields (length=, dx=), not the function's
            text = (str(exc).replace("use length_m >= ", "use length=").replace("use dx_m <= ", "use dx=")
                    .replace("dx_m too coarse", "dx too coarse"))
            raise ConfigError(f"{where} random", text) from None
        return prof, None
    if kind == "csv":
        if "path" not in f:
            raise ConfigError(f"{where} csv.path", "missing required field")
        return read_profile_csv(f["path"], _q(f, "scale", kind, where, 1.0), where, memory), None
    # free vibration
    n = model.n_dof
    n_massive = n - model.n_massless
    q0 = np.zeros(n)
    for key, value in f.items():
        if key not in model.dof_names:

            raise ConfigError(f"{where} free.{key}", f"unknown DOF{suggest(key, model.dof_names)}")
        dof = key.rpartition(".")[2]
        q0[model.dof_names.index(key)] = parse_quantity(
            value, "length" if dof in ("x", "y", "z") else "dimensionless", f"{where} free.{key}")
    if not q0.any():
        raise ConfigError(f"{where} free", "give at least one initial displacement, e.g. free:car.z=10 mm")
    return profiles.Flat(), (q0, np.zeros(n_massive))


def _output_spec(text: str, where: str):
    quantity, _, target = text.partition(":")
    target, _, direction = target.partition(".")
    if not target:
        raise ConfigError(where, f"expected quantity:target such as acceleration:car, got '{text}'")
    if quantity in ("displacement", "velocity", "acceleration"):
        return (quantity, target, 0.0, 0.0, 0.0, direction or "z")
    return (quantity, target)


def build_parser() -> argparse.ArgumentParser:
    doc = __doc__.split("\n\n", 1)[1]
    p = argparse.ArgumentParser(prog="python -m trackopt.simulate", description=doc.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="input specs:\n\n" + doc.split("\n\n", 1)[1])
    p.add_argument("config", help="YAML config (vehicle, parameters, scenario)")
    p.add_argument("--input", default="dips", metavar="SPEC", help="track input (default: dips)")
    p.add_argument("--speed", help="speed, e.g. '120 km/h' (default: the scenario's nominal speed)")
    p.add_argument("--duration", default="10 s", help="simulated time (default 10 s)")
    p.add_argument("--dt", default="5 ms", help="output interval (default 5 ms)")
    p.add_argument("--output", action="append", metavar="QUANTITY:TARGET",
                   help="output to record, e.g. acceleration:car, acceleration:car.pitch, travel:primary, "
                        "force:secondary, wheel_force:track (repeatable; default: every body and element)")
    p.add_argument("--solver", default="tsit5", help="tsit5 (default), dopri8, kvaerno5 (stiff models)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/<config name>-simulate)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    enable_compilation_cache()  # before the config: loading it compiles the model's matrices
    model = load(args.config)
    if args.speed is not None:
        speed = parse_quantity(args.speed, "speed", "--speed")
    else:
        speed = model.scenario.speed_nominal_m_s if model.scenario is not None else 0.0
    if speed < 0:
        raise ConfigError("--speed", f"expected a non-negative speed, got {speed:g} m/s")
    if model.network.has_contacts and not speed > 0:
        raise ConfigError("--speed", "a model with wheel-rail creep needs a positive speed (creep damping ∝ 1/V)")
    duration = parse_quantity(args.duration, "time", "--duration")
    dt = parse_quantity(args.dt, "time", "--dt")
    if not duration > 0:
        raise ConfigError("--duration", f"expected a positive time, got {duration:g} s")
    if not 0 < dt <= duration:
        raise ConfigError("--dt", f"expected a time in (0, duration], got {dt:g} s")
    specs = None
    if args.output:
        specs = [_output_spec(o, "--output") for o in args.output]

    try:
        n_outputs = len(_outs(model, specs if specs is not None else default_outputs(model)))
    except ValueError as exc:
        raise ConfigError("--output", str(exc)) from None
    try:

        solver_named(args.solver)
    except ValueError as exc:
        raise ConfigError("--solver", str(exc)) from None
    # the resource guard, before anything big is allocated: the output arrays, then the profile
    n_times = duration / dt + 1.0  # a float: 1e300 output times must not overflow before the check
    limit, source = memory_limit()
    memory = MemoryBudget(limit, source)
    n_inputs = len(model.network.inputs)
    n_state = 2 * (model.n_dof - model.n_massless) + model.n_massless
    memory.take(output_bytes(n_times, model.n_dof, n_state, n_inputs, n_outputs), "--duration/--dt",
                f"{n_times:.4g} output times ({duration:g} s every {dt:g} s) of {1 + n_outputs + n_inputs} columns",
                "use a larger --dt or a shorter --duration")
    notes: list = []
    profile, x0 = parse_input(args.input, model, speed, memory=memory, notes=notes)
    for line in notes:
        say(line)

    if not isinstance(profile, Flat) and not model.network.inputs:
        raise ConfigError("--input", "this model has no track inputs; use free:<dof>=<displacement> for free "
                                     "vibration")
    n_t = int(round(duration / dt)) + 1
    t_s = np.linspace(0.0, (n_t - 1) * dt, n_t)
    drives = sorted({"vertical" if i.direction == "z" else "lateral" if i.direction == "y" else i.direction
                     for i in model.network.inputs})
    what = "free vibration" if isinstance(profile, Flat) else (
        f"{type(profile).__name__} ({' and '.join(drives)} track input{'s' if len(model.network.inputs) > 1 else ''})")
    print(f"simulating {duration:g} s at {speed * 3.6:.4g} km/h, {what}, {n_t} output times ...",
          file=sys.stderr, flush=True)
    out = args.out or os.path.join("out", os.path.splitext(os.path.basename(args.config))[0] + "-simulate")
    check_out_dir(out)
    max_steps = max(200_000, int(30_000 * duration))
    with locked(out, "simulate run"):  # before the work: a second run into this folder is refused at once
        # diffrax's failure channel (throw=False): the solve is the same, a failure comes back in the result
        with interrupts.abandonable("interrupted: nothing written"):
            sim = simulate(model, profile=profile, t_s=t_s, speed_m_s=speed, outputs=specs, x0=x0,
                           solver=args.solver, max_steps=max_steps, throw=False)
        _check_solver_result(sim.trajectory.result, max_steps, sim=sim, model=model, solver=args.solver)
        try:
            with interrupts.deferred():  # the table and the save of a computed simulation are not interrupted
                print(sim.table())
                _warn_lift_off(model, sim)
                sim.save(out, progress=say)
        except KeyboardInterrupt:
            say(f"interrupted: the result was written to {out} first")
            return interrupts.exit_status()
    return 0


def _check_solver_result(result, max_steps: int, *, sim: Simulation | None = None, model=None,
                         solver: str = "tsit5") -> None:
    """What went wrong, as far as it is known, as a one-line ConfigError; nothing written.

    In this order: a track input that is not finite (the profile); an initial state that is not finite (no
    solver can start from it, so no other solver is suggested); the step budget running out (too long a
    record for the model: the message says what sets the step count, the input's shortest feature or the
    model's fastest mode, and suggests an implicit solver only for the latter); a result that is not finite
    (an overflow, e.g. heights of 1e300 m). Any other solver failure is a RuntimeError with diffrax's
    message.
    """
    import diffrax

    if sim is not None:
        tr = sim.trajectory
        t = np.asarray(tr.t)
        u = np.asarray(tr.u)
        if u.size and not np.all(np.isfinite(u)):
            i, j = (int(k) for k in np.argwhere(~np.isfinite(u))[0])
            raise ConfigError("--input", f"the track input is not finite at t = {t[i]:g} s (wheel "
                                         f"'{sim.input_names[j]}'): check the profile's heights")
        start = np.concatenate([np.asarray(tr.q)[0], np.asarray(tr.v)[0]])
        if not np.all(np.isfinite(start)):
            raise ConfigError("--input", "the initial state is not finite (the static start K q = K_u u(0), "
                                         "or the given initial displacements), so no solver can integrate from "
                                         "it; check the input at t = 0 and the model's parameters")
    if bool(result == diffrax.RESULTS.max_steps_reached):
        msg = f"the solver needed more than {max_steps} steps"
        hint = "simulate a shorter time"
        if sim is not None:
            msg, hint = _step_budget_diagnosis(sim, model, solver, max_steps, msg, hint)
        raise ConfigError("--duration", f"{msg}; {hint}")
    if not bool(result == diffrax.RESULTS.successful):
        raise RuntimeError(f"simulate: the solver failed: {diffrax.RESULTS[result]}")
    if sim is not None:
        bad = sim.first_non_finite()
        if bad is not None:
            umax = float(np.max(np.abs(np.asarray(sim.trajectory.u)), initial=0.0))
            raise ConfigError("--input", f"the response is not finite from t = {bad[0]:g} s ('{bad[1]}'): it "
                                         f"overflows (largest track input {umax:g} m); nothing was written, "
                                         "check the input's heights or scale")


#: Numbers beyond this (m, m/s) leave too little room below the float64 maximum (1.8e308) for the products
#: of the state equations (stiffness/mass ratios up to 1e12, their squares): a failed solve with such an
#: input or state is an overflow, not a long or stiff record.
_OVERFLOW_DANGER = 1e150


def _step_budget_diagnosis(sim: Simulation, model, solver: str, max_steps: int, msg: str, hint: str):
    """The step budget ran out: where the solver stopped and what is known to set the step count."""

    tr = sim.trajectory
    t = np.asarray(tr.t)
    finite = np.isfinite(np.asarray(tr.q)).all(axis=1) & np.isfinite(np.asarray(tr.v)).all(axis=1)
    reached = float(t[int(np.nonzero(finite)[0][-1])]) if finite.any() else float(t[0])
    duration = float(t[-1] - t[0])
    msg += f" and stopped after t = {reached:g} s of {float(t[-1]):g} s"
    hint = "simulate a shorter --duration"
    u = np.asarray(tr.u)
    u_max = float(np.max(np.abs(u[np.isfinite(u)]), initial=0.0))
    x_max = max(float(np.max(np.abs(np.asarray(a)[finite]), initial=0.0)) for a in (tr.q, tr.v))
    if max(u_max, x_max) > _OVERFLOW_DANGER:
        return (msg, f"the response overflows (track input up to {u_max:.3g} m, state up to {x_max:.3g}), "
                     "which no solver or duration changes: check the input's heights or scale")
    V = sim.speed_m_s
    feature = float(np.asarray(sim.profile.feature_m())) if hasattr(sim.profile, "feature_m") else math.inf
    if V > 0 and math.isfinite(feature) and feature > 0:
        dtmax = 0.5 * feature / V
        n_feature = duration / dtmax
        if n_feature > 0.5 * max_steps:
            return (msg, f"the input's shortest feature ({feature:g} m) caps the step at {dtmax:.3g} s at this "
                         f"speed, about {n_feature:.3g} steps: {hint}, or use a coarser input (a larger dx=)")
    if model is not None and str(solver).lower() not in ("kvaerno3", "kvaerno5"):
        mats = model.matrices(with_speed(model.network, model.params, V))
        A = np.asarray(state_space_input(mats.M, mats.C, mats.K, None, mats.C_u, mats.K_u, model.n_massless).A)
        lam = float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0
        n_stable = duration * lam / 3.0  # an explicit Runge-Kutta step must stay below about 3/|λ|
        if n_stable > 0.5 * max_steps:
            return (msg, f"the model is stiff: its fastest mode (|λ| = {lam:.3g} 1/s) needs about "
                         f"{n_stable:.3g} steps of an explicit solver; use --solver kvaerno5 or {hint}")
    return msg, hint


def _warn_lift_off(model, sim: Simulation) -> None:
    """Warn when a wheel would lift off (dynamic unloading ≥ the static load): the linear model fails."""

    if not any(inp.direction == "z" for inp in model.network.inputs):
        return
    ratio = np.asarray(wheel_unloading(model, model.params, sim.trajectory))
    if not np.isfinite(ratio).any():
        return
    worst = np.nanmax(ratio, axis=0)
    j = int(np.nanargmax(worst))
    names = [inp.name for inp in model.network.inputs if inp.direction == "z"]
    if worst[j] >= 1.0:
        t_hit = float(np.asarray(sim.trajectory.t)[int(np.nanargmax(ratio[:, j] >= 1.0))])
        print(f"warning: wheel '{names[j]}' unloads by {100 * worst[j]:.{'0f' if worst[j] < 1e4 else '3g'}} % of "
              f"its static load (first at "
              f"t = {t_hit:.3f} s): it would lift off, and the linear contact model is not valid beyond that",
              file=sys.stderr)
    else:
        print(f"largest wheel unloading: {100 * worst[j]:.1f} % of the static load (wheel '{names[j]}')",
              file=sys.stderr)


if __name__ == "__main__":
    run(main)
