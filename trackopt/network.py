"""The linear mechanical network: rigid bodies, points, suspension elements and track inputs.

This is the seed paper's "linear mechanical network" generalised to any vehicle. A :class:`Network` is a
static description (names, topology, and which parameter each number comes from); :func:`assemble`
turns it into a pure JAX function ``matrices(params) -> Matrices`` that is jit-, vmap- and grad-able in the
parameter pytree ``params`` (a flat ``dict`` of name -> float, SI units).

Kinematics and sign conventions (right-handed, small angles)
------------------------------------------------------------
Body axes: x forward (direction of travel), y to the left, z up. Body DOFs are chosen from
``x, y, z`` (translations of the centre of mass, m) and ``roll, pitch, yaw`` (rotations about x, y, z,
rad). A point at (x, y, h) relative to the centre of mass moves by u = t + ω × r:

    u_x = x_cm + h·pitch − y·yaw
    u_y = y_cm − h·roll + x·yaw
    u_z = z_cm + y·roll − x·pitch

so positive pitch lowers the front (nose down) and positive roll lifts the left side.

Equations of motion
-------------------
With q the DOFs and u the m prescribed track displacements (one per wheel / input),

    M q'' + C q' + K q = M_u u'' + C_u u' + K_u u.

Every element is a set of branches between two ends A and B along a direction d; its deformation is
δ = G q + H u (positive when A moves along +d relative to B). An end is a point on a body, the ground, a
track input, or a point on a body that also carries a track input (``at(body, input=...)``: a roughness
between a wheel and a moving rail, so both G and H are non-zero). A parallel branch with stiffness k, damping c
and inertance b contributes K += k GᵀG, C += c GᵀG, M += b GᵀG, K_u −= k GᵀH, C_u −= c GᵀH,
M_u −= b GᵀH. A spring in series with a damper (a damper on rubber mounts) adds a massless internal node
s, a DOF of its own placed after all body DOFs: the spring acts between A and s, the damper between s and
B. Massless DOFs have zero rows in M and are first-order states; ``n_massless`` counts them.

Wheel–rail contact (linear creep, REFERENCES §6)
------------------------------------------------
A :class:`WheelRailContact` on a body with the ``y`` and ``yaw`` DOFs (a wheelset) adds Kalker's linear
creep forces at forward speed V (the parameter :data:`SPEED_PARAM`, m/s) for conicity λ, rolling radius
r₀, half distance between the contact points b and creep coefficients f₁₁ (longitudinal), f₂₂
(lateral). Lateral creepage is ẏ/V − ψ and longitudinal creepage ±(bψ̇/V + λy/r₀), so

    F_y = −2f₂₂ (ẏ/V − ψ),     M_z = −2f₁₁ b (b ψ̇/V + λ y/r₀),

i.e. C += diag(2f₂₂/V, 2f₁₁b²/V) and the *non-symmetric* K[y, ψ] += −2f₂₂, K[ψ, y] += 2f₁₁bλ/r₀.
Spin creep and the gravitational stiffness are left out. Models without contacts never need V.

A contact may name a lateral track input (``input``, a :class:`TrackInput` with direction ``y``: the
track's alignment y_t under that wheelset). The rails stand still, so the lateral creepage stays
ẏ/V − ψ (the slip of the wheel over the rail, (ẏ − Vψ)/V, to first order in the rail's angle y_t′); the
rolling-radius difference follows the wheelset's offset from the rail, λ(y − y_t)/r₀, which adds
K_u[ψ, t] += 2f₁₁bλ/r₀. A wheelset rolling slowly along a long alignment wave then steers with it:
y → y_t, ψ → y_t′.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from typing import Mapping, NamedTuple

import jax.numpy as jnp
import numpy as np

from ._compile.staging import fast_jit
from .airspring import P_ATM, air_spring_coefficients
from .flexible import free_free_beta, mode_shape

__all__ = [
    'TRANS_KIND',
    'ROT_KIND',
    'CONTACT_KINDS',
    'AIR_SPRING_KEYS',
    'DOFS',
    'TRANSLATIONS',
    'ROTATIONS',
    'DIRECTIONS',
    'SPEED_PARAM',
    'DOF_WORDS',
    'Expr',
    'param',
    'as_expr',
    'parse_expr',
    'Body',
    'Bending',
    'MAX_BENDING_MODES',
    'TrackInput',
    'End',
    'GROUND',
    'at',
    'track',
    'Element',
    'spring_damper',
    'series_spring_damper',
    'AirSpring',
    'air_spring',
    'WheelRailContact',
    'wheelset_contact',
    'gravity_load',
    'body_load',
    'with_speed',
    'Matrices',
    'Network',
    'Branch',
    'branches',
    'end_rows',
    'kinematics',
    'assemble',
    'compiled_assembly',
    'wheel_positions',
    'network_of',
    'matrices_of',
]

DOFS = ("x", "y", "z", "roll", "pitch", "yaw")
TRANSLATIONS = ("x", "y", "z")
ROTATIONS = ("roll", "pitch", "yaw")
DIRECTIONS = DOFS
#: Name of the forward-speed parameter (m/s) that wheel–rail contacts read from the parameter dict.
SPEED_PARAM = "speed"
#: Words for each DOF, used to describe mode shapes ("car body bounce").
DOF_WORDS = {"x": "longitudinal", "y": "lateral", "z": "bounce", "roll": "roll", "pitch": "pitch", "yaw": "yaw",
             "bend1": "1st vertical bending", "bend2": "2nd vertical bending", "bend3": "3rd vertical bending",
             "lbend1": "1st lateral bending", "lbend2": "2nd lateral bending", "lbend3": "3rd lateral bending"}
#: The physical kind of each value of an element (``k``, ``c``, ``b``) along a translation or a rotation.
TRANS_KIND = {"k": "stiffness", "c": "damping", "b": "inertance"}
ROT_KIND = {"k": "rotational_stiffness", "c": "rotational_damping", "b": "rotational_inertance"}
#: The values of a wheel–rail contact, with their kinds (:class:`WheelRailContact`).
CONTACT_KINDS = {"f11": "force", "f22": "force", "conicity": "dimensionless", "r0": "length", "b": "length"}
#: An air spring's values (:class:`AirSpring`, :mod:`trackopt.airspring`), with their kinds; inertance optional.
AIR_SPRING_KEYS = {"area": "area", "area_slope": "length", "bag_volume": "volume", "reservoir_volume": "volume",
                   "resistance": "flow_resistance", "inertance": "flow_inertance", "polytropic": "dimensionless",
                   "load": "force"}
#: At most this many vertical bending modes per flexible body.
MAX_BENDING_MODES = 3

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


@dataclasses.dataclass(frozen=True)
class Body:
    """A rigid body with a chosen set of DOFs.

    Attributes
    ----------
    name : str
        Identifier (``"car"``); DOFs are named ``"car.z"``, ``"car.pitch"``.
    dofs : tuple of str
        Subset of :data:`DOFS`, in the order they appear in q.
    mass : Expr
        kg.
    inertia : dict
        ``{"roll": Ixx, "pitch": Iyy, "yaw": Izz}`` about the centre of mass, kg·m²; needed for the
        rotations the body has.
    label : str
        Human name used in reports (``"car body"``).
    """

    name: str
    dofs: tuple[str, ...]
    mass: Expr
    inertia: tuple[tuple[str, Expr], ...] = ()
    label: str = ""
    #: Bending modes (a flexible body): a :class:`Bending`, a tuple of them (vertical and lateral), or None
    #: for a rigid body.
    bending: "Bending | tuple | None" = None

    def inertia_of(self, dof: str) -> Expr:
        return dict(self.inertia)[dof]

    @property
    def bendings(self) -> tuple:
        """The body's :class:`Bending` s (empty for a rigid body)."""
        if self.bending is None:
            return ()
        return self.bending if isinstance(self.bending, tuple) else (self.bending,)

    @property
    def all_dofs(self) -> tuple[str, ...]:
        """The rigid DOFs, then the bending coordinates ``bend1`` … (vertical), ``lbend1`` … (lateral)."""
        return self.dofs + tuple(name for bend in self.bendings for name in bend.dof_names)


