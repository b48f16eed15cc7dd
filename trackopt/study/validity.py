"""Which designs of a study are physical: the config's rules on the values of bodies, elements and contacts.

A config refuses a zero mass, a negative stiffness or damping (:func:`trackopt.schema.check_value` on the
kinds of :data:`~trackopt.schema.POSITIVE_KINDS` and :data:`~trackopt.schema.NON_NEGATIVE_KINDS`), a
series spring–damper without damping, a wheel–rail contact without a positive creep coefficient,
conicity, radius, contact half-distance or speed, and a vehicle whose stiffness matrix is singular (a body
left unsupported, :meth:`trackopt.model.Model.check_supported`). A study checks the same rules twice:

* on each axis' bounds when the study is read (the axis alone, the other parameters at the config's
  values): a bound that breaks a rule is refused, naming the axis (:func:`check_axis`);
* per design, where a combination can still break one (an element whose value is an expression of
  several parameters, ``k: k_a - k_b``; a stiffness of zero that leaves a body unsupported): such a design
  is not evaluated; its outputs are NaN and its ``status`` column says why (:func:`status_fn`).

Status codes: :data:`STATUS_OK` (0), :data:`STATUS_NONPHYSICAL` (1, a value breaks a rule above),
:data:`STATUS_UNSUPPORTED` (2, K singular).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from ..config import ROT_KIND, TRANS_KIND, CONTACT_KINDS
from ..errors import ConfigError
from ..model import Model
from ..network import ROTATIONS, Expr, with_speed
from ..schema import NON_NEGATIVE_KINDS, POSITIVE_KINDS, check_value

__all__ = ["STATUS_OK", "STATUS_NONPHYSICAL", "STATUS_UNSUPPORTED", "STATUS_CODES", "Rule", "rules", "violation",
           "check_axis", "status_fn"]

STATUS_OK, STATUS_NONPHYSICAL, STATUS_UNSUPPORTED = 0, 1, 2
#: What each value of the ``status`` column means (also written to study.json).
STATUS_CODES = {STATUS_OK: "evaluated",
                STATUS_NONPHYSICAL: "not evaluated: a mass, stiffness, damping or contact value breaks the "
                                    "config's rules",
                STATUS_UNSUPPORTED: "not evaluated: the stiffness matrix is singular (a body is unsupported)"}


@dataclasses.dataclass(frozen=True)
class Rule:
    """A value of the network (``expr`` of the parameters) that must be > 0 (``strict``) or ≥ 0."""

    label: str
    expr: Expr
    kind: str
    strict: bool

    def holds(self, value):
        return value > 0 if self.strict else value >= 0

    def expected(self) -> str:
        what = self.kind.replace("_", " ")
        return f"a positive {what}" if self.strict else f"a non-negative {what}"


def rules(model: Model) -> tuple[Rule, ...]:
    """The config's physical rules on ``model``'s bodies, elements and contacts, as :class:`Rule`."""
    net = model.network
    out = []

    def add(label, expr, kind, strict=None):
        if expr is None:
            return
        if strict is None:  # the kinds check_value constrains
            if kind in POSITIVE_KINDS:
                strict = True
            elif kind in NON_NEGATIVE_KINDS:
                strict = False
            else:
                return
        out.append(Rule(label, expr, kind, strict))

    for body in net.bodies:
        add(f"the mass of body '{body.name}'", body.mass, "mass")
        for rot, expr in body.inertia:
            add(f"the {rot} inertia of body '{body.name}'", expr, "inertia")
    for e in net.elements:
        kinds = ROT_KIND if e.direction in ROTATIONS else TRANS_KIND
        for field, expr in e.values.items():
            series_c = e.kind == "series" and field == "c"  # its internal node needs c > 0 (as the config says)
            add(f"{field} of element '{e.name}'", expr, kinds[field], True if series_c else None)
        if e.air is not None:  # area, volumes, polytropic index and load > 0; resistance, inertance >= 0
            from ..config import AIR_SPRING_KEYS

            for field, expr in e.air.values.items():
                strict = field in ("area", "bag_volume", "reservoir_volume", "polytropic", "load")
                add(f"{field} of air spring '{e.name}'", expr, AIR_SPRING_KEYS[field], True if strict else None)
    for c in net.contacts:
        for field, expr in c.values.items():
            add(f"{field} of contact '{c.name}'", expr, CONTACT_KINDS.get(field, "speed"), True)
    return tuple(out)


def violation(model: Model, params, names=None) -> tuple[Rule, float] | None:
    """The first rule ``params`` (a full parameter dict) breaks, with the value, or None.

    ``names``: only the rules whose value depends on one of these parameters.
    """
    for rule in rules(model):
        if names is not None and not set(rule.expr.names) & set(names):
            continue
        value = float(rule.expr(params))
        if not rule.holds(value):
            return rule, value
    return None


def check_axis(model: Model, name: str, lo: float, hi: float, path: str) -> None:
    """Refuse a study axis whose bound breaks a physical rule, the other parameters at the config's values.

    The parameter's own kind is checked first (:func:`trackopt.schema.check_value`, as the config does; a
    parameter marked positive, such as a creep coefficient or the speed, must be > 0), then every value of
    the network that depends on it. Raises ConfigError at ``path.min`` / ``path.max``.
    """
    spec = model.specs[name]
    members = spec.members or (name,)
    for key, bound in (("min", lo), ("max", hi)):
        where = f"{path}.{key}"
        check_value(bound, spec.kind, where)
        if spec.positive and not bound > 0:
            raise ConfigError(where, f"expected a positive {spec.kind.replace('_', ' ')}, got {bound:g}")
        bad = violation(model, model.parameters({name: bound}), members)
        if bad is not None:
            rule, value = bad
            raise ConfigError(where, f"{bound:g} makes {rule.label} {value:g}; expected {rule.expected()}")


def _supported_at_defaults(model: Model) -> bool:
    try:
        model.check_supported()
    except ConfigError:
        return False
    return True


def status_fn(model: Model, parameters, speed_m_s: float | None = None):
    """``status(x)``: the status code (float64 scalar) of the design ``x`` (values of ``parameters``, SI).

    Pure and vmap-able. The singular-stiffness test is :meth:`~trackopt.model.Model.check_supported`'s
    (an eigenvalue of the symmetric part of K below 1e-9 of its largest diagonal entry); it applies only
    when the config's own values pass it (a config with ``allow_rigid_modes: true`` and a free body keeps it).
    """
    names = tuple(parameters)
    checks = rules(model)
    net = model.network
    sc = model.scenario
    v = (sc.speed_nominal_m_s if sc is not None else None) if speed_m_s is None else float(speed_m_s)
    support = _supported_at_defaults(model) and model.n_dof > 0

    def status(x):
        x = jnp.asarray(x, float)
        p = model.parameters({n: x[j] for j, n in enumerate(names)})
        p = with_speed(net, p, v) if v is not None else p
        ok = jnp.array(True)
        for rule in checks:
            ok = ok & rule.holds(jnp.asarray(rule.expr(p), float))
        code = jnp.where(ok, float(STATUS_OK), float(STATUS_NONPHYSICAL))
        if support:
            K = model.matrices(p).K
            w = jnp.linalg.eigvalsh(0.5 * (K + K.T))
            scale = jnp.maximum(jnp.max(jnp.abs(jnp.diag(K))), 1e-300)
            free = jnp.any(jnp.abs(w) <= 1e-9 * scale)
            code = jnp.where((code == STATUS_OK) & free, float(STATUS_UNSUPPORTED), code)
        return code

    return status
