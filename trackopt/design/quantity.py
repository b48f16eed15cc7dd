"""The one protocol of what a design problem evaluates: a quantity of one load case, and a bound on it.

An objective term (:class:`~trackopt.design.objectives.Term`) and a constraint (:class:`Constraint`) are
both *quantities*: objects that declare, as attributes, everything the problem needs to know about them,
and compute their value from the load case's shared solves (:class:`~trackopt.design.case.Case`):

* ``needs`` — the shared solves they read (:data:`trackopt.design.case.NEEDS`);
* ``unit`` and ``labels`` (a term has one ``label``) — for reports;
* ``frf`` — an :class:`FrfRequest` (the outputs, speeds or own frequency points at which the shared track
  FRF solve must serve them) or None;
* ``static_references`` — the load cases whose static deflection they read at the design being evaluated
  (None for the first case; e.g. a travel envelope's sag from the tare case);
* ``driven_by_the_band`` — whether an undamped mode in the frequency grid makes them unbounded (an
  integral or a peak of the response over the band);
* ``value(case)`` — their value(s), a pure JAX function of the case.

A constraint also says which elements' and bodies' static deflections it limits (``limited_elements``,
``limited_bodies``): the report shows those.

A constraint adds a bound (OpenMDAO's idea): ``bound`` ``"upper"`` (``value <= limit``, ``g = value/limit −
1``), ``"lower"`` (``value >= limit``, ``g = 1 − value/limit``), ``"equals"`` (``value = limit`` within the
relative tolerance ``equals_rtol``, ``g = |value/limit − 1| − equals_rtol``) or ``"upper_absolute"`` (``g =
value − limit``), per entry where ``bounds`` says so, and a ``reference``: ``"limit"`` (its ``limit``, in its
unit) or ``"baseline"`` (an upper bound of ``limit`` times the baseline design's value in the same load case,
e.g. a cap of 1.1 × the baseline's transmissibility peak). ``load_cases`` names the cases it applies in,
``variants`` the variants of the vehicle (a design's ``variants``; default every one: a robust constraint).
The problem computes ``g`` (≤ 0 when satisfied) from these declarations alone, so a new constraint type,
whatever it reads across load cases, is one class and needs no edit elsewhere; a type whose ``g`` is not a
bound on a value (a log-distance to a band) overrides :meth:`Constraint.evaluate`.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar, Protocol, runtime_checkable

import jax.numpy as jnp

from ..outputs import OutputSet

__all__ = ["FrfRequest", "Quantity", "Constraint", "UPPER", "LOWER", "EQUALS", "UPPER_ABSOLUTE", "BOUNDS",
           "RELATIVE_TO", "EQUALS_RTOL"]

#: The bounds a constraint entry can have (see the module docstring).
UPPER, LOWER, EQUALS, UPPER_ABSOLUTE = "upper", "lower", "equals", "upper_absolute"
BOUNDS = (UPPER, LOWER, EQUALS, UPPER_ABSOLUTE)
#: The default relative tolerance of an ``equals`` bound: a target met to 0.1 % (a spring rate or a
#: frequency is not built or measured closer).
EQUALS_RTOL = 1e-3
#: What a constraint's limit is relative to.
RELATIVE_TO = ("limit", "baseline")


@dataclasses.dataclass(frozen=True)
class FrfRequest:
    """What a quantity needs of the one shared track-FRF solve of a load case: the FRF of ``outs`` on the
    problem's frequency grid at each of ``speeds`` (m/s), or, with ``points``, at its own ``(ω, Ω)``
    points (rad/s, rad/m; a periodic feature's harmonics over a speed band)."""

    outs: OutputSet
    speeds: tuple = ()
    points: tuple | None = None

    @property
    def key(self):
        """The key of its own points in the shared solve (:meth:`trackopt.design.case.Case.frf_points`)."""
        return (self.points, self.outs.outputs)


@runtime_checkable
class Quantity(Protocol):
    """What the problem reads of an objective term or a constraint (see the module docstring)."""

    needs: frozenset
    unit: str

    @property
    def frf(self) -> FrfRequest | None: ...

    @property
    def static_references(self) -> tuple: ...

    @property
    def driven_by_the_band(self) -> bool: ...

    def value(self, case): ...


@dataclasses.dataclass(frozen=True)
class Constraint:
    """Base of the constraint types: a quantity (``value(case)`` of one entry per label) and a bound.

    Subclasses are frozen dataclasses registered with :func:`~trackopt.design.constraints.register_constraint`;
    they declare ``type``, ``keys``, ``needs`` and ``unit`` as class variables, ``labels`` and ``limit`` as
    fields (``limit``: a number, or one per entry), and ``bound``/``bounds`` and ``relative_to`` where they
    differ from an upper bound on a limit. They build themselves from the config with
    ``from_config(model, raw, path)``. ``load_cases`` and ``variants`` (every type takes them) are the cases
    and the variants of the vehicle the constraint applies in, None for all.
    """

    type: ClassVar[str] = ""
    keys: ClassVar[tuple] = ("type",)
    needs: ClassVar[frozenset] = frozenset()
    unit: ClassVar[str] = "-"
    #: ``"upper"``, ``"lower"``, ``"equals"`` or ``"upper_absolute"`` (all entries; see :attr:`bounds`).
    bound: ClassVar[str] = UPPER
    #: The relative tolerance of an ``"equals"`` bound.
    equals_rtol: ClassVar[float] = EQUALS_RTOL
    #: ``"limit"``: the limit is :attr:`limit`; ``"baseline"``: :attr:`limit` times the baseline's value (a
    #: cap relative to the design the optimisation starts from).
    relative_to: ClassVar[str] = "limit"
    load_cases: tuple | None = dataclasses.field(default=None, kw_only=True)
    #: The variants of the vehicle it must hold on (``"nominal"``: the config's own; None: every variant).
    variants: tuple | None = dataclasses.field(default=None, kw_only=True)

    @property
    def bounds(self) -> tuple:
        """The bound of each entry (default :attr:`bound` for all)."""
        return (self.bound,) * len(self.labels)

    @property
    def limits(self):
        """The limit of each entry (the field ``limit``, broadcast; for a ``baseline`` reference the ratio)."""
        return self.limit

    @property
    def frf(self) -> FrfRequest | None:
        return None

    @property
    def static_references(self) -> tuple:
        return ()

    @property
    def driven_by_the_band(self) -> bool:
        request = self.frf
        return request is not None and request.points is None

    @property
    def limited_elements(self) -> tuple:
        """Elements whose static deflection the constraint limits (the report shows theirs)."""
        return ()

    @property
    def limited_bodies(self) -> tuple:
        """Bodies whose static settlement the constraint limits (a rail under the vehicle)."""
        return ()

    def value(self, case):
        raise NotImplementedError(f"{type(self).__name__}.value")

    def evaluate(self, case):
        """``(g, value, limit)``, one entry per label: ``g`` from the value and the bound (≤ 0 when
        satisfied). For a ``baseline`` reference ``g`` is filled in by the problem, which knows the
        baseline's values; the limit returned is then the ratio."""
        value = jnp.atleast_1d(self.value(case))
        limit = jnp.broadcast_to(jnp.asarray(self.limits, float), value.shape)
        if self.relative_to == "baseline":
            if any(k != UPPER for k in self.bounds):
                raise ValueError(f"{type(self).__name__}: a limit relative to the baseline is an upper bound")
            return value, value, limit
        kinds = self.bounds
        if all(k == kinds[0] for k in kinds):
            return _g(kinds[0], value, limit, self.equals_rtol), value, limit
        g = jnp.stack([_g(k, value[i], limit[i], self.equals_rtol) for i, k in enumerate(kinds)])
        return g, value, limit


def _g(kind: str, value, limit, tolerance: float):
    if kind == UPPER:
        return value / limit - 1.0
    if kind == LOWER:
        return 1.0 - value / limit
    if kind == EQUALS:
        return jnp.abs(value / limit - 1.0) - tolerance
    if kind == UPPER_ABSOLUTE:
        return value - limit
    raise ValueError(f"bound must be one of {', '.join(BOUNDS)}, got {kind!r}")