@dataclasses.dataclass(frozen=True)
class Bending:
    """Bending of a body as a free–free uniform beam (:mod:`trackopt.flexible`), vertical (``direction``
    ``"z"``, as written below) or lateral (``"y"``: the point's lateral motion y + x·yaw − z·roll gains
    Σ φ_k(x) η_k; a lateral bending has its own frequency, e.g. 12–15 Hz for a coach).

    The body's point at x (m from its centre, forward) moves vertically by z − x·pitch (+ y·roll) +
    Σ φ_k(x) η_k, φ_k the free–free shapes normalised to a mean square of one over the length, so each
    bending coordinate η_k (m, the mean-square deflection) has the body's mass as its modal mass, a modal
    stiffness m ω_k² and a modal damper 2ζ m ω_k, ω_k = 2π f₁ (β_k/β₁)² (the uniform beam's frequency
    ratios). The shapes are orthogonal to the rigid bounce and pitch, so the mass matrix stays diagonal.

    Attributes
    ----------
    length : Expr
        Body length L, m (the pivots and any output point lie within ±L/2).
    frequency : Expr
        First bending frequency f₁ of the free body, Hz.
    damping : Expr
        Modal damping ratio ζ of every bending mode.
    modes : int
        How many modes (1 … :data:`MAX_BENDING_MODES`).
    """

    length: Expr
    frequency: Expr
    damping: Expr
    modes: int = 1
    #: Imported modes (:class:`trackopt.flexible.ModalData`) instead of the uniform beam: then ``modes`` is
    #: their number, their modal masses, damping and shapes are the data's, and ``frequency`` scales all
    #: of them (f_k = f₁ · f_k,data / f₁,data: the body's stiffness as a design variable); ``length`` and
    #: ``damping`` are not used.
    data: "object | None" = None
    #: ``"z"`` (vertical bending, coordinates ``bend1`` …) or ``"y"`` (lateral, ``lbend1`` …).
    direction: str = "z"

    @property
    def dof_names(self) -> tuple:
        prefix = "bend" if self.direction == "z" else "lbend"
        return tuple(f"{prefix}{k}" for k in range(1, self.n_modes + 1))

    @property
    def n_modes(self) -> int:
        return self.modes if self.data is None else self.data.n_modes

    def omega(self, k: int, params):
        """ω_k, rad/s."""
        f1 = self.frequency(params)
        if self.data is None:
            return 2.0 * jnp.pi * f1 * (free_free_beta(k) / free_free_beta(1)) ** 2
        return 2.0 * jnp.pi * f1 * (self.data.frequencies_hz[k - 1] / self.data.frequencies_hz[0])

    def modal_mass(self, k: int, body_mass):
        return body_mass if self.data is None else self.data.modal_masses_kg[k - 1]

    def zeta(self, k: int, params):
        return self.damping(params) if self.data is None else self.data.damping[k - 1]

    def shape(self, k: int, x, params):
        """φ_k at x (m from the centre)."""
        if self.data is None:
            return mode_shape(k, x, self.length(params))
        return self.data.shape(k, x)

    @property
    def exprs(self) -> tuple:
        """The Exprs the bending depends on."""
        return (self.frequency,) if self.data is not None else (self.length, self.frequency, self.damping)


