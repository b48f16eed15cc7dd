"""The ``design:`` section of a config, parsed into typed specs.

.. code-block:: yaml

    design:
      variables:                       # any parameter or group (a group ties its members)
        k_s: {min: 0.3 MN/m, max: 1.5 MN/m}
        c_s: {min: 5 kN*s/m, max: 150 kN*s/m, scale: log}      # scale: log (default if min > 0) | linear
      objective:                       # one term or a list; terms are normalised by their baseline value
        - {type: wb_rms, output: {acceleration: car, x: 0 m}, speed: nominal, weight: 1}
        - {type: peak_transmissibility, output: {displacement: car}, band: [0.5 Hz, 20 Hz]}
        - {type: rms, output: {travel: secondary_1}, speed: band, weight: 0.5}
        - {type: sperling, output: {acceleration: car}}
        - {type: wd_rms, output: {acceleration: car, direction: y}}   # lateral comfort (Wd), lateral inputs
        - {type: parameter, parameter: k_px}    # a parameter's own value (a soft primary yaw stiffness
                                                # for curving, a small damper for cost), any model
      load_case_objective: max         # max (worst case) | mean over the load cases
      constraints:
        - {type: resonance_avoidance, modes: [car body bounce, car body pitch], margin: 0.1}   # damped frequency
        - {type: resonance_avoidance, modes: [5, 6], frequency: undamped, excitations: [slab-track units], harmonics: [1]}
        - {type: min_damping_ratio, min: 0.1, max_frequency: 3 Hz}
        - {type: static_deflection, element: secondary_1, max: 60 mm}
        - {type: rms_travel, element: secondary_1, max: 20 mm, speed: nominal}
        - {type: wheel_load_ratio, max: 0.3}                       # RMS dynamic / static wheel load
        - {type: stability}                                       # every root has Re λ <= 0
        - {type: critical_speed, margin: 0.1, bracket: [5 km/h, 900 km/h]}   # hunting: V* >= 1.1 V_max
      load_cases:                      # parameter overrides, e.g. tare and fully laden car body
        - {name: tare, parameters: {m_c: 47.8 t}}
        - {name: laden, parameters: {m_c: 54.2 t, I_c: 2.22e6}}
        # factors act on top of the design: a failed damper whatever damping the design gives it
        - {name: one damper failed, parameters: {m_c: 54.2 t}, factors: {c_s: 0.5}}
      frequencies: {min: 0.1 Hz, max: 40 Hz, points: 512}          # log-spaced grid for FRFs and RMS
      optimizer: {method: lbfgs, starts: 8, seed: 0, outer_iterations: 12, inner_iterations: 150}

Speeds: ``nominal`` (the scenario's nominal speed), ``band`` (5 speeds across the operating band: the
worst one for peaks, the mean square for RMS) or a speed ("250 km/h"). Every RMS and comfort value follows
the band rule of :mod:`trackopt.random_response`. Constraint values are normalised (``g <= 0`` when
satisfied): relative to their limit, or log-distances for frequency bands.

``critical_speed`` (models with wheel–rail contacts) asks for a hunting speed V* (see
:mod:`trackopt.hunting`) of at least ``min`` (a speed) or ``(1 + margin) · V_max`` (the scenario's top
speed, ``margin`` default 0.1); g = 1 − V*/V_required. V* is found in ``bracket`` (default
[1 m/s, 3 V_required]); a design stable on the whole bracket counts as V* = its upper end.

Objective and constraint types come from registries (:mod:`trackopt.design.objectives`,
:mod:`trackopt.design.constraints`); the optimiser settings are a :class:`DriverSpec` that
:func:`trackopt.design.optimize` hands to the optimiser.
"""

from __future__ import annotations

import dataclasses

from ..errors import ConfigError, suggest
from ..rules import check_range, violation
from ..schema import (MAX_STARTS, ParameterRange, as_list, check_keys, check_value, frequency_grid, join, number,
                      kind_words, parameter_range)
from ..units import parse_quantity
from .constraints import parse_constraint
from .objectives import parse_term

__all__ = ["DESIGN_KEYS", "DRIVER_KEYS", "VARIANT_KEYS", "METHODS", "NOMINAL", "Variable", "LoadCase", "Variant",
           "DriverSpec", "DesignSpec", "parse"]

DESIGN_KEYS = ("variables", "objective", "constraints", "load_cases", "load_case_objective", "variants",
               "frequencies", "optimizer")
