"""Units at the edges: quantities written as plain SI numbers or strings with units ("40 t", "1500 kN/m").

pint parses and dimension-checks them; everything inside trackopt is SI floats.
"""

from __future__ import annotations

import functools
import math

from .errors import ConfigError

__all__ = ['KINDS', 'registry', 'parse_quantity', 'format_quantity', 'si_unit']

#: Physical kinds of quantity a config field can hold: (description, SI unit shown in messages).
KINDS: dict[str, tuple[str, str]] = {
    "mass": ("a mass", "kg"),
    "inertia": ("a moment of inertia", "kg*m^2"),
    "length": ("a length", "m"),
    "stiffness": ("a stiffness", "N/m"),
    "rotational_stiffness": ("a rotational stiffness", "N*m/rad"),
    "damping": ("a damping rate", "N*s/m"),
    "rotational_damping": ("a rotational damping rate", "N*m*s/rad"),
    "inertance": ("an inertance", "kg"),
    "rotational_inertance": ("a rotational inertance", "kg*m^2"),
    "speed": ("a speed", "m/s"),
    "frequency": ("a frequency", "Hz"),
    "angular_frequency": ("an angular frequency", "rad/s"),
    "time": ("a time", "s"),
    "force": ("a force", "N"),
    "dimensionless": ("a dimensionless number", ""),
    "acceleration": ("an acceleration", "m/s^2"),
}


@functools.lru_cache(maxsize=1)
def registry():
    """The shared pint UnitRegistry (created on first use)."""
    import pint

    return pint.UnitRegistry()


def _dimensionality(kind: str):
    ureg = registry()
    unit = KINDS[kind][1] or "dimensionless"
    return ureg.Quantity(1.0, unit).dimensionality


def parse_quantity(value, kind: str, path: str = "") -> float:
    """Convert ``value`` (a number in SI, or a string with units) to an SI float of the given ``kind``.

    Parameters
    ----------
    value : int | float | str
        ``1.5e6`` (SI), ``"1500 kN/m"``, ``"40 t"``, ``"120 km/h"``.
    kind : str
        One of :data:`KINDS` (``"stiffness"``, ``"mass"``, ...).
    path : str
        Where the value sits in the config, for the error message.

    Returns
    -------
    float
        The value in SI units.

    Raises
    ------
    ConfigError
        ``path: expected a stiffness (N/m), got '40 t'``.

    Examples
    --------
    >>> parse_quantity("1500 kN/m", "stiffness")
    1500000.0
    """
    desc, unit = KINDS[kind]
    expected = f"expected {desc}" + (f" ({unit})" if unit else "")
    if isinstance(value, bool):
        raise ConfigError(path, f"{expected}, got {value!r}")
    if isinstance(value, (int, float)):
        x = float(value)
    elif isinstance(value, str):
        import pint

        ureg = registry()
        try:
            q = ureg.Quantity(value.strip())
        except (pint.errors.PintError, ValueError, TypeError, AttributeError, SyntaxError, AssertionError):
            raise ConfigError(path, f"{expected}, got {value!r}") from None
        if not isinstance(q, ureg.Quantity):  # a bare number string such as "12"
            x = float(q)
        else:
            if q.dimensionality != _dimensionality(kind):
                raise ConfigError(path, f"{expected}, got {value!r}") from None
            x = float(q.to(unit or "dimensionless").magnitude)
    else:
        raise ConfigError(path, f"{expected}, got {value!r}")
    if not math.isfinite(x):
        raise ConfigError(path, f"{expected}, got {value!r}")
    return x


def format_quantity(value: float, kind: str, digits: int = 4) -> str:
    """An SI value shown with a convenient unit, e.g. ``1.5e6, "stiffness"`` → ``"1500 kN/m"``."""
    display = {
        "mass": [(1e3, "t"), (1.0, "kg")],
        "stiffness": [(1e6, "MN/m"), (1e3, "kN/m"), (1.0, "N/m")],
        "damping": [(1e3, "kN*s/m"), (1.0, "N*s/m")],
        "speed": [(1 / 3.6, "km/h")],
        "force": [(1e6, "MN"), (1e3, "kN"), (1.0, "N")],
        "rotational_stiffness": [(1e6, "MN*m/rad"), (1e3, "kN*m/rad"), (1.0, "N*m/rad")],
        "rotational_damping": [(1e3, "kN*m*s/rad"), (1.0, "N*m*s/rad")],
    }.get(kind)
    if display is None:
        unit = KINDS[kind][1]
        return f"{value:.{digits}g} {unit}".strip()
    for scale, unit in display:
        if abs(value) >= scale or scale == display[-1][0]:
            return f"{value / scale:.{digits}g} {unit}"
    return f"{value:.{digits}g}"  # pragma: no cover


def si_unit(kind: str) -> str:
    """The SI unit of a parameter kind as shown in tables and column names (``"-"`` when dimensionless)."""
    return KINDS[kind][1] or "-"