@dataclasses.dataclass(frozen=True)
class TrackInput:
    """A prescribed track displacement (one wheel's vertical irregularity, by default).

    Attributes
    ----------
    name : str
    x : Expr
        Longitudinal position of the wheel relative to the vehicle reference, m (positive forward). At
        speed V a profile z_r(s) reaches it as u(t) = z_r(V t + x).
    direction : str
        The direction the input displaces (``"z"``: vertical irregularity; ``"y"``: alignment).
    label : str
    """

    name: str
    x: Expr = Expr(0.0)
    direction: str = "z"
    label: str = ""


@dataclasses.dataclass(frozen=True)
class End:
    """One end of an element: a point on a body, the ground, a track input, or an internal node."""

    kind: str  # "body" | "ground" | "input" | "node"
    name: str = ""
    x: Expr = Expr(0.0)
    y: Expr = Expr(0.0)
    z: Expr = Expr(0.0)
    #: For a body end: a track input whose displacement is added to the point's (an irregularity that lies
    #: between two moving bodies, e.g. the roughness on the rail head under a wheel: δ = G q + H u with
    #: both non-zero). Empty: none.
    input: str = ""

    def __str__(self) -> str:
        if self.kind == "body" and self.input:
            return f"{self.name} + {self.input}"
        return {"ground": "ground", "node": f"node {self.name}"}.get(self.kind, self.name)

    def carries(self, input_name: str) -> bool:
        """Whether this end moves with the track input ``input_name`` (an input end, or a body end on it)."""
        return (self.kind == "input" and self.name == input_name) or (self.kind == "body"
                                                                       and self.input == input_name)


GROUND = End("ground")


def at(body: str, x=0.0, y=0.0, z=0.0, input: str = "") -> End:
    """A point on ``body`` at (x, y, z) from its centre of mass (numbers, parameter names or Exprs), m.

    ``input`` names a track input that displaces this end on top of the body's motion: the wheel–rail
    contact spring ``spring_damper("contact", at("wheelset"), at("rail", input="wheel_1"), k=...)`` then
    deforms by z_wheelset − (z_rail + r), r the roughness on the rail head under that wheel."""
    return End("body", body, as_expr(x), as_expr(y), as_expr(z), input)


def track(name: str) -> End:
    """The track input ``name`` as an element end."""
    return End("input", name)


@dataclasses.dataclass(frozen=True)
class Element:
    """A suspension element between ends ``a`` and ``b`` acting along ``direction``.

    ``kind="parallel"``: stiffness k (N/m), viscous damping c (N·s/m) and inertance b (kg) side by side
    (network operator Z(s) = k + c s + b s²); any of them may be None. ``kind="series"``: stiffness k in
    series with damping c (a damper on rubber mounts); adds one massless internal DOF. ``kind="air"``: an
    air spring (``air``, :class:`AirSpring`); adds one internal DOF, massive when it has pipe inertance. For rotational
    directions (roll, pitch, yaw) the units are N·m/rad, N·m·s/rad and kg·m², the points do not matter
    and the element acts between the two bodies' rotations.
    """

    name: str
    a: End
    b: End
    kind: str = "parallel"
    direction: str = "z"
    k: Expr | None = None
    c: Expr | None = None
    b_inertance: Expr | None = None
    label: str = ""
    air: "AirSpring | None" = None

    @property
    def values(self) -> dict[str, Expr]:
        out = {"k": self.k, "c": self.c, "b": self.b_inertance}
        return {f: v for f, v in out.items() if v is not None}

    @property
    def massless_node(self) -> bool:
        """Whether the element adds a massless internal node (series; air spring without pipe inertance)."""
        return self.kind == "series" or (self.kind == "air" and self.air.inertance is None)

    @property
    def massive_node(self) -> bool:
        """Whether the element adds an internal node with mass (an air spring's pipe gas)."""
        return self.kind == "air" and self.air.inertance is not None


