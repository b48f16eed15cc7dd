"""Parameter expressions: a constant plus a linear combination of named parameters.

Every number of a :class:`~trackopt.network.Network` (a mass, a stiffness, a point's coordinate) is an
:class:`Expr` of the parameter names, so ``l_c - l_b`` or ``-2*l_b`` in a config stays differentiable in
the parameters it names. :func:`parse_expr` reads the config's text form, :func:`param` and
:func:`as_expr` build them in Python.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Mapping

__all__ = ["Expr", "param", "as_expr", "parse_expr"]

_IDENT = r"[A-Za-z_][A-Za-z0-9_.]*"
_NUMBER = r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_TERM = rf"(?:(?:{_NUMBER})\s*\*\s*)?(?:{_IDENT})|(?:{_NUMBER})"
_EXPR_RE = re.compile(rf"^\s*[+-]?\s*(?:{_TERM})(?:\s*[+-]\s*(?:{_TERM}))*\s*$")
_TOKEN_RE = re.compile(rf"([+-])?\s*(?:({_NUMBER})\s*\*\s*)?({_IDENT})|([+-])?\s*({_NUMBER})")


@dataclasses.dataclass(frozen=True)
class Expr:
    """A value that is a constant plus a linear combination of named parameters (SI units).

    ``Expr(const=0.0, terms=(("l_c", 1.0), ("l_b", -1.0)))`` is ``l_c - l_b``.
    """

    const: float = 0.0
    terms: tuple[tuple[str, float], ...] = ()

    def __call__(self, params: Mapping[str, object]):
        value = self.const
        for name, coef in self.terms:
            value = value + coef * params[name]
        return value

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.terms)

    @property
    def is_constant(self) -> bool:
        return not self.terms

    def __neg__(self) -> "Expr":
        return Expr(-self.const, tuple((n, -c) for n, c in self.terms))

    def __add__(self, other: "Expr") -> "Expr":
        other = as_expr(other)
        return Expr(self.const + other.const, self.terms + other.terms)

    def __str__(self) -> str:
        parts = [f"{c:+g}*{n}" if c not in (1.0, -1.0) else f"{'+' if c > 0 else '-'}{n}" for n, c in self.terms]
        if self.const or not parts:
            parts.append(f"{self.const:+g}")
        return " ".join(parts).lstrip("+")


def param(name: str) -> Expr:
    """The parameter ``name`` as an :class:`Expr`."""
    return Expr(0.0, ((name, 1.0),))


def as_expr(value) -> Expr:
    """A number, parameter name or :class:`Expr` as an :class:`Expr` (strings are parameter names)."""
    if isinstance(value, Expr):
        return value
    if isinstance(value, str):
        return param(value)
    return Expr(float(value))


def parse_expr(text: str) -> Expr | None:
    """Parse ``"l_c + l_b"``, ``"-2*l_b"``, ``"k_p"`` or ``"1.5"``; ``None`` if the text is not of that form."""
    if not _EXPR_RE.match(text):
        return None
    const, terms = 0.0, []
    for sign, coef, name, csign, number in _TOKEN_RE.findall(text):
        if name:
            c = float(coef) if coef else 1.0
            terms.append((name, -c if sign == "-" else c))
        else:
            const += -float(number) if csign == "-" else float(number)
    return Expr(const, tuple(terms))