VARIANT_KEYS = ("name", "options", "parameters", "load_cases")
#: The name of the config's own vehicle among a design's variants.
NOMINAL = "nominal"
DRIVER_KEYS = ("method", "starts", "seed", "outer_iterations", "inner_iterations", "learning_rate")
METHODS = ("lbfgs", "adam")

#: The largest load-case factor (a factor scales a value of the design; beyond this it is a typing error).
MAX_FACTOR = 1e6

#: A design variable: a parameter or a group of tied parameters with bounds (SI), log or linear scale.
Variable = ParameterRange


@dataclasses.dataclass(frozen=True)
class LoadCase:
    """A named set of parameter overrides (SI), e.g. the laden car body, and factors applied on top of
    the design (``factors: {c_yd: 0.5}``: one of two yaw dampers failed, whatever damping the design
    gives them)."""

    name: str
    overrides: dict
    factors: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class Variant:
    """A variant of the vehicle a design must also satisfy: the config's vehicle with template ``options``
    and ``parameters`` changed (config values, read by :func:`trackopt.config.variant`), evaluated in
    ``load_cases`` (names of the design's load cases; None: all)."""

    name: str
    options: dict
    parameters: dict
    load_cases: tuple | None = None


@dataclasses.dataclass(frozen=True)
class DriverSpec:
    """Optimiser settings of the ``design.optimizer`` section (read by :func:`trackopt.design.optimize`)."""

    method: str = "lbfgs"
    starts: int = 8
    seed: int = 0
    outer_iterations: int = 12
    inner_iterations: int = 150
    learning_rate: float = 0.05


@dataclasses.dataclass(frozen=True)
class DesignSpec:
    """The whole ``design:`` section, typed."""

    variables: tuple
    terms: tuple
    constraints: tuple
    cases: tuple
    case_objective: str
    f_hz: object
    driver: DriverSpec
    variants: tuple = ()


def parse(model, design, objective: bool = True) -> DesignSpec:
    """Read a ``design:`` mapping into a :class:`DesignSpec` (ConfigError naming the key on bad input).

    ``objective=False`` leaves the objective's terms out (a variant of the vehicle: the objective is the
    config's own vehicle's)."""
    if not design:
        raise ConfigError("design", "missing required key: the config has no design section to optimise")
    check_keys(design, DESIGN_KEYS, "design", required=("variables", "objective"))
    variables = _variables(model, design["variables"], "design.variables")
    f_hz = frequency_grid(design.get("frequencies") or {}, "design.frequencies")
    terms = [parse_term(model, t, join("design.objective", i))
             for i, t in enumerate(as_list(design["objective"], "design.objective"))] if objective else [None]
    if not terms:
        raise ConfigError("design.objective", "expected at least one objective term")
    terms = [t for t in terms if t is not None]
    constraints = [parse_constraint(model, c, join("design.constraints", i))
                   for i, c in enumerate(as_list(design.get("constraints") or [], "design.constraints"))]
    cases = _load_cases(model, design.get("load_cases"), "design.load_cases", variables)
    agg = design.get("load_case_objective", "max")
    if agg not in ("max", "mean"):
        raise ConfigError("design.load_case_objective", f"expected max or mean, got {agg!r}")
    variants = _variants(model, design.get("variants"), "design.variants", cases)
    names = {v.name for v in variants} | {NOMINAL}
    for i, c in enumerate(constraints):
        for name in c.variants or ():
            if name not in names:
                raise ConfigError(join(join("design.constraints", i), "variants"), f"unknown variant '{name}'"
                                  f"{suggest(str(name), sorted(names))}")
    return DesignSpec(tuple(variables), tuple(terms), tuple(constraints), tuple(cases), agg, f_hz,
                      _driver(design.get("optimizer") or {}, "design.optimizer"), tuple(variants))