@dataclasses.dataclass(frozen=True)
class AirSpring:
    """The physical parameters of an air spring (:mod:`trackopt.airspring`), each an Expr (SI).

    ``area`` A_e (m²), ``area_slope`` dA_e/dz (m), ``bag_volume`` and ``reservoir_volume`` (m³),
    ``resistance`` R of the orifice (Pa·s/m³), ``inertance`` I of the pipe (kg/m⁴, None for none),
    ``polytropic`` n, ``load`` W (N): the static load the spring carries, which sets its pressure (with
    levelling the volumes do not change between load cases). Between its ends: the effective-area spring
    k_a; the bag spring k_b to an internal node; from the node the reservoir spring k_r, the orifice c
    and the pipe gas m (an inerter) to end ``b``."""

    area: Expr
    area_slope: Expr
    bag_volume: Expr
    reservoir_volume: Expr
    resistance: Expr
    inertance: Expr | None
    polytropic: Expr
    load: Expr
    p_atm: float = P_ATM

    @property
    def values(self) -> dict[str, Expr]:
        out = {"area": self.area, "area_slope": self.area_slope, "bag_volume": self.bag_volume,
               "reservoir_volume": self.reservoir_volume, "resistance": self.resistance,
               "inertance": self.inertance, "polytropic": self.polytropic, "load": self.load}
        return {f: v for f, v in out.items() if v is not None}

    def coefficients(self, params):
        """:class:`trackopt.airspring.AirSpringCoefficients` at ``params``."""
        return air_spring_coefficients(self.area(params), self.area_slope(params), self.bag_volume(params),
                                       self.reservoir_volume(params), self.resistance(params),
                                       0.0 if self.inertance is None else self.inertance(params),
                                       self.polytropic(params), self.load(params), self.p_atm)


@dataclasses.dataclass(frozen=True)
class _AirValue:
    """A branch value of an air spring: one field of its coefficients, callable on ``params`` like an Expr."""

    air: AirSpring
    field: str

    def __call__(self, params):
        return getattr(self.air.coefficients(params), self.field)


def spring_damper(name, a, b, k=None, c=None, inertance=None, direction="z", label="") -> Element:
    """A parallel spring–damper(–inerter) element; values are numbers, parameter names or Exprs."""
    wrap = lambda v: None if v is None else as_expr(v)  # noqa: E731
    return Element(name, a, b, "parallel", direction, wrap(k), wrap(c), wrap(inertance), label)


def series_spring_damper(name, a, b, k, c, direction="z", label="") -> Element:
    """A spring k in series with a damper c (the spring at end ``a``)."""
    return Element(name, a, b, "series", direction, as_expr(k), as_expr(c), None, label)


def air_spring(name, a, b, *, area, area_slope, bag_volume, reservoir_volume, resistance, polytropic, load,
               inertance=None, direction="z", label="") -> Element:
    """An air spring between ``a`` (the bag's top) and ``b``; values are numbers, parameter names or
    Exprs (see :class:`AirSpring`)."""
    air = AirSpring(as_expr(area), as_expr(area_slope), as_expr(bag_volume), as_expr(reservoir_volume),
                    as_expr(resistance), None if inertance is None else as_expr(inertance), as_expr(polytropic),
                    as_expr(load))
    return Element(name, a, b, "air", direction, label=label, air=air)


