"""Constraints: one type per class, registered by name, each a pure function of a load case's shared solves.

A constraint type is a frozen dataclass with

* ``from_config(model, raw, path)`` — parse and check its entry of ``design.constraints`` (ConfigError
  naming the key);
* ``labels`` (one per entry it produces) and ``unit``;
* ``evaluate(case) -> (g, value, limit)`` — arrays of one entry per label: ``g <= 0`` when satisfied
  (normalised: relative to the limit, or a log-distance for frequency bands), the physical value and
  its limit for reports;
* ``needs`` — the shared solves (:data:`trackopt.design.case.NEEDS`) it reads,

and :func:`register_constraint` adds it under its ``type`` name. The built-in types use the library's own
primitives: :func:`trackopt.aggregates.band_distance`, :func:`trackopt.modal.damping_ratio`, the rigid-root
and stability tolerances of the eigen-solvers, :func:`trackopt.hunting.critical_speed_bounded`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from .._numerics.eig import RIGID_RTOL_COMPLEX, STABLE_RTOL
from ..aggregates import band_distance
from ..errors import ConfigError, suggest
from ..modal import damping_ratio
from ..outputs import Output, OutputSet, outputs
from ..schema import check_keys, join, number, speeds as parse_speeds
from ..units import parse_quantity

__all__ = ["CONSTRAINTS", "register_constraint", "parse_constraint", "ResonanceAvoidance", "MinDampingRatio",
           "StaticDeflection", "RmsTravel", "WheelLoadRatio", "Stability", "CriticalSpeed"]

#: type name → constraint class.
CONSTRAINTS: dict[str, type] = {}


def register_constraint(cls):
    """Class decorator: register ``cls`` (with a ``type`` ClassVar and ``keys``) as a constraint type."""
    CONSTRAINTS[cls.type] = cls
    return cls


def parse_constraint(model, raw, path):
    """One entry of ``design.constraints`` → an instance of its registered class."""
    if not isinstance(raw, dict) or "type" not in raw:
        raise ConfigError(path, f"expected a mapping with a type, got {raw!r}")
    typ = raw["type"]
    if typ not in CONSTRAINTS:
        raise ConfigError(join(path, "type"), f"unknown constraint '{typ}'{suggest(str(typ), list(CONSTRAINTS))}")
    cls = CONSTRAINTS[typ]
    check_keys(raw, cls.keys, path)
    return cls.from_config(model, raw, path)


def _required(raw, key, path):
    if key not in raw:
        raise ConfigError(join(path, key), "missing required key")
    return raw[key]


def _positive_length(raw, key, path):
    limit = parse_quantity(_required(raw, key, path), "length", join(path, key))
    if not limit > 0:
        raise ConfigError(join(path, key), f"expected a positive length, got {raw[key]!r}")
    return limit


def _elements(model, raw, path):
    el = _required(raw, "element", path)
    targets = el if isinstance(el, list) else [el]
    names = [e.name for e in model.network.elements]
    for e in targets:
        if e not in names:
            raise ConfigError(join(path, "element"), f"unknown element '{e}'{suggest(str(e), names)}")
    return targets


# ----- frequencies ---------------------------------------------------------------------------------------
@register_constraint
@dataclasses.dataclass(frozen=True)
class ResonanceAvoidance:
    """Undamped modes outside the widened excitation bands: ``g = −band_distance`` per mode and band."""

    type: ClassVar[str] = "resonance_avoidance"
    keys: ClassVar[tuple] = ("type", "modes", "margin", "excitations", "harmonics")
    needs: ClassVar[frozenset] = frozenset({"undamped"})
    unit: ClassVar[str] = "Hz"
    labels: tuple
    modes: tuple
    margin: float
    bands_rad_s: tuple

    @classmethod
    def from_config(cls, model, raw, path):
        if model.network.has_contacts:
            raise ConfigError(join(path, "type"), "resonance_avoidance uses undamped modes, which a model with "
                              "wheel-rail creep (non-symmetric stiffness) does not have; use critical_speed")
        sc = model.scenario
        if sc is None or not sc.excitations:
            raise ConfigError(join(path, "type"), "resonance_avoidance needs scenario.excitations")
        n_mass = model.n_dof - model.n_massless
        modes = raw.get("modes", "all")
        if modes == "all":
            modes = list(range(1, n_mass + 1))
        if not isinstance(modes, list) or not modes or not all(
                isinstance(m, int) and not isinstance(m, bool) and 1 <= m <= n_mass for m in modes):
            raise ConfigError(join(path, "modes"), f"expected 'all' or a list of mode numbers 1..{n_mass}, got {modes!r}")
        margin = number(raw.get("margin", 0.1), join(path, "margin"))
        if not 0 <= margin < 1:
            raise ConfigError(join(path, "margin"), f"expected a relative margin in [0, 1), got {margin!r}")
        names = [e.name for e in sc.excitations]
        wanted = raw.get("excitations", names)
        if not isinstance(wanted, list):
            raise ConfigError(join(path, "excitations"), f"expected a list of excitation names, got {wanted!r}")
        for w in wanted:
            if w not in names:
                raise ConfigError(join(path, "excitations"), f"unknown excitation '{w}'{suggest(str(w), names)}")
        harmonics = raw.get("harmonics")
        bands = [b for b in sc.bands() if b.excitation in wanted and (harmonics is None or b.harmonic in harmonics)]
        if not bands:
            raise ConfigError(path, "selects no band (check excitations and harmonics)")
        labels = tuple(f"mode {m} outside {b.excitation} k={b.harmonic} band ±{margin:.0%}" for m in modes for b in bands)
        return cls(labels, tuple(modes), margin, tuple((b.lo_rad_s, b.hi_rad_s) for b in bands))

    def evaluate(self, case):
        omega = case.omega[np.asarray(self.modes) - 1]
        bands = jnp.asarray(self.bands_rad_s)  # (nb, 2)
        lo = jnp.log(bands[:, 0] * (1 - self.margin))
        hi = jnp.log(bands[:, 1] * (1 + self.margin))
        # (modes, bands): the distance to each band separately (one constraint entry per band)
        dist = jax.vmap(lambda b: band_distance(omega, b[None], self.margin), out_axes=1)(bands)
        x = jnp.log(jnp.maximum(omega, 1e-300))[:, None]
        value = jnp.broadcast_to(omega[:, None] / (2 * jnp.pi), dist.shape)
        nearest = jnp.where(x < 0.5 * (lo + hi), lo, hi)  # the widened edge the mode should keep beyond
        return -dist.ravel(), value.ravel(), (jnp.exp(nearest) / (2 * jnp.pi)).ravel()


def _rigid(lam):
    """Structural rigid-body roots: |λ| within the eigen-solver's rigid tolerance of zero."""
    mag = jnp.abs(lam)
    return mag <= RIGID_RTOL_COMPLEX * jnp.max(mag)