def _variants(model, raw, path, cases) -> list[Variant]:
    """``design.variants``: names, template options (checked when the variant is built), parameter values
    (config values; null removes one) and the load cases each is evaluated in."""
    if raw is None:
        return []
    if not isinstance(raw, list) or not raw:
        raise ConfigError(path, f"expected a list of variants such as [{{name: soft bushes, parameters: "
                                f"{{k_yd: 5 MN/m}}}}], got {raw!r}")
    case_names = [c.name for c in cases]
    out = []
    for i, entry in enumerate(raw):
        p = join(path, i)
        check_keys(entry, VARIANT_KEYS, p, required=("name",))
        name = str(entry["name"])
        if name == NOMINAL:
            raise ConfigError(join(p, "name"), f"'{NOMINAL}' is the config's own vehicle; give the variant another name")
        if name in [v.name for v in out]:
            raise ConfigError(join(p, "name"), f"duplicate variant name '{name}'")
        options = entry.get("options") or {}
        parameters = entry.get("parameters") or {}
        for key, value in (("options", options), ("parameters", parameters)):
            if not isinstance(value, dict):
                raise ConfigError(join(p, key), f"expected a mapping, got {value!r}")
        if not options and not parameters:
            raise ConfigError(p, "a variant changes options, parameters or both")
        if options and model.template is None:
            raise ConfigError(join(p, "options"), "a hand-written network has no options (give parameters)")
        only = entry.get("load_cases")
        if only is not None:
            if not isinstance(only, list) or not only or not all(isinstance(c, str) for c in only):
                raise ConfigError(join(p, "load_cases"), f"expected a list of load case names, got {only!r}")
            for c in only:
                if c not in case_names:
                    raise ConfigError(join(p, "load_cases"), f"'{c}' is not a load case{suggest(c, case_names)}")
            only = tuple(only)
        out.append(Variant(name, dict(options), dict(parameters), only))
    return out


def _scaled(model, v: Variable, raw, path) -> tuple[str, ...]:
    """The members of the parameters (or groups) a variable's ``scales`` keeps in proportion to it."""
    if raw is None:
        return ()
    names = raw if isinstance(raw, list) else [raw]
    out = []
    for name in names:
        if name not in model.specs:
            raise ConfigError(path, f"unknown parameter '{name}'{suggest(str(name), list(model.specs))}")
        members = model.specs[name].members or (name,)
        if not all(model.params.get(m, 0.0) > 0 for m in members + v.members[:1]):
            raise ConfigError(path, f"'{name}' and '{v.name}' need positive baseline values to keep their ratio")
        out += [m for m in members if m not in out]
    return tuple(out)


def _variables(model, raw, path) -> list[Variable]:
    if not isinstance(raw, dict) or not raw:
        raise ConfigError(path, f"expected a mapping of parameter names to bounds, got {raw!r}")
    out = []
    for name, spec in raw.items():
        v = parameter_range(model, name, spec, join(path, name), keys=("min", "max", "scale", "scales"))
        check_range(model, str(name), v.lo, v.hi, join(path, name))  # the physical rules at both bounds
        out.append(dataclasses.replace(v, scaled=_scaled(model, v, spec.get("scales"), join(join(path, name), "scales"))))
    seen = {}
    for v in out:
        for m in v.members + v.scaled:
            if m in seen:
                raise ConfigError(join(path, v.name), f"parameter '{m}' is already set by variable '{seen[m]}'")
            seen[m] = v.name
    return out