@dataclasses.dataclass(frozen=True)
class WheelRailContact:
    """Linear creep contact of a wheelset body (DOFs ``y`` and ``yaw``) with straight, rigid track.

    Attributes
    ----------
    name : str
    body : str
        The wheelset body; it must have the ``y`` and ``yaw`` DOFs.
    f11, f22 : Expr
        Kalker longitudinal and lateral creep coefficients, per wheel, N.
    conicity : Expr
        Effective conicity λ, dimensionless.
    r0 : Expr
        Nominal rolling radius, m.
    b : Expr
        Half distance between the contact points, m.
    speed : Expr
        Forward speed V, m/s (default: the parameter :data:`SPEED_PARAM`).
    label : str
    input : str
        Name of the lateral track input (alignment) under this wheelset, or "" for a perfect track.
    """

    name: str
    body: str
    f11: Expr
    f22: Expr
    conicity: Expr
    r0: Expr
    b: Expr
    speed: Expr = Expr(0.0, ((SPEED_PARAM, 1.0),))
    label: str = ""
    input: str = ""

    @property
    def values(self) -> dict[str, Expr]:
        return {"f11": self.f11, "f22": self.f22, "conicity": self.conicity, "r0": self.r0, "b": self.b,
                "speed": self.speed}

    def creep_matrices(self, params):
        """(C2, K2): the contact's 2×2 damping (N·s/m, N·m·s/rad) and stiffness in (y, yaw)."""
        f11, f22, lam, r0, b, V = (v(params) for v in self.values.values())
        C2 = jnp.array([[2.0 * f22 / V, 0.0], [0.0, 2.0 * f11 * b**2 / V]])
        K2 = jnp.array([[0.0, -2.0 * f22], [2.0 * f11 * b * lam / r0, 0.0]])
        return C2, K2

    def input_columns(self, params):
        """(c_u, k_u): the (y, yaw) columns of C_u and K_u for the track alignment under the wheelset.

        Only the rolling-radius difference λ(y − y_t)/r₀ sees the alignment; the lateral creepage
        ẏ/V − ψ does not (the rail does not move), so c_u is zero."""
        f11, f22, lam, r0, b, V = (v(params) for v in self.values.values())
        k_u = jnp.array([0.0, 2.0 * f11 * b * lam / r0])
        return jnp.zeros(2), k_u


def wheelset_contact(name, body, f11="f11", f22="f22", conicity="conicity", r0="r0", b="b",
                     speed=SPEED_PARAM, label="", input="") -> WheelRailContact:
    """A :class:`WheelRailContact` on ``body``; values are numbers, parameter names or Exprs (SI).
    ``input`` names the lateral track input (alignment) under the wheelset, if any."""
    return WheelRailContact(name, body, as_expr(f11), as_expr(f22), as_expr(conicity), as_expr(r0),
                            as_expr(b), as_expr(speed), label, input)


def gravity_load(net, params, g: float = 9.80665):
    """The generalised force of gravity on the DOFs, (n,) N: −g·mass on every body's z DOF.

    Body masses only: inerters (whose inertance also sits in M) have no weight.
    """
    f = jnp.zeros(net.n_dof)
    for body in net.bodies:
        if "z" in body.dofs:
            f = f.at[net.dof_index(f"{body.name}.z")].add(-g * body.mass(params))
    return f


def body_load(net, params, dof: str, acceleration: float):
    """The generalised force (n,) N of a uniform acceleration field on every body's ``dof`` DOF
    (``"y"``: the quasi-static lateral load of a cant deficiency): ``acceleration · mass``."""
    f = jnp.zeros(net.n_dof)
    for body in net.bodies:
        if dof in body.dofs:
            f = f.at[net.dof_index(f"{body.name}.{dof}")].add(acceleration * body.mass(params))
    return f


def with_speed(net, params, speed_m_s):
    """``params`` with the contacts' speed parameter set to ``speed_m_s`` (unchanged without contacts).

    Frequency responses and simulations at speed V call this, so that the creep forces of a lateral
    model are those at the speed the track is passed at.
    """
    if not net.contacts:
        return params
    out = dict(params)
    out[SPEED_PARAM] = speed_m_s
    return out


class Matrices(NamedTuple):
    """Matrices of M q'' + C q' + K q = M_u u'' + C_u u' + K_u u.

    M, C, K: (n, n); M_u, C_u, K_u: (n, m). The last ``n_massless`` DOFs are massless internal nodes.
    """

    M: jnp.ndarray
    C: jnp.ndarray
    K: jnp.ndarray
    M_u: jnp.ndarray
    C_u: jnp.ndarray
    K_u: jnp.ndarray


