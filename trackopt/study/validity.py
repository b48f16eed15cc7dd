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

import jax.numpy as jnp

from ..assembly import with_speed
from ..errors import ConfigError
from ..model import Model
from ..rules import Rule, check_range, rules, violation

__all__ = ["STATUS_OK", "STATUS_NONPHYSICAL", "STATUS_UNSUPPORTED", "STATUS_CODES", "Rule", "rules", "violation",
           "check_axis", "status_fn"]

STATUS_OK, STATUS_NONPHYSICAL, STATUS_UNSUPPORTED = 0, 1, 2
#: What each value of the ``status`` column means (also written to study.json).
STATUS_CODES = {STATUS_OK: "evaluated",
                STATUS_NONPHYSICAL: "not evaluated: a mass, stiffness, damping or contact value breaks the "
                                    "config's rules",
                STATUS_UNSUPPORTED: "not evaluated: the stiffness matrix is singular (a body is unsupported)"}


def check_axis(model: Model, name: str, lo: float, hi: float, path: str) -> None:
    """Refuse a study axis whose bound breaks a physical rule, the other parameters at the config's values
    (:func:`trackopt.rules.check_range`). Raises ConfigError at ``path.min`` / ``path.max``."""
    check_range(model, name, lo, hi, path)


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