def _load_cases(model, raw, path, variables=()) -> list[LoadCase]:
    """The load cases, checked as the config's parameters are (:func:`trackopt.schema.check_value`, and the
    physical rules of :mod:`trackopt.rules` on each case's values, at the variables' bounds too where a
    factor scales a design variable). A case may not override a design variable (the optimiser sets it in
    every case); ``factors`` scale the design's value instead. A group's factor applies to each member."""
    if raw is None:
        return [LoadCase("nominal", {})]
    if not isinstance(raw, list) or not raw:
        raise ConfigError(path, f"expected a list of load cases, got {raw!r}")
    designed = {m: v.name for v in variables for m in v.members + v.scaled}
    cases = []
    for i, case in enumerate(raw):
        p = join(path, i)
        check_keys(case, ("name", "parameters", "factors"), p, required=("name",))
        overrides = {}
        raw_overrides = case.get("parameters") or {}
        if not isinstance(raw_overrides, dict):
            raise ConfigError(join(p, "parameters"), f"expected a mapping such as {{m_c: 54.2 t}}, got {raw_overrides!r}")
        for name, value in raw_overrides.items():
            pp = join(join(p, "parameters"), name)
            if name not in model.specs:
                raise ConfigError(pp, f"unknown parameter '{name}'{suggest(str(name), list(model.specs))}")
            spec = model.specs[name]
            set_by = sorted({designed[m] for m in spec.members or (name,) if m in designed})
            if set_by:
                raise ConfigError(pp, f"'{name}' is set by the design variable '{set_by[0]}' in every load case; "
                                      f"a load case can scale it (factors: {{{name}: 0.5}}) but not fix it")
            overrides[name] = parse_quantity(value, spec.kind, pp)
            check_value(overrides[name], spec.kind, pp)
            if spec.positive and not overrides[name] > 0:
                raise ConfigError(pp, f"expected a positive {kind_words(spec.kind)}, got {value!r}")
        factors = {}
        raw_factors = case.get("factors") or {}
        if not isinstance(raw_factors, dict):
            raise ConfigError(join(p, "factors"), f"expected a mapping such as {{c_yd: 0.5}}, got {raw_factors!r}")
        for name, value in raw_factors.items():
            pp = join(join(p, "factors"), name)
            if name not in model.specs:
                raise ConfigError(pp, f"unknown parameter '{name}'{suggest(str(name), list(model.specs))}")
            if name in overrides:
                raise ConfigError(pp, "a parameter takes an override or a factor in one load case, not both")
            kind = model.specs[name].kind
            f = number(value, pp)
            positive = kind in ("mass", "inertia") or model.specs[name].positive
            if not (0 < f if positive else 0 <= f) or not f <= MAX_FACTOR:
                raise ConfigError(pp, f"expected a factor {'>' if positive else '>='} 0 and <= {MAX_FACTOR:g} (a "
                                      f"{kind.replace('_', ' ')}), got {value!r}")
            for m in model.specs[name].members or (name,):  # a group's factor scales each member
                if m in factors:
                    raise ConfigError(pp, f"parameter '{m}' already has a factor in this load case")
                factors[m] = f
        if str(case["name"]) in [c.name for c in cases]:
            raise ConfigError(join(p, "name"), f"duplicate load case name '{case['name']}'")
        _check_case(model, LoadCase(str(case["name"]), overrides, factors), variables, p)
        cases.append(LoadCase(str(case["name"]), overrides, factors))
    return cases


def _check_case(model, case: LoadCase, variables, path) -> None:
    """Refuse a load case whose values break a physical rule (:mod:`trackopt.rules`): at the config's values
    of the design variables, and at each variable's bounds where the case's factors scale it."""
    base = model.parameters(case.overrides)
    points = [base]
    for v in variables:
        if any(m in case.factors for m in v.members):
            for bound in (v.lo, v.hi):
                points.append({**base, **{m: bound for m in v.members}})
    changed = set(case.overrides) | set(case.factors)
    changed |= {m for n in case.overrides for m in model.specs[n].members}
    supported = True
    try:
        model.check_supported()
    except ConfigError:  # a model with allow_rigid_modes: its cases may be unsupported too
        supported = False
    for p in points:
        p = {k: x * case.factors.get(k, 1.0) for k, x in p.items()}
        bad = violation(model, p, changed)
        if bad is not None:
            rule, value = bad
            raise ConfigError(path, f"load case '{case.name}' makes {rule.label} {value:g}; expected {rule.expected()}")
        if supported and changed:
            try:
                model.check_supported(path, p)
            except ConfigError as exc:
                raise ConfigError(path, f"load case '{case.name}': {exc.detail}") from None


def _seed(raw, path) -> int:
    """A seed: an integer with |seed| < 2^63 (as ``--seed``), the random draws' 64-bit key."""
    if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
        raise ConfigError(path, f"expected an integer, got {raw!r}")
    seed = number(raw, path, integer=True)
    if not -2**63 <= seed < 2**63:
        raise ConfigError(path, f"expected a 64-bit integer (|seed| < 2^63), got {str(raw)[:30]}")
    return seed


def _driver(raw, path) -> DriverSpec:
    check_keys(raw, DRIVER_KEYS, path)
    method = raw.get("method", "lbfgs")
    if method not in METHODS:
        raise ConfigError(join(path, "method"), f"expected lbfgs or adam, got {method!r}")
    d = DriverSpec()
    return DriverSpec(
        method=method,
        starts=number(raw.get("starts", d.starts), join(path, "starts"), positive=True, integer=True,
                      maximum=MAX_STARTS),
        seed=_seed(raw.get("seed", d.seed), join(path, "seed")),
        outer_iterations=number(raw.get("outer_iterations", d.outer_iterations), join(path, "outer_iterations"),
                                positive=True, integer=True),
        inner_iterations=number(raw.get("inner_iterations", d.inner_iterations), join(path, "inner_iterations"),
                                positive=True, integer=True),
        learning_rate=number(raw.get("learning_rate", d.learning_rate), join(path, "learning_rate"), positive=True),
    )