@dataclasses.dataclass(frozen=True)
class Network:
    """A linear mechanical network. See the module docstring for conventions."""

    bodies: tuple[Body, ...]
    inputs: tuple[TrackInput, ...] = ()
    elements: tuple[Element, ...] = ()
    contacts: tuple[WheelRailContact, ...] = ()

    # ----- structure (static, plain Python) -------------------------------------------------------
    @property
    def dof_names(self) -> tuple[str, ...]:
        """Names of q: body DOFs ("car.z") in body order, then massless internal nodes ("damper.node")."""
        names = [f"{b.name}.{d}" for b in self.bodies for d in b.all_dofs]
        names += [f"{e.name}.node" for e in self.elements if e.massive_node]
        names += [f"{e.name}.node" for e in self.elements if e.massless_node]
        return tuple(names)

    @property
    def n_dof(self) -> int:
        return len(self.dof_names)

    @property
    def n_massless(self) -> int:
        return sum(e.massless_node for e in self.elements)

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(i.name for i in self.inputs)

    @property
    def body_names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.bodies)

    def body(self, name: str) -> Body:
        return {b.name: b for b in self.bodies}[name]

    def element(self, name: str) -> Element:
        return {e.name: e for e in self.elements}[name]

    def dof_index(self, name: str) -> int:
        return self.dof_names.index(name)

    def parameter_names(self) -> set[str]:
        """Every parameter name the network refers to."""
        names: set[str] = set()
        for b in self.bodies:
            names.update(b.mass.names)
            for _, e in b.inertia:
                names.update(e.names)
            for bend in b.bendings:
                for e in bend.exprs:
                    names.update(e.names)
        for i in self.inputs:
            names.update(i.x.names)
        for el in self.elements:
            for end in (el.a, el.b):
                for e in (end.x, end.y, end.z):
                    names.update(e.names)
            for v in el.values.values():
                names.update(v.names)
            if el.air is not None:
                for v in el.air.values.values():
                    names.update(v.names)
        for ct in self.contacts:
            for v in ct.values.values():
                names.update(v.names)
        return names

    @property
    def has_contacts(self) -> bool:
        """Whether the network has wheel–rail contacts (its matrices then depend on the speed)."""
        return bool(self.contacts)

    def dof_label(self, dof_name: str) -> str:
        """"car body bounce" for "car.z"; "damper node" for an internal node."""
        body, _, dof = dof_name.rpartition(".")
        if dof == "node":
            return f"{body} internal node"
        b = self.body(body)
        return f"{b.label or b.name} {DOF_WORDS[dof]}"


class Branch(NamedTuple):
    """One two-terminal branch after expanding series elements: δ = g·q + h·u."""

    element: str
    a: End
    b: End
    direction: str
    k: Expr | None
    c: Expr | None
    inertance: Expr | None


def branches(net: Network) -> tuple[Branch, ...]:
    """The network's elements as parallel branches (a series element becomes spring + damper)."""
    out = []
    for e in net.elements:
        if e.kind == "series":
            node = End("node", e.name)
            out.append(Branch(e.name, e.a, node, e.direction, e.k, None, None))
            out.append(Branch(e.name, node, e.b, e.direction, None, e.c, None))
        elif e.kind == "air":  # effective area a–b, bag a–node, reservoir ∥ orifice ∥ pipe gas node–b
            node = End("node", e.name)
            v = lambda f: _AirValue(e.air, f)  # noqa: E731
            out.append(Branch(e.name, e.a, e.b, e.direction, v("k_area"), None, None))
            out.append(Branch(e.name, e.a, node, e.direction, v("k_bag"), None, None))
            out.append(Branch(e.name, node, e.b, e.direction, v("k_reservoir"), v("c_orifice"),
                              None if e.air.inertance is None else v("m_pipe")))
        else:
            out.append(Branch(e.name, e.a, e.b, e.direction, e.k, e.c, e.b_inertance))
    return tuple(out)


def _point_exprs(direction: str, end: End) -> dict[str, Expr]:
    """Coefficients of the body DOFs in the displacement of ``end`` along ``direction``, as Exprs."""
    one = Expr(1.0)
    if direction == "x":
        return {"x": one, "pitch": end.z, "yaw": -end.y}
    if direction == "y":
        return {"y": one, "roll": -end.z, "yaw": end.x}
    if direction == "z":
        return {"z": one, "roll": end.y, "pitch": -end.x}
    return {direction: one}  # rotational element: the body's rotation itself


def _point_coefficients(direction: str, end: End, params) -> dict[str, object]:
    """Coefficients of the body DOFs in the displacement of ``end`` along ``direction``."""
    return {dof: e(params) for dof, e in _point_exprs(direction, end).items()}


def end_rows(net: Network, end: End, direction: str, params):
    """(g, h): the displacement of ``end`` along ``direction`` is g·q + h·u. g: (n,), h: (m,)."""
    g = jnp.zeros(net.n_dof)
    h = jnp.zeros(len(net.inputs))
    if end.kind == "body":
        body = net.body(end.name)
        for dof, coef in _point_coefficients(direction, end, params).items():
            if dof in body.dofs:
                g = g.at[net.dof_index(f"{body.name}.{dof}")].add(coef)
        for bend in body.bendings:  # the bending shapes at the point, along the bending's direction
            if bend.direction == direction:
                for k, dof in enumerate(bend.dof_names, 1):
                    g = g.at[net.dof_index(f"{body.name}.{dof}")].add(bend.shape(k, end.x(params), params))
        if end.input:
            inp = net.inputs[net.input_names.index(end.input)]
            if inp.direction == direction:
                h = h.at[net.input_names.index(end.input)].set(1.0)
    elif end.kind == "node":
        g = g.at[net.dof_index(f"{end.name}.node")].set(1.0)
    elif end.kind == "input":
        inp = net.inputs[net.input_names.index(end.name)]
        if inp.direction == direction:
            h = h.at[net.input_names.index(end.name)].set(1.0)
    return g, h