@register_constraint
@dataclasses.dataclass(frozen=True)
class MinDampingRatio:
    """The least-damped oscillating mode below ``max_frequency`` has ζ >= ``min``: g = (ζ_min − ζ)/ζ_min."""

    type: ClassVar[str] = "min_damping_ratio"
    keys: ClassVar[tuple] = ("type", "min", "max_frequency")
    needs: ClassVar[frozenset] = frozenset({"complex"})
    unit: ClassVar[str] = "-"
    labels: tuple
    zeta_min: float
    max_rad_s: float

    @classmethod
    def from_config(cls, model, raw, path):
        zmin = number(_required(raw, "min", path), join(path, "min"), positive=True)
        fmax = parse_quantity(raw.get("max_frequency", 1e9), "frequency", join(path, "max_frequency"))
        return cls((f"damping ratio >= {zmin:g} (modes below {fmax:g} Hz)",), zmin, 2 * math.pi * fmax)

    def evaluate(self, case):
        lam = case.lam
        keep = (lam.imag > 0) & ~_rigid(lam) & (jnp.abs(lam) <= self.max_rad_s)
        zeta = damping_ratio(lam)
        g = jnp.where(keep, (self.zeta_min - zeta) / self.zeta_min, -1.0)
        # The least-damped mode decides; max is piecewise smooth, which the augmented Lagrangian handles.
        return jnp.max(g)[None], jnp.min(jnp.where(keep, zeta, jnp.inf))[None], jnp.asarray([self.zeta_min])