class _AffinePlan(NamedTuple):
    """Static plan of many affine values at once: ``out = base`` with ``coef_t · p[param_t]`` added at
    ``target_t`` for every term t, p the parameters ``names`` in that order (one gather, one scatter)."""

    names: tuple
    base: np.ndarray
    target: np.ndarray
    param: np.ndarray
    coef: np.ndarray

    def __call__(self, params):
        out = jnp.asarray(self.base)
        if not self.names:
            return out
        p = jnp.stack([jnp.asarray(params[n], dtype=out.dtype) for n in self.names])
        return out.at[self.target].add(self.coef * p[self.param])


def _affine_plan(size: int, entries) -> _AffinePlan:
    """An :class:`_AffinePlan` of ``size`` values from ``entries``: (index, sign, Expr), summed per index."""
    base = np.zeros(size)
    names: dict[str, int] = {}
    target, param, coef = [], [], []
    for index, sign, e in entries:
        base[index] += sign * e.const
        for name, c in e.terms:
            target.append(index)
            param.append(names.setdefault(name, len(names)))
            coef.append(sign * c)
    return _AffinePlan(tuple(names), base, np.asarray(target, int), np.asarray(param, int), np.asarray(coef, float))


class _KinematicsPlan(NamedTuple):
    """Static form of :func:`kinematics`: G (flattened) from an affine plan plus the bending shapes at the
    branch ends (not affine in the parameters), H a constant."""

    branches: tuple
    g: _AffinePlan
    bending: tuple  # (flat index of G, sign, Bending, mode k, x of the end)
    H: np.ndarray


@functools.lru_cache(maxsize=128)
def _kinematics_plan(net: Network) -> _KinematicsPlan:
    bs = branches(net)
    n, m = net.n_dof, len(net.inputs)
    entries, bending = [], []
    H = np.zeros((len(bs), m))
    for j, br in enumerate(bs):
        for end, sign in ((br.a, 1.0), (br.b, -1.0)):
            if end.kind == "body":
                body = net.body(end.name)
                for dof, e in _point_exprs(br.direction, end).items():
                    if dof in body.dofs:
                        entries.append((j * n + net.dof_index(f"{body.name}.{dof}"), sign, e))
                for bend in body.bendings:
                    if bend.direction == br.direction:
                        for k, dof in enumerate(bend.dof_names, 1):
                            bending.append((j * n + net.dof_index(f"{body.name}.{dof}"), sign, bend, k, end.x))
                name = end.input
            elif end.kind == "node":
                entries.append((j * n + net.dof_index(f"{end.name}.node"), sign, Expr(1.0)))
                name = ""
            else:
                name = end.name if end.kind == "input" else ""
            if name and net.inputs[net.input_names.index(name)].direction == br.direction:
                H[j, net.input_names.index(name)] += sign
    return _KinematicsPlan(bs, _affine_plan(len(bs) * n, entries), tuple(bending), H)


def kinematics(net: Network, params):
    """Branch kinematic matrices: δ = G q + H u. Returns (G (n_b, n), H (n_b, m), branches).

    Every lever arm is an :class:`Expr`, so G is affine in the parameters and is built in one gather and
    one scatter (the bending shapes at the ends are added after); H is a constant.
    """
    plan = _kinematics_plan(net)
    g = plan.g(params)
    if plan.bending:
        values = [sign * bend.shape(k, x(params), params) for _, sign, bend, k, x in plan.bending]
        g = g.at[np.array([b[0] for b in plan.bending])].add(jnp.stack(values))
    n_b = len(plan.branches)
    return g.reshape(n_b, net.n_dof), jnp.asarray(plan.H), plan.branches