@register_constraint
@dataclasses.dataclass(frozen=True)
class Stability:
    """Every non-rigid root decays: max Re λ/|λ| (= −ζ of the least-damped root) <= ``tolerance``."""

    type: ClassVar[str] = "stability"
    keys: ClassVar[tuple] = ("type", "tolerance")
    needs: ClassVar[frozenset] = frozenset({"complex"})
    unit: ClassVar[str] = "-"
    labels: tuple
    tolerance: float

    @classmethod
    def from_config(cls, model, raw, path):
        tol = number(raw.get("tolerance", STABLE_RTOL), join(path, "tolerance"))
        return cls(("stability: max Re λ/|λ| (−ζ_min) <= 0",), tol)

    def evaluate(self, case):
        lam = case.lam
        rigid = _rigid(lam)
        value = jnp.max(jnp.where(rigid, -1.0, lam.real / jnp.where(rigid, 1.0, jnp.abs(lam))))
        return (value - self.tolerance)[None], value[None], jnp.asarray([self.tolerance])


# ----- deflections and loads -----------------------------------------------------------------------------
@register_constraint
@dataclasses.dataclass(frozen=True)
class StaticDeflection:
    """Static deflection under gravity of each element <= ``max``: g = |δ|/δ_max − 1."""

    type: ClassVar[str] = "static_deflection"
    keys: ClassVar[tuple] = ("type", "element", "max")
    needs: ClassVar[frozenset] = frozenset({"static"})
    unit: ClassVar[str] = "m"
    labels: tuple
    outs: OutputSet
    limit: float

    @classmethod
    def from_config(cls, model, raw, path):
        limit = _positive_length(raw, "max", path)
        targets = _elements(model, raw, path)
        return cls(tuple(f"static deflection {e}" for e in targets),
                   outputs(model, [Output("travel", e) for e in targets]), limit)

    def evaluate(self, case):
        delta = jnp.abs(self.outs.matrices(case.params).Cq @ case.q_static)
        return delta / self.limit - 1.0, delta, jnp.full(delta.shape, self.limit)


@register_constraint
@dataclasses.dataclass(frozen=True)
class RmsTravel:
    """RMS travel of one element on the track spectrum (band rule) <= ``max``: g = σ/σ_max − 1."""

    type: ClassVar[str] = "rms_travel"
    keys: ClassVar[tuple] = ("type", "element", "max", "speed")
    needs: ClassVar[frozenset] = frozenset({"frf"})
    unit: ClassVar[str] = "m"
    labels: tuple
    outs: OutputSet
    limit: float
    speeds: tuple

    @classmethod
    def from_config(cls, model, raw, path):
        limit = _positive_length(raw, "max", path)
        targets = _elements(model, raw, path)
        if len(targets) != 1:
            raise ConfigError(join(path, "element"), "rms_travel takes one element; list one constraint per element")
        if model.scenario is None or model.scenario.track_spectrum is None:
            raise ConfigError(join(path, "type"), "rms_travel needs scenario.track_spectrum")
        return cls((f"RMS travel {targets[0]}",), outputs(model, [Output("travel", targets[0])]), limit,
                   parse_speeds(model, raw.get("speed"), join(path, "speed")))

    def evaluate(self, case):
        rms = case.rms(self.outs, self.speeds)[0]
        return (rms / self.limit - 1.0)[None], rms[None], jnp.asarray([self.limit])


@register_constraint
@dataclasses.dataclass(frozen=True)
class WheelLoadRatio:
    """RMS dynamic / static wheel load of each input <= ``max``."""

    type: ClassVar[str] = "wheel_load_ratio"
    keys: ClassVar[tuple] = ("type", "inputs", "max", "speed")
    needs: ClassVar[frozenset] = frozenset({"frf", "static"})
    unit: ClassVar[str] = "-"
    labels: tuple
    outs: OutputSet
    limit: float
    speeds: tuple

    @classmethod
    def from_config(cls, model, raw, path):
        inputs = list(model.network.input_names)
        chosen = raw.get("inputs", inputs)
        if not isinstance(chosen, list) or not chosen:
            raise ConfigError(join(path, "inputs"), f"expected a list of track inputs, got {chosen!r}")
        for i in chosen:
            if i not in inputs:
                raise ConfigError(join(path, "inputs"), f"unknown track input '{i}'{suggest(str(i), inputs)}")
        limit = number(_required(raw, "max", path), join(path, "max"), positive=True)
        if model.scenario is None or model.scenario.track_spectrum is None:
            raise ConfigError(join(path, "type"), "wheel_load_ratio needs scenario.track_spectrum")
        return cls(tuple(f"dynamic/static wheel load {i}" for i in chosen),
                   outputs(model, [Output("wheel_force", i) for i in chosen]), limit,
                   parse_speeds(model, raw.get("speed"), join(path, "speed")))

    def evaluate(self, case):
        static = jnp.abs(self.outs.matrices(case.params).Cq @ case.q_static)  # static wheel loads, N
        ratio = case.rms(self.outs, self.speeds) / static
        return ratio / self.limit - 1.0, ratio, jnp.full(ratio.shape, self.limit)


# ----- hunting -------------------------------------------------------------------------------------------
@register_constraint
@dataclasses.dataclass(frozen=True)
class CriticalSpeed:
    """Hunting speed V* >= ``min`` or (1 + ``margin``)·V_max: g = 1 − V*/V_required (see module design docs)."""

    type: ClassVar[str] = "critical_speed"
    keys: ClassVar[tuple] = ("type", "min", "margin", "bracket")
    needs: ClassVar[frozenset] = frozenset()
    unit: ClassVar[str] = "m/s"
    labels: tuple
    v_min: float
    lo: float
    hi: float

    @classmethod
    def from_config(cls, model, raw, path):
        if not model.network.has_contacts:
            raise ConfigError(join(path, "type"), "critical_speed needs a model with wheel–rail contacts "
                                                  "(templates wheelset_lateral, bogie_lateral)")
        if "min" in raw and "margin" in raw:
            raise ConfigError(join(path, "margin"), "give either min (a speed) or margin (over the top speed), not both")
        if "min" in raw:
            vmin = parse_quantity(raw["min"], "speed", join(path, "min"))
            if not vmin > 0:
                raise ConfigError(join(path, "min"), f"expected a positive speed, got {raw['min']!r}")
            label = f"critical speed >= {vmin * 3.6:.0f} km/h"
        else:
            margin = number(raw.get("margin", 0.1), join(path, "margin"))
            if not margin >= 0:
                raise ConfigError(join(path, "margin"), f"expected a non-negative relative margin, got {raw.get('margin')!r}")
            if model.scenario is None:
                raise ConfigError(join(path, "margin"), "needs the scenario's top speed (scenario.speed.max) or min")
            vmin = (1.0 + margin) * model.scenario.speed_max_m_s
            label = f"critical speed >= (1 + {margin:g}) x top speed = {vmin * 3.6:.0f} km/h"
        bracket = raw.get("bracket", [1.0, 3.0 * vmin])
        if not isinstance(bracket, list) or len(bracket) != 2:
            raise ConfigError(join(path, "bracket"), f"expected [low, high] speeds, got {bracket!r}")
        lo, hi = (parse_quantity(x, "speed", join(path, f"bracket.{i}")) for i, x in enumerate(bracket))
        if not 0 < lo < hi:
            raise ConfigError(join(path, "bracket"), f"expected 0 < low < high, got {bracket!r}")
        if not lo < vmin < hi:
            raise ConfigError(join(path, "bracket"), f"expected the bracket to contain the required "
                                                     f"{vmin * 3.6:.0f} km/h, got {bracket!r}")
        return cls((label,), vmin, lo, hi)

    def evaluate(self, case):
        from ..hunting import critical_speed_bounded

        v = critical_speed_bounded(case.model, case.params, self.lo, self.hi)
        return (1.0 - v / self.v_min)[None], v[None], jnp.asarray([self.v_min])