def assemble(net: Network):
    """Build ``matrices(params) -> Matrices`` for ``net``: a pure function of the parameter dict.

    Examples
    --------
    >>> net = Network(bodies=(Body("m", ("z",), param("M")),), inputs=(TrackInput("u"),),
    ...               elements=(spring_damper("s", at("m"), track("u"), k="K", c="C"),))
    >>> mats = assemble(net)({"M": 1.0, "K": 4.0, "C": 0.2})
    >>> float(mats.K[0, 0]), float(mats.K_u[0, 0])
    (4.0, 4.0)
    """
    n = net.n_dof
    body_slots = []  # (index, body, dof)
    bending_slots = []  # (index, body, its Bending, mode number k)
    for b in net.bodies:
        for d in b.dofs:
            body_slots.append((net.dof_index(f"{b.name}.{d}"), b, d))
        for bend in b.bendings:
            for k, dof in enumerate(bend.dof_names, 1):
                bending_slots.append((net.dof_index(f"{b.name}.{dof}"), b, bend, k))
    contact_slots = []  # (contact, [index of y, index of yaw], column of its track input or None)
    for ct in net.contacts:
        if ct.body not in net.body_names:
            raise ValueError(f"contact '{ct.name}': unknown body '{ct.body}'")
        missing = [d for d in ("y", "yaw") if d not in net.body(ct.body).dofs]
        if missing:
            raise ValueError(f"contact '{ct.name}': body '{ct.body}' has no {' or '.join(missing)} DOF")
        column = None
        if ct.input:
            if ct.input not in net.input_names:
                raise ValueError(f"contact '{ct.name}': unknown track input '{ct.input}'")
            if net.inputs[net.input_names.index(ct.input)].direction != "y":
                raise ValueError(f"contact '{ct.name}': track input '{ct.input}' must have direction y "
                                 "(the alignment under the wheelset)")
            column = net.input_names.index(ct.input)
        contact_slots.append((ct, np.array([net.dof_index(f"{ct.body}.y"), net.dof_index(f"{ct.body}.yaw")]),
                              column))

    # k, c and inertance of every branch, then the diagonal of M (body masses and inertias, the modal masses
    # of bending modes), as one affine plan; the air springs' branch values are not affine and are set after
    bs = branches(net)
    n_b = len(bs)
    entries, air_slots = [], []  # air: (index into the values, the branch's _AirValue)
    for j, br in enumerate(bs):
        for f, field in enumerate(("k", "c", "inertance")):
            v = getattr(br, field)
            if isinstance(v, Expr):
                entries.append((f * n_b + j, 1.0, v))
            elif v is not None:
                air_slots.append((f * n_b + j, v))
    for i, body, d in body_slots:
        entries.append((3 * n_b + i, 1.0, body.mass if d in TRANSLATIONS else body.inertia_of(d)))
    for i, body, bend, kk in bending_slots:
        if bend.data is None:  # the uniform beam's modal mass is the body's mass; imported data give their own
            entries.append((3 * n_b + i, 1.0, body.mass))
        else:
            entries.append((3 * n_b + i, 1.0, Expr(float(bend.modal_mass(kk, None)))))
    values_plan = _affine_plan(3 * n_b + n, entries)
    air_index = np.array([i for i, _ in air_slots], int)

    def matrices(params) -> Matrices:
        G, H, _ = kinematics(net, params)
        values = values_plan(params)
        if air_slots:
            values = values.at[air_index].set(jnp.stack([jnp.asarray(v(params), dtype=values.dtype)
                                                          for _, v in air_slots]))
        k, c, b, diag = values[:n_b], values[n_b: 2 * n_b], values[2 * n_b: 3 * n_b], values[3 * n_b:]
        gram = lambda w: (G.T * w) @ G  # noqa: E731  Σ w_j g_j g_jᵀ
        cross = lambda w: -(G.T * w) @ H  # noqa: E731
        C, K, C_u, K_u = gram(c), gram(k), cross(c), cross(k)
        for i, body, bend, kk in bending_slots:  # modal mass m (in diag), stiffness m ω_k², damping 2ζ m ω_k
            m_k, w_k = diag[i], bend.omega(kk, params)
            K = K.at[i, i].add(m_k * w_k**2)
            C = C.at[i, i].add(2.0 * bend.zeta(kk, params) * m_k * w_k)
        for ct, idx, column in contact_slots:
            C2, K2 = ct.creep_matrices(params)
            C = C.at[jnp.ix_(idx, idx)].add(C2)
            K = K.at[jnp.ix_(idx, idx)].add(K2)
            if column is not None:
                c_u, k_u = ct.input_columns(params)
                C_u = C_u.at[idx, column].add(c_u)
                K_u = K_u.at[idx, column].add(k_u)
        return Matrices(
            M=jnp.diag(diag) + gram(b),
            C=C,
            K=K,
            M_u=cross(b),
            C_u=C_u,
            K_u=K_u,
        )

    return matrices


@functools.lru_cache(maxsize=128)
def compiled_assembly(net: Network):
    """:func:`assemble` under ``jax.jit``, one per network structure (networks are frozen and hashable).

    Every :class:`~trackopt.model.Model` of the same network shares it: a call outside a trace runs one
    program, compiled once per parameter structure, instead of assembling with some hundred single
    operations that each compile on their own; inside a trace it is inlined like any jitted function.
    """
    return fast_jit(assemble(net))


def wheel_positions(net: Network, params):
    """Longitudinal positions x_i of the track inputs, m, shape (m,)."""
    if not net.inputs:
        return jnp.zeros(0)
    return jnp.stack([jnp.asarray(i.x(params), dtype=float) for i in net.inputs])


def network_of(model) -> Network:
    """The :class:`Network` of a Model (its ``network``) or of a Network (itself)."""
    return getattr(model, "network", model)


def matrices_of(model, params) -> Matrices:
    """``model.matrices(params)`` for a Model, :func:`compiled_assembly` of a Network."""
    if hasattr(model, "matrices"):
        return model.matrices(params)
    return compiled_assembly(model)(params)
